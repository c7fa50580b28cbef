#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Kernel.h>

#include <cmath>
#include <cstdlib>

namespace vdbhatch {

namespace {

double tent(double u) {
    const double a = std::abs(u);
    return a < 1.0 ? 1.0 - a : 0.0;
}

/// The slope of the tent just right of u (u -> u+), so piecewise-linear pieces meet as the
/// other kernels' pieces do.
double tentSlope(double u) {
    if (u >= -1.0 && u < 0.0) return 1.0;
    return u >= 0.0 && u < 1.0 ? -1.0 : 0.0;
}

/// Whether u lies on a cubic's inner piece (|u| < 1) or its outer one (|u| < 2), taking every
/// piece on the side a point just right of a voxel sees (u -> u+): samples at voxels are then
/// the limit of samples between them for the derivatives that jump there (Catmull-Rom's
/// second, every cubic's third), and their weights still sum as derivative weights must.
bool innerPiece(double u) { return u < 0 ? u >= -1.0 : u < 1.0; }
bool outerPiece(double u) { return u < 0 ? u >= -2.0 : u < 2.0; }

// Cubic B-spline and its derivatives, support [-2, 2].
void bspline(double u, double& k0, double& k1, double& k2, double& k3) {
    const double a = std::abs(u), s = u < 0 ? -1.0 : 1.0;
    if (innerPiece(u)) {
        k0 = 2.0 / 3.0 - a * a + 0.5 * a * a * a;
        k1 = s * (-2.0 * a + 1.5 * a * a);
        k2 = -2.0 + 3.0 * a;
        k3 = 3.0 * s;
    } else if (outerPiece(u)) {
        const double b = 2.0 - a;
        k0 = b * b * b / 6.0;
        k1 = -s * 0.5 * b * b;
        k2 = b;
        k3 = -s;
    } else {
        k0 = k1 = k2 = k3 = 0.0;
    }
}

// The cubic B-spline sampled at the voxels is the filter [1 4 1]/6, which blurs by 1/6 of the
// second difference; applying its truncated inverse [-1 8 -1]/6 first cancels that term, so
// the kernel below reproduces cubics (order 4) while staying C2. Support [-3, 3].
void bsplineQI(double u, double& k0, double& k1, double& k2, double& k3) {
    double a[4], b[4], c[4];
    bspline(u - 1.0, a[0], a[1], a[2], a[3]);
    bspline(u, b[0], b[1], b[2], b[3]);
    bspline(u + 1.0, c[0], c[1], c[2], c[3]);
    constexpr double side = -1.0 / 6.0, middle = 8.0 / 6.0;
    double* k[4] = {&k0, &k1, &k2, &k3};
    for (int d = 0; d < 4; ++d) *k[d] = side * (a[d] + c[d]) + middle * b[d];
}

// Catmull-Rom (Keys' cubic convolution with a = -1/2) and its derivatives. The kernel is only
// C1: its second derivative jumps at |u| = 1 and 2 (pieces as innerPiece says).
void catmullRom(double u, double& k0, double& k1, double& k2, double& k3) {
    const double a = std::abs(u), s = u < 0 ? -1.0 : 1.0;
    if (innerPiece(u)) {
        k0 = 1.5 * a * a * a - 2.5 * a * a + 1.0;
        k1 = s * (4.5 * a * a - 5.0 * a);
        k2 = 9.0 * a - 5.0;
        k3 = 9.0 * s;
    } else if (outerPiece(u)) {
        k0 = -0.5 * a * a * a + 2.5 * a * a - 4.0 * a + 2.0;
        k1 = s * (-1.5 * a * a + 5.0 * a - 4.0);
        k2 = -3.0 * a + 5.0;
        k3 = -3.0 * s;
    } else {
        k0 = k1 = k2 = k3 = 0.0;
    }
}

// Central differences at the voxels, blended linearly in between: the kernel of the
// interpolated difference (f[i+1]-f[i-1])/2 is (tent(u+1)-tent(u-1))/2, and of
// f[i+1]-2f[i]+f[i-1] it is tent(u+1)-2tent(u)+tent(u-1); its slope is the third derivative.
void central(double u, double& k0, double& k1, double& k2, double& k3) {
    k0 = tent(u);
    k1 = 0.5 * (tent(u + 1.0) - tent(u - 1.0));
    k2 = tent(u + 1.0) - 2.0 * tent(u) + tent(u - 1.0);
    k3 = tentSlope(u + 1.0) - 2.0 * tentSlope(u) + tentSlope(u - 1.0);
}

// Sampled Gaussian derivatives under the window (1 - (u/R)^2)^2, R = ceil(kGaussianCut sigma),
// so weights fade to zero where taps enter or leave the support and samples vary smoothly
// across voxel planes. Corrected per sample position so that, despite sampling, window and
// one-sided taps, w0 reproduces constants and has no first moment, w1 has no response to
// constants or quadratics and unit response to a ramp, and w2 no response to constants or
// ramps and unit response to u^2/2; w3, when asked for, none to constants, ramps or
// quadratics and unit response to u^3/6.
void gaussian(double sigma, const double* u, int n, double* w0, double* w1, double* w2,
              double* w3) {
    const double inv2s2 = 0.5 / (sigma * sigma);
    const double R = std::ceil(kGaussianCut * sigma);
    for (int j = 0; j < n; ++j) {
        const double q = u[j] / R;
        const double window = std::abs(q) < 1.0 ? (1.0 - q * q) * (1.0 - q * q) : 0.0;
        const double g = window * std::exp(-u[j] * u[j] * inv2s2);
        w0[j] = g;
        w1[j] = -u[j] * g;                          // shape of G'(u)
        w2[j] = (u[j] * u[j] - sigma * sigma) * g;  // shape of G''(u)
    }
    auto moment = [&](const double* w, int power) {
        double m = 0.0;
        for (int j = 0; j < n; ++j) m += w[j] * std::pow(-u[j], power);
        return m;
    };
    auto subtract = [&](double* w, double c, const double* basis) {
        for (int j = 0; j < n; ++j) w[j] -= c * basis[j];
    };
    auto scale = [&](double* w, double c) {
        for (int j = 0; j < n; ++j) w[j] /= c;
    };
    scale(w0, moment(w0, 0));
    subtract(w1, moment(w1, 0), w0);
    scale(w1, moment(w1, 1));
    subtract(w2, moment(w2, 0), w0);
    subtract(w2, moment(w2, 1), w1);
    scale(w2, 0.5 * moment(w2, 2));
    // w2 now has moments (0, 0, 2) and w1 (0, 1, m): remove w1's response to quadratics, then
    // w0's first moment (w1 has moments (0, 1, 0)).
    subtract(w1, 0.5 * moment(w1, 2), w2);
    subtract(w0, moment(w0, 1), w1);
    if (!w3) return;
    const double s2 = sigma * sigma;
    for (int j = 0; j < n; ++j) {
        const double q = u[j] / R;
        const double window = std::abs(q) < 1.0 ? (1.0 - q * q) * (1.0 - q * q) : 0.0;
        const double g = window * std::exp(-u[j] * u[j] * inv2s2);
        w3[j] = -u[j] * (u[j] * u[j] - 3.0 * s2) * g;  // shape of the third derivative G3(u)
    }
    // w0, w1, w2 now have moments (1, 0, *), (0, 1, 0) and (0, 0, 2).
    subtract(w3, moment(w3, 0), w0);
    subtract(w3, 0.5 * moment(w3, 2), w2);
    subtract(w3, moment(w3, 1), w1);
    scale(w3, moment(w3, 3) / 6.0);
}

/// A kernel given tap by tap as a table row's weights (its shape has no parameter).
template <void (*K)(double, double&, double&, double&, double&)>
void pointwise(double, const double* u, int n, double* w0, double* w1, double* w2, double* w3) {
    double unused;
    for (int j = 0; j < n; ++j) K(u[j], w0[j], w1[j], w2[j], w3 ? w3[j] : unused);
}

int gaussianRadius(double sigma) { return static_cast<int>(std::ceil(kGaussianCut * sigma)); }

}  // namespace

const std::vector<KernelInfo>& kernelTable() {
    // Catmull-Rom's second derivative jumps at the voxels; its right-hand limit (as for points
    // between voxels) needs the tap at -2 too, hence a voxel radius of 2. The windowed Gaussian
    // vanishes at its cut, so the taps at +-cut carry no weight.
    static const std::vector<KernelInfo> table = {
        {KernelType::Central,
         "central",
         nullptr,
         "central differences, trilinearly interpolated between voxels",
         [](double) { return 4; },
         [](double) { return 1; },
         pointwise<central>,
         {}},
        {KernelType::BSpline,
         "bspline",
         nullptr,
         "cubic B-spline: C2, smoothing",
         [](double) { return 4; },
         [](double) { return 1; },
         pointwise<bspline>,
         {}},
        {KernelType::BSplineQI,
         "bspline-qi",
         nullptr,
         "cubic B-spline quasi-interpolant: C2, 4th-order accurate",
         [](double) { return 6; },
         [](double) { return 2; },
         pointwise<bsplineQI>,
         {}},
        {KernelType::CatmullRom,
         "catmull-rom",
         nullptr,
         "Catmull-Rom cubic: interpolating, C1",
         [](double) { return 4; },
         [](double) { return 2; },
         pointwise<catmullRom>,
         {}},
        {KernelType::Gaussian,
         "gauss",
         "SIGMA",
         "windowed Gaussian derivatives, sigma in voxels (0.5 to 4)",
         [](double sigma) { return 2 * gaussianRadius(sigma); },
         [](double sigma) { return gaussianRadius(sigma) - 1; },
         gaussian,
         {0.7, 1.0, 1.5, 2.0}},
    };
    return table;
}

const KernelInfo& kernelInfo(KernelType type) {
    // Rows are in enumerator order, so the lookup on every sample's weights is an index
    // (TestKernelTable checks the order).
    return kernelTable()[static_cast<std::size_t>(type)];
}

namespace {

std::string usage(const KernelInfo& k) {
    return k.parameter ? std::string(k.name) + ":" + k.parameter : std::string(k.name);
}

}  // namespace

std::string kernelChoices(const std::string& separator) {
    std::string out;
    for (const KernelInfo& k : kernelTable()) out += (out.empty() ? "" : separator) + usage(k);
    return out;
}

std::vector<KernelSpec> benchmarkedKernels() {
    std::vector<KernelSpec> out;
    for (const KernelInfo& k : kernelTable()) {
        if (!k.parameter) out.push_back(KernelSpec{k.type, 1.0});
        for (double p : k.benchmarked) out.push_back(KernelSpec{k.type, p});
    }
    return out;
}

int KernelSpec::taps() const { return kernelInfo(type).taps(sigma); }

int KernelSpec::voxelRadius() const { return kernelInfo(type).voxelRadius(sigma); }

std::string KernelSpec::name() const {
    const KernelInfo& k = kernelInfo(type);
    if (!k.parameter) return k.name;
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%s:%g", k.name, sigma);
    return buf;
}

KernelSpec KernelSpec::parse(const std::string& name) {
    for (const KernelInfo& k : kernelTable()) {
        if (!k.parameter) {
            if (name == k.name) return KernelSpec{k.type, 1.0};
            continue;
        }
        const std::string prefix = std::string(k.name) + ":";
        if (name.rfind(prefix, 0) != 0) continue;
        const std::string num = name.substr(prefix.size());
        char* end = nullptr;
        const double sigma = std::strtod(num.c_str(), &end);
        if (num.empty() || *end != '\0' || !(sigma >= 0.5) || !(sigma <= kMaxGaussianSigma)) {
            throw usageError("kernel '" + name + "': sigma must be a number from 0.5 to " +
                             std::to_string(kMaxGaussianSigma).substr(0, 3) + " voxels");
        }
        return KernelSpec{k.type, sigma};
    }
    throw usageError("unknown kernel '" + name + "' (use " + kernelChoices(", ") + ")");
}

void kernelWeights(const KernelSpec& spec, const double* u, int n, double* w0, double* w1,
                   double* w2, double* w3) {
    kernelInfo(spec.type).weights(spec.sigma, u, n, w0, w1, w2, w3);
}

void voxelCentreWeights(const KernelSpec& spec, std::vector<double>& w0, std::vector<double>& w1,
                        std::vector<double>& w2) {
    const int r = spec.voxelRadius(), n = 2 * r + 1;
    std::vector<double> u(static_cast<size_t>(n));
    for (int j = 0; j < n; ++j) u[static_cast<size_t>(j)] = static_cast<double>(r - j);
    w0.resize(u.size());
    w1.resize(u.size());
    w2.resize(u.size());
    kernelWeights(spec, u.data(), n, w0.data(), w1.data(), w2.data());
}

void kernelWeightsAt(const KernelSpec& spec, double t, double* w0, double* w1, double* w2,
                     double* w3) {
    if (spec.type == KernelType::BSpline) {
        // Taps at u = t + 1, t, t - 1, t - 2: one piece of B(u) each (bspline() above).
        const double s = 1.0 - t, t2 = t * t, t3 = t2 * t;
        w0[0] = s * s * s / 6.0;
        w0[1] = (4.0 - 6.0 * t2 + 3.0 * t3) / 6.0;
        w0[2] = (1.0 + 3.0 * t + 3.0 * t2 - 3.0 * t3) / 6.0;
        w0[3] = t3 / 6.0;
        w1[0] = -0.5 * s * s;
        w1[1] = -2.0 * t + 1.5 * t2;
        w1[2] = 2.0 * s - 1.5 * s * s;
        w1[3] = 0.5 * t2;
        w2[0] = s;
        w2[1] = 3.0 * t - 2.0;
        w2[2] = 1.0 - 3.0 * t;
        w2[3] = t;
        if (w3) {  // each tap on one cubic piece: constant third derivatives
            w3[0] = -1.0;
            w3[1] = 3.0;
            w3[2] = -3.0;
            w3[3] = 1.0;
        }
        return;
    }
    const int n = spec.taps();
    const int first = n / 2 - 1;  // u[0] - t; n is halved in integers on purpose
    double u[64];
    for (int j = 0; j < n; ++j) u[j] = t + (first - j);
    kernelWeights(spec, u, n, w0, w1, w2, w3);
}

}  // namespace vdbhatch
