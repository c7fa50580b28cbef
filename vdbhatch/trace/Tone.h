/// @file Tone.h
/// @brief The tone a drawing should carry and how it becomes lines: the target darkness of a
/// surface point under the light (Lambertian), split into layers of evenly spaced lines whose
/// density adds up to it (hatches first, cross-hatches over them in the darker half), after
/// Winkenbach & Salesin 1994 and Praun et al. 2001. docs/TONE.md explains the choices.
#pragma once

#include <openvdb/openvdb.h>

#include <vector>

namespace vdbhatch {

/// The default direction towards the light, world space: from above and in front of the
/// default camera (which looks along +y from the -y side, z up), to its left; the viewer
/// lights with the same one, so the drawing's dark side is the render's.
inline const openvdb::Vec3d kDefaultLight{-0.3, -0.8, 0.5};

/// The light a `--light X Y Z` option gives (kDefaultLight when @a given is empty), for
/// every program alike; a usage Error unless it is a non-zero, finite direction.
openvdb::Vec3d lightOption(const std::vector<double>& given);

struct ToneOptions {
    /// 1: hatches alone carry the tone; 2: cross-hatches join them in the darker half.
    int layers = 2;
    /// Tone is darkness^gamma, darkness = 1 - max(0, n.l): above 1 lightens the mid tones
    /// (fewer strokes), below 1 darkens them.
    double gamma = 1.0;
    /// Lines of one layer at full density lie this far apart (world units; set from the data,
    /// see TraceOptions::forVolume).
    double spacing = 0.0;
    /// A layer thinner than this density (lines further apart than spacing / minDensity) is
    /// left out: light areas stay white instead of getting a few stray lines.
    double minDensity = 0.25;
};

/// The target tone in [0, 1] at a point with unit normal @a normal under the unit light
/// direction @a light.
double targetTone(const openvdb::Vec3d& normal, const openvdb::Vec3d& light, double gamma);

/// The density in [0, 1] of layer @a layer (0 hatches, 1 cross-hatches) for tone @a tone:
/// with one layer the hatches' density is the tone; with two each layer carries half the
/// range, so the inks add up to the tone. 0 where the layer is absent or under minDensity.
double layerDensity(double tone, int layer, const ToneOptions& options);

}  // namespace vdbhatch
