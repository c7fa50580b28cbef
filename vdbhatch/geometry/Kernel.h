/// @file Kernel.h
/// @brief Separable reconstruction kernels with their first, second and third derivatives: the
/// choices of `--kernel` and what each costs (taps per axis), in one table (kernelTable) that
/// the parser, the help and the benchmarks read.
#pragma once

#include <string>
#include <vector>

namespace vdbhatch {

enum class KernelType {
    Central,     ///< central differences, trilinearly interpolated between voxels
    BSpline,     ///< cubic B-spline: C2, smoothing, exact derivatives
    BSplineQI,   ///< cubic B-spline quasi-interpolant: C2, 4th-order accurate, 6 taps
    CatmullRom,  ///< Catmull-Rom cubic: interpolating, C1
    Gaussian,    ///< windowed sampled Gaussian and its derivatives, sigma in voxels
};

struct KernelSpec {
    KernelType type = KernelType::BSpline;
    double sigma = 1.0;  ///< Gaussian only, in voxels

    /// Taps per axis for a sample between voxels (4 for the cubics, 6 for bspline-qi,
    /// 2*ceil(kGaussianCut*sigma) for Gaussians); always even, so taps run from
    /// floor(x)-taps/2+1 to floor(x)+taps/2.
    int taps() const;
    /// Taps on each side of a voxel centre for samples exactly at voxels (1 for the cubics,
    /// 2 for bspline-qi).
    int voxelRadius() const;

    /// "central", "bspline", "bspline-qi", "catmull-rom", "gauss:SIGMA".
    std::string name() const;
    /// Parses a name as above; throws usageError for anything else.
    static KernelSpec parse(const std::string& name);

    bool operator==(const KernelSpec& o) const {
        return type == o.type && (type != KernelType::Gaussian || sigma == o.sigma);
    }
};

/// Gaussians are windowed to zero at this many standard deviations (rounded up to whole
/// voxels), so samples stay smooth as taps enter and leave the support.
constexpr double kGaussianCut = 4.0;
/// The largest sigma accepted (voxels): larger kernels would read too many voxels per sample.
constexpr double kMaxGaussianSigma = 4.0;

/// One row of the kernel table: a kernel's name, reach and weights. Adding a kernel is an
/// enumerator above and a row in kernelTable() (docs/ARCHITECTURE.md).
struct KernelInfo {
    KernelType type;
    const char* name;       ///< "bspline"; a kernel with a parameter is written NAME:VALUE
    const char* parameter;  ///< the parameter's name in help ("SIGMA"), nullptr when none
    const char* summary;    ///< one line for help and docs
    /// Taps per axis between voxels, and on each side of a voxel for samples at voxels.
    int (*taps)(double sigma);
    int (*voxelRadius)(double sigma);
    /// Weights of one axis at signed distances u (see kernelWeights); w3 may be null.
    void (*weights)(double sigma, const double* u, int n, double* w0, double* w1, double* w2,
                    double* w3);
    /// The parameter values the benchmarks compare (empty for a kernel without one).
    std::vector<double> benchmarked;
};

/// Every kernel, in enumerator order (the order help lists them).
const std::vector<KernelInfo>& kernelTable();
const KernelInfo& kernelInfo(KernelType type);

/// The accepted --kernel forms joined by @a separator: "central|bspline|...|gauss:SIGMA".
std::string kernelChoices(const std::string& separator);

/// Every kernel the benchmarks compare: each one without a parameter, and each one with a
/// parameter at every benchmarked value, in table order.
std::vector<KernelSpec> benchmarkedKernels();

/// Weights of one axis: @a n taps at signed distances u[j] = x - tap_j (index units). Fills
/// value weights w0, first-derivative weights w1 and second-derivative weights w2, and, when
/// @a w3 is not null, third-derivative weights (what ridge and valley lines need: the change
/// of curvature along the surface). The cubics' third derivatives are piecewise constant,
/// taken on the side a point just right of a voxel sees, as Catmull-Rom's second derivative.
void kernelWeights(const KernelSpec& spec, const double* u, int n, double* w0, double* w1,
                   double* w2, double* w3 = nullptr);

/// The weights of the 2 voxelRadius() + 1 taps at offsets -r .. r of a voxel centre, the same
/// at every voxel: what the bulk passes apply (@a w0 to @a w2 are resized to fit).
void voxelCentreWeights(const KernelSpec& spec, std::vector<double>& w0, std::vector<double>& w1,
                        std::vector<double>& w2);

/// The same for the spec.taps() taps around a point a fraction @a t (0 <= t < 1) past a voxel:
/// u[j] = t + taps/2 - 1 - j. The probe path's entry: the cubic B-spline, its most used
/// kernel, is evaluated there from its four polynomial pieces without branches.
void kernelWeightsAt(const KernelSpec& spec, double t, double* w0, double* w1, double* w2,
                     double* w3 = nullptr);

}  // namespace vdbhatch
