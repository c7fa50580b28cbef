#include "Kernel.h"

#include <cmath>
#include <cstdlib>

#include "Error.h"

namespace vdbhatch {

int KernelSpec::taps() const {
    if (type == KernelType::Gaussian) return 2 * static_cast<int>(std::ceil(kGaussianCut * sigma));
    if (type == KernelType::BSplineQI) return 6;
    return 4;
}

int KernelSpec::voxelRadius() const {
    if (type == KernelType::Gaussian) return static_cast<int>(std::ceil(kGaussianCut * sigma));
    if (type == KernelType::BSplineQI) return 2;
    return 1;
}

std::string KernelSpec::name() const {
    switch (type) {
        case KernelType::Central: return "central";
        case KernelType::BSpline: return "bspline";
        case KernelType::BSplineQI: return "bspline-qi";
        case KernelType::CatmullRom: return "catmull-rom";
        case KernelType::Gaussian: {
            char buf[32];
            std::snprintf(buf, sizeof(buf), "gauss:%g", sigma);
            return buf;
        }
    }
    return "?";
}

KernelSpec KernelSpec::parse(const std::string& name) {
    KernelSpec spec;
    if (name == "central") {
        spec.type = KernelType::Central;
    } else if (name == "bspline") {
        spec.type = KernelType::BSpline;
    } else if (name == "bspline-qi") {
        spec.type = KernelType::BSplineQI;
    } else if (name == "catmull-rom") {
        spec.type = KernelType::CatmullRom;
    } else if (name.rfind("gauss:", 0) == 0) {
        const std::string num = name.substr(6);
        char* end = nullptr;
        const double sigma = std::strtod(num.c_str(), &end);
        if (num.empty() || *end != '\0' || !(sigma >= 0.5) || !(sigma <= kMaxGaussianSigma)) {
            throw usageError("kernel '" + name + "': sigma must be a number from 0.5 to " +
                             std::to_string(kMaxGaussianSigma).substr(0, 3) + " voxels");
        }
        spec.type = KernelType::Gaussian;
        spec.sigma = sigma;
    } else {
        throw usageError("unknown kernel '" + name +
                         "' (use central, bspline, bspline-qi, catmull-rom or gauss:SIGMA)");
    }
    return spec;
}

namespace {

double tent(double u) {
    const double a = std::abs(u);
    return a < 1.0 ? 1.0 - a : 0.0;
}

// Cubic B-spline and its derivatives, support [-2, 2].
void bspline(double u, double& k0, double& k1, double& k2) {
    const double a = std::abs(u), s = u < 0 ? -1.0 : 1.0;
    if (a < 1.0) {
        k0 = 2.0 / 3.0 - a * a + 0.5 * a * a * a;
        k1 = s * (-2.0 * a + 1.5 * a * a);
        k2 = -2.0 + 3.0 * a;
    } else if (a < 2.0) {
        const double b = 2.0 - a;
        k0 = b * b * b / 6.0;
        k1 = -s * 0.5 * b * b;
        k2 = b;
    } else {
        k0 = k1 = k2 = 0.0;
    }
}

// The cubic B-spline sampled at the voxels is the filter [1 4 1]/6, which blurs by 1/6 of the
// second difference; applying its truncated inverse [-1 8 -1]/6 first cancels that term, so
// the kernel below reproduces cubics (order 4) while staying C2. Support [-3, 3].
void bsplineQI(double u, double& k0, double& k1, double& k2) {
    double a0, a1, a2, b0, b1, b2, c0, c1, c2;
    bspline(u - 1.0, a0, a1, a2);
    bspline(u, b0, b1, b2);
    bspline(u + 1.0, c0, c1, c2);
    constexpr double side = -1.0 / 6.0, middle = 8.0 / 6.0;
    k0 = side * (a0 + c0) + middle * b0;
    k1 = side * (a1 + c1) + middle * b1;
    k2 = side * (a2 + c2) + middle * b2;
}

// Catmull-Rom (Keys' cubic convolution with a = -1/2) and its derivatives.
void catmullRom(double u, double& k0, double& k1, double& k2) {
    const double a = std::abs(u), s = u < 0 ? -1.0 : 1.0;
    if (a < 1.0) {
        k0 = 1.5 * a * a * a - 2.5 * a * a + 1.0;
        k1 = s * (4.5 * a * a - 5.0 * a);
        k2 = 9.0 * a - 5.0;
    } else if (a < 2.0) {
        k0 = -0.5 * a * a * a + 2.5 * a * a - 4.0 * a + 2.0;
        k1 = s * (-1.5 * a * a + 5.0 * a - 4.0);
        k2 = -3.0 * a + 5.0;
    } else {
        k0 = k1 = k2 = 0.0;
    }
}

// Central differences at the voxels, blended linearly in between: the kernel of the
// interpolated difference (f[i+1]-f[i-1])/2 is (tent(u+1)-tent(u-1))/2, and of
// f[i+1]-2f[i]+f[i-1] it is tent(u+1)-2tent(u)+tent(u-1).
void central(double u, double& k0, double& k1, double& k2) {
    k0 = tent(u);
    k1 = 0.5 * (tent(u + 1.0) - tent(u - 1.0));
    k2 = tent(u + 1.0) - 2.0 * tent(u) + tent(u - 1.0);
}

// Sampled Gaussian derivatives, corrected per sample position so that, despite sampling and
// the cut, w0 reproduces constants, w1 has no response to constants and unit response to a
// ramp, and w2 no response to constants or ramps and unit response to u^2/2.
void gaussian(double sigma, const double* u, int n, double* w0, double* w1, double* w2) {
    const double inv2s2 = 0.5 / (sigma * sigma);
    double sum = 0.0;
    for (int j = 0; j < n; ++j) {
        const double g = std::exp(-u[j] * u[j] * inv2s2);
        w0[j] = g;
        w1[j] = -u[j] * g;                          // shape of G'(u)
        w2[j] = (u[j] * u[j] - sigma * sigma) * g;  // shape of G''(u)
        sum += g;
    }
    for (int j = 0; j < n; ++j) w0[j] /= sum;
    auto moment = [&](const double* w, int power) {
        double m = 0.0;
        for (int j = 0; j < n; ++j) m += w[j] * std::pow(-u[j], power);
        return m;
    };
    const double c1 = moment(w1, 0);
    for (int j = 0; j < n; ++j) w1[j] -= c1 * w0[j];
    const double r1 = moment(w1, 1);
    for (int j = 0; j < n; ++j) w1[j] /= r1;
    const double c2 = moment(w2, 0);
    for (int j = 0; j < n; ++j) w2[j] -= c2 * w0[j];
    const double r2 = moment(w2, 1);
    for (int j = 0; j < n; ++j) w2[j] -= r2 * w1[j];
    const double q2 = 0.5 * moment(w2, 2);
    for (int j = 0; j < n; ++j) w2[j] /= q2;
}

}  // namespace

void kernelWeights(const KernelSpec& spec, const double* u, int n, double* w0, double* w1,
                   double* w2) {
    switch (spec.type) {
        case KernelType::Gaussian: gaussian(spec.sigma, u, n, w0, w1, w2); return;
        case KernelType::BSpline:
            for (int j = 0; j < n; ++j) bspline(u[j], w0[j], w1[j], w2[j]);
            return;
        case KernelType::CatmullRom:
            for (int j = 0; j < n; ++j) catmullRom(u[j], w0[j], w1[j], w2[j]);
            return;
        case KernelType::BSplineQI:
            for (int j = 0; j < n; ++j) bsplineQI(u[j], w0[j], w1[j], w2[j]);
            return;
        case KernelType::Central:
            for (int j = 0; j < n; ++j) central(u[j], w0[j], w1[j], w2[j]);
            return;
    }
}

}  // namespace vdbhatch
