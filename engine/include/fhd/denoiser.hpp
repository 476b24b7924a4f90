// SPDX-License-Identifier: Apache-2.0
// fhd::Denoiser: set parameters, commit (validate, build kernels), execute on AOV stacks.
#pragma once
#include <cstdint>
#include <fhd/aov.hpp>
#include <fhd/device.hpp>
#include <fhd/error.hpp>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

// OpenCL handles as the Khronos headers declare them, so that this header needs none.
typedef struct _cl_context* cl_context;
typedef struct _cl_command_queue* cl_command_queue;

namespace fhd {

std::string version();

enum class Similarity { Full, Geometry };        // Geometry: the classical baseline
enum class DescriptorVariant { Mass, Literal };  // docs/algorithm.md, Descriptor
enum class Weights { Binary, Smooth };           // docs/algorithm.md, Similarity
enum class Outliers { None, Reject, Clamp };     // docs/algorithm.md, the k_out rule
// The interval the outlier bound hi + k_out (hi - lo) is taken from: the pixel's 5x5
// interval (Interval), or the same less the window's largest sample (LeaveOneOut), so that a
// lone firefly cannot widen the bound of the 25 pixels whose windows hold it. Near: the 5x5
// less its largest sample for the samples within p's 5x5 (where the largest is theirs to
// raise), the whole 5x5 for the rest of the window, so that a firefly is clamped alike by
// every pixel, those whose 5x5 holds it included, while a light's rare samples farther off
// keep the whole interval's bound. Auto: Near below kLeaveOneOutSamples samples per pixel
// (where the largest sample of a window is as often a light's rare sample as a firefly),
// leave one out from there (docs/algorithm.md, Similarity step 5).
enum class OutlierBound { Auto, Interval, LeaveOneOut, Near };
inline constexpr int kLeaveOneOutSamples = 2;
// Colour planes: their own photometric tests, unfiltered, or a small Gaussian over the
// neighbours that pass the geometric test (the renderer's pixel filter, which 1 spp lacks).
enum class ColorFilter { Descriptor, None, Pixel };
enum class DescriptorSource { PerComponent, Shared };
// The diffuse indirect light, when the stack gives it apart from the direct light (Blender's
// DiffInd): on the coarse level alone, filtered apart at full resolution, or summed with the
// direct light into one plane. Auto: the coarse level up to kAutoCoarseSamples samples per
// pixel (where a full-resolution window holds too few of its rare bright samples), full
// resolution above (where the coarse level's blur costs more than it saves).
enum class Indirect { Auto, Coarse, Fine, Summed };
inline constexpr int kAutoCoarseSamples = 4;
inline constexpr int kRefineSamples = 2;      // Params::refineRadius: the second pass up to here
inline constexpr int kEdgeSamples = 8;        // Params::edgeSigma: its full width up to here
inline constexpr int kRestoreSamples = 8;     // Params::restoreSigma: from here
inline constexpr float kRestoreWiden = 3.0f;  // Params::restoreMargin: the wider Gaussian below 8
inline constexpr int kSeenAlbedoSamples = 8;  // Params::seenAlbedo: from here
inline constexpr int kGlossySamples = 16;     // Params::glossyShare: from here
enum class Vertex { Auto, Position, Depth };  // what the vertex-distance test compares
// Surface pixels whose path left the scene after mirror or glass bounces (their
// Role::DenoisingNormal is zero: a mirror showing the sky or a lamp): a kind of pixel of
// their own for the geometric test (Split), or like any surface (Ignore).
enum class Escaped { Split, SplitGiving, Ignore };
// Which kernels run the filter: fast (8-pixel SIMD lanes, for CPUs), tiled (one pixel per
// work-item, the guides of each 16 x 16 tile in local memory, for GPUs), or naive (the first
// correct kernels, the baseline). Auto: fast on CPU devices (naive for radii above 24, which
// fast does not take); tiled on GPUs (naive when the tile does not fit their local memory).
enum class KernelSet { Auto, Fast, Tiled, Naive };

// The names of each variant as options and reports spell them ("clamp", "geometry", ...).
template <class E>
const std::vector<std::pair<std::string, E>>& enumNames();
template <>
const std::vector<std::pair<std::string, Similarity>>& enumNames();
template <>
const std::vector<std::pair<std::string, DescriptorVariant>>& enumNames();
template <>
const std::vector<std::pair<std::string, Weights>>& enumNames();
template <>
const std::vector<std::pair<std::string, Outliers>>& enumNames();
template <>
const std::vector<std::pair<std::string, OutlierBound>>& enumNames();
template <>
const std::vector<std::pair<std::string, ColorFilter>>& enumNames();
template <>
const std::vector<std::pair<std::string, DescriptorSource>>& enumNames();
template <>
const std::vector<std::pair<std::string, Vertex>>& enumNames();
template <>
const std::vector<std::pair<std::string, Indirect>>& enumNames();
template <>
const std::vector<std::pair<std::string, Escaped>>& enumNames();
template <>
const std::vector<std::pair<std::string, KernelSet>>& enumNames();

template <class E>
std::string nameOf(E value) {
  for (const auto& [name, v] : enumNames<E>())
    if (v == value) return name;
  return "?";
}
template <class E>
std::optional<E> parseName(const std::string& name) {
  for (const auto& [n, v] : enumNames<E>())
    if (n == name) return v;
  return std::nullopt;
}

struct Params {
  int radius = 10;       // filter window (2*radius+1)^2; 0 is the identity
  float kappa = 0.5f;    // interval floor: kappa * IQR/2; 0 is the literal |median - mean|
  float epsRel = 1e-2f;  // interval floor relative to |median|
  float epsAbs = 1e-4f;  // interval floor relative to the plane's frame-mean luminance
  float tauD = 2.0f;     // descriptor distance tolerance
  float tauN = 0.4f;     // normal divergence tolerance, sqrt(1 - n_p.n_q)
  float tauX = 3.0f;     // vertex distance tolerance, in pixel footprints
  // The plane test, with a Position pass: q's distance from p's tangent plane, |n_p.(x_q - x_p)|,
  // at most tauP footprints plus kPlaneResidual times how far p's own neighbours lie off that
  // plane (docs/algorithm.md, Similarity step 4). Two parallel surfaces a few footprints apart
  // (a ledge, a frame in front of a wall) pass the vertex test, whose bound grows with the
  // distance, and not this one. 0: off.
  float tauP = 0.5f;
  // Below 8 spp (kHitFractionSamples): the glossy and transmission light's 5x5 interval and
  // descriptor are taken over the neighbours of the pixel's own kind (background, surface,
  // escaped after a mirror, light), as its window's samples are (docs/algorithm.md,
  // Descriptor step 1). A mirror's pixel whose
  // reflection hits the window frame then does not take the 5x5 statistics of the sky beside
  // it, whose wide interval let the frame's rare bright samples in. 0: off, 1: on.
  int kindStats = 1;
  // From 8 spp (kHitFractionSamples), with the escaped kinds: hit-fraction tolerance. A pixel's
  // Denoising Normal is the mean over its samples, zero on those that left the scene after a
  // mirror, so its length is the fraction h that hit; pixels whose h differ by more than tauH are
  // not averaged (a mirrored window frame, one pixel wide, against the sky around it). 0: off.
  float tauH = 0.15f;
  // From 8 spp, on the glossy light: a partly covered pixel whose hit fraction agrees with
  // both neighbours in its row or in its column (an edge's coherent share, not a rough
  // surface's coin toss) refuses a sample of lower hit fraction whose glossy light exceeds
  // coverRatio times its own (plus 0.01): a share of what the mirror shows past the edge
  // (docs/algorithm.md, Similarity step 5). 0: off.
  float coverRatio = 32.0f;
  // With coverRatio, the same test for a thin dark line (a window frame's bar seen in a
  // mirror): a pixel whose darkRun neighbours on each side along its column (or row) are as
  // dark as it is, and whose two neighbours on one side across are coverRatio times brighter
  // and of a lower hit fraction, refuses every sample that bright (docs/algorithm.md,
  // Similarity step 5). 0..2; 0: off.
  int darkRun = 2;
  // From 8 spp (kRestoreSamples; below it see restoreMargin), the direct diffuse light's
  // energy: the outlier clamp keeps a window's rare bright samples out, and where they carry
  // a share of the light (a small lamp's, sampled rarely) the light comes out darker than it
  // is. The input's and the
  // output's light, each summed over cells of 16 x 16 pixels and blurred by a Gaussian of
  // this standard deviation in pixels, give a ratio (1 to 2) that the output is scaled by
  // (docs/algorithm.md, Energy of the direct light). 0: off.
  float restoreSigma = 32.0f;
  // Below 8 spp the same, over a Gaussian kRestoreWiden times as wide, and only the factor's
  // part above 1 + restoreMargin (0: the whole factor; 0.2 leaves alone what the clamp took
  // within 20% of the output's light; docs/algorithm.md, Energy of the direct light).
  // Negative: off below 8 spp.
  float restoreMargin = 0.0f;
  // Below 8 spp, the glossy and the transmission light's energy restored as the direct
  // light's is there, with this margin: a highlight of a small lamp on a rough plate arrives
  // as rare samples that the clamp keeps out (docs/algorithm.md, Energy of the glossy light).
  // Negative: off.
  float restoreGlossy = 0.2f;
  // From 8 spp (kSeenAlbedoSamples), mirrors and glass: on a pixel with no diffuse colour, the
  // light of its glossy (or transmission) component is what the mirror (glass) shows, whose
  // texture is in that light, not in the component's colour, so the window averages it away.
  // Where the stack has the albedo seen through the mirror (Blender's Denoising Albedo), that
  // albedo becomes the component's colour and the light is divided by it (the product is
  // kept), wherever the division leaves the light smoother: its local variation below this
  // times the light's own (a mirror showing a texture), not where it makes it noisier (a rough
  // reflection of a lamp, which the albedo does not explain). docs/algorithm.md, Mirrors and
  // glass at 8 spp and above. 0: off.
  float seenAlbedo = 0.7f;
  // With seenAlbedo, a second vote where the albedo seen is clean (its local variation below
  // kSeenClean over most of the pixel's surroundings): the division's local variation below
  // this times the light's. A mirror's wall of faint wallpaper at 16 spp, where the light's
  // noise hides the texture from the first vote, takes the albedo; a rough plate's highlight,
  // whose albedo seen changes from sample to sample, does not. 0: off.
  float seenLoose = 1.2f;
  // Below 8 spp, mirrors and glass: on a pixel with no diffuse colour the albedo seen through
  // it (Denoising Albedo over the specular colour, its log's 3x3 median) is a guide: it moves
  // the pixel's vertex along its normal by this many footprints per unit of its log, so that
  // the plane test (tauP) refuses a sample whose albedo seen is more than a factor of about
  // exp(tauP / seenGuide) off (the reflected window frame beside the reflected wall). Needs a
  // position pass. docs/algorithm.md, Mirrors and glass below 8 spp. 0: off.
  float seenGuide = 3.0f;
  float kOut = 8.0f;  // outlier bound hi + kOut * (hi - lo)
  // On a pixel of the escaped kind (its path left the scene after mirror or glass bounces: what
  // a mirror shows, exact but at edges), the outlier bound is at most hi + kOutEscaped *
  // (hi - lo) of its own interval: a brighter sample from across a reflected edge (the window
  // beside a frame's bar) is clamped to the top of the pixel's interval (docs/algorithm.md,
  // Similarity step 5). Negative: off, the bound is every pixel's.
  float kOutEscaped = 0.0f;
  Similarity similarity = Similarity::Full;
  DescriptorVariant descriptor = DescriptorVariant::Mass;
  Weights weights = Weights::Binary;
  Outliers outliers = Outliers::Clamp;
  OutlierBound outlierBound = OutlierBound::Auto;
  ColorFilter colorFilter = ColorFilter::Pixel;
  DescriptorSource descriptorSource = DescriptorSource::PerComponent;
  Vertex vertex = Vertex::Auto;
  Escaped escaped = Escaped::Split;
  float pixelSigma = 0.6f;  // ColorFilter::Pixel: standard deviation in pixels, 3x3 support
  // ColorFilter::Pixel: the emission (lights seen directly) through a 3x3 Gaussian of this
  // standard deviation alone, across every edge: its only noise is which of a light's
  // silhouette the pixel's samples hit. 0: through the window filter like the light planes.
  float emissionSigma = 0.4f;
  // The same Gaussian's deviation where the pixel's own sample hit a light: at a light's edge
  // its share of the light is estimated from more neighbours. 0: emissionSigma. Off by
  // default: it lowers relMSE but drops the energy of every light's edge (docs/quality.md).
  float emissionSigmaLight = 0.0f;
  // With the emission's own pixel filter: a light's straight edge. A pixel whose run of
  // 2 emissionEdge + 1 pixels along its column (first) or its row is partly lit, with a
  // column (row) of the same run all unlit within 2 pixels on one side and one all lit and
  // even (prepare.hpp kEdgeEven) within 2 on the other, takes its run's mean: along a
  // straight edge the run's share of lit samples is the pixel's coverage, where the 3x3
  // Gaussian mixes in the pixels across (docs/algorithm.md, Colour planes). 0..2; 0: off.
  int emissionEdge = 2;
  // With the emission's own pixel filter: a light's lone sample (a pixel whose sample hit a
  // light where none of its four neighbours did) is spread over its 5x5 by a Gaussian of this
  // standard deviation (over sqrt(samples)), its energy kept. 0: through the emission's
  // pixel filter like any light pixel.
  float loneLightSigma = 1.0f;
  // With the emission's own pixel filter: a pixel none of whose samples hit a light, with at
  // most one lit 4-neighbour (a light's jagged edge, a tooth of it), keeps this share of the
  // emission its filter gave it; the rest goes back to the lit pixels beside it, the
  // emission's total kept (prepare.cpp shareUnlitEmission). Such a pixel's true share of
  // the light is mostly small, and where it is dark the relative error is largest
  // (docs/quality.md). 0..1; 1: off.
  float emissionUnlit = 0.5f;
  // ColorFilter::Pixel: last, every light and colour plane but the emission through a 3x3
  // Gaussian of this standard deviation over every neighbour, across edges (the renderer's
  // pixel filter): at a geometric edge a pixel's few samples each landed on one side, and the
  // filter averaged each with its own side alone, where the reference mixes both sides in
  // the share of the pixel's footprint each covers. Full width up to kEdgeSamples samples per
  // pixel, narrower as sqrt(kEdgeSamples / samples) above. 0: none.
  float edgeSigma = 0.4f;
  // With edgeSigma: the diffuse indirect light's own deviation where it is filtered at full
  // resolution (above kAutoCoarseSamples with Indirect::Auto; on the coarse level it takes
  // edgeSigma), narrower above kEdgeSamples alike. Its second pass of radius 1 leaves the
  // indirect light's noise at 16 spp a grain the 3x3 blend smooths (docs/quality.md, "The
  // indirect light's edge blend"). 0: edgeSigma.
  float edgeSigmaIndirect = 0.8f;
  // Samples per pixel of the input; 0: the stack's (AovStack::samples), else 1. The pixel
  // filter narrows as 1/sqrt(samples), and Indirect::Auto takes the coarse level up to
  // kAutoCoarseSamples samples per pixel.
  int samples = 0;
  // The coarse level (docs/algorithm.md): the light planes box-averaged on a grid
  // coarseScale times coarser (no energy lost), filtered there by the same pass, and
  // brought back along the geometry. 1: no coarse level.
  int coarseScale = 4;
  Indirect indirect = Indirect::Auto;
  // A full-resolution window that accepts fewer than this many samples (accepted pixels times
  // the samples per pixel) is blended towards the coarse level, by accepted / starved (0:
  // never): lone fireflies and starved windows.
  float starved = 16.0f;
  // Whether the coarse level filters the direct diffuse light too (where the indirect light is
  // a plane of its own). 0, the default: the direct light's starved windows fall back to the
  // coarse grid's block means, brought back along the geometry as the filtered planes are;
  // its shadows are local, and the coarse window's 84 pixels spread them (docs/quality.md,
  // "The coarse level's planes"). The glossy and transmission light keep the coarse filter.
  int coarseDirect = 0;
  // From kRestoreSamples (8) samples per pixel, where the energy restore (restoreSigma) gives
  // back what the clamp takes, the direct diffuse light's outlier bound (when it leaves the
  // largest sample out, OutlierBound) leaves its 5x5's two largest samples out where the
  // third is under the bound they give: two fireflies in one 5x5 no longer raise it. 1: one
  // left out, as the other planes (docs/quality.md, "Fireflies in pairs").
  int leaveOutDirect = 2;
  // From kGlossySamples (16) samples per pixel, with a coarse level: the glossy light where the
  // outlier clamp took most of its energy. On a rough plate lit by a small lamp the highlight
  // arrives as rare bright samples: the window's clamp keeps a fraction of the light, and the
  // few samples it lets in stay as patches. Where the output's glossy light against the
  // input's (each summed over cells of 8 x 8 pixels and blurred by Gaussians of 32 and of 6
  // pixels; the smaller of the two shares) shows that the clamp took more than glossyShare of
  // it, the glossy light blends towards the coarse level's (whose block means hold dozens of
  // the rare samples each), wholly at glossyShare + 0.4 (docs/algorithm.md, Energy of the
  // glossy light). Negative: off.
  float glossyShare = 0.5f;
  // A second pass over the diffuse light (direct and indirect, or a beauty's light): the
  // geometric tests alone on the first pass's result, with this radius (0: no second pass).
  // At 1 sample per pixel the first pass leaves its light blotchy where neighbouring windows
  // accepted unlike sets of samples; the second pass evens that out within each surface.
  // Only up to kRefineSamples samples per pixel: at 1 and 2 it gains on every scene of the
  // suite, at 16 it blurs.
  int refineRadius = 3;
  // Above kRefineSamples samples per pixel the second pass filters the diffuse indirect light
  // alone, with this radius (0: none). There the first pass leaves the indirect light with
  // small blotches of its noise, and a 3x3 within each surface evens them out, while the
  // direct light's shadows and the glossy reflections would lose detail to it.
  int refineIndirectRadius = 1;
  // The direct diffuse light's oriented estimate (docs/algorithm.md, Oriented estimate): where
  // the input's direct light has a coherent structure within a surface (the stripes of sun
  // through blinds, a shadow's edge), the first pass's accepted samples are also averaged
  // with a Gaussian of this deviation in pixels along the structure and orientAcross across
  // it, and the result blended in where the window's box mean is off that estimate by more
  // than its noise. 0: off.
  float orientSigma = 10.0f;
  float orientAcross = 1.0f;  // the oriented Gaussian's deviation across the structure, > 0
  float fovDegrees = 0.0f;    // horizontal field of view; 0: from the stack, else estimated
  // Progressive schedule: tau_d (and tau_n, tau_x when scheduleGeometry) are scaled by
  // scheduleScale, n^-alpha for frame n.
  float scheduleScale = 1.0f;
  bool scheduleGeometry = true;
  // How the pass runs; none of these changes the result (tiled equals untiled).
  KernelSet kernels = KernelSet::Auto;
  int tileRows = 0;                  // rows per tile (fast kernels); 0: from the memory budget
  std::uint64_t deviceMemoryMB = 0;  // device memory budget; 0: 3/4 of the device, at most 4096

  std::string describe() const;  // "radius=10 kappa=1 ..." for headers and reports
};

// Counts of input samples that were excluded from every average.
// For the guides (normal, depth, position), non-finite samples, and zero-length normals on
// surface pixels, which the normal test rejects: those pixels stay unfiltered.
struct InputStats {
  long long nonFinite = 0;
  long long negative = 0;
  long long zeroNormals = 0;
};

struct Result {
  int width = 0, height = 0;
  Plane beauty;                           // RGB, the filtered beauty
  std::map<Role, Plane> components;       // filtered planes that make up the beauty
  Plane residual;                         // beauty - sum of components, added unfiltered
  std::map<Role, InputStats> inputStats;  // per input role
  std::map<std::string, double> stageMs;  // device time per stage (profiling events)
  // Wall-clock time of the pass's steps on the host (the input's conversion, the structure
  // tensor, the coarse grid, the result's planes, ...); the rest of totalMs is the device's.
  std::map<std::string, double> hostMs;
  double totalMs = 0.0;      // whole engine pass, host wall clock, kernel builds excluded
  double buildMs = 0.0;      // kernel builds (or program-cache look-ups) during this call
  float pixelAngle = 0.0f;   // radians per pixel used by the vertex test
  std::string vertexSource;  // "position", "depth" or "none"
  bool filtered = true;      // false once the schedule switched filtering off
  KernelSet kernels = KernelSet::Fast;  // the set that ran (Auto resolved)
  int tiles = 1;                        // horizontal bands the pass was split into
  std::uint64_t deviceBytes = 0;        // device memory the pass allocated (largest band)
  long long nonFiniteTotal() const;
};

// How the planes of a stack become filter components; the same rule for kernels and reference.
struct ComponentPlan {
  struct Entry {
    Role role;        // role of the filtered plane
    int colour = -1;  // for a light: index of its colour entry, -1 when it has none
    bool isColour = false;
    // 0: filtered at full resolution, starved windows fall back to the coarse level; 1: on
    // the coarse level alone; 2: at full resolution alone (emission).
    int level = 0;
  };
  std::vector<Entry> entries;
  bool demodulateBeauty = false;  // beauty/albedo: the diffuse light is beauty / albedo
  std::string summary() const;    // one line for `info` and reports
};
// With splitIndirect false, a DiffuseIndirect plane is summed into the DiffuseLight entry.
ComponentPlan planComponents(const AovStack& stack, bool splitIndirect = true);
ComponentPlan planComponents(const StackView& stack, bool splitIndirect = true);

// Progress of one execute(), from 0 to 1; return false to cancel it (execute() then throws
// Error(Cancelled) once the commands already queued have finished). Called on the calling
// thread, between stages and between bands.
using ProgressFn = std::function<bool(double fraction)>;

class Denoiser {
 public:
  explicit Denoiser(const DeviceInfo& device);
  // Runs in the caller's OpenCL context, on its queue (both retained while the Denoiser
  // lives): buffers and kernels live in that context, commands go to that queue in order.
  // Stage times are measured when the queue has profiling enabled. Throws Error.
  Denoiser(cl_context context, cl_command_queue queue);
  ~Denoiser();
  Denoiser(const Denoiser&) = delete;
  Denoiser& operator=(const Denoiser&) = delete;

  void setParams(const Params& params);  // takes effect at commit()
  const Params& params() const;
  // Validates the parameters and builds the kernels (once per distinct build option set).
  void commit();
  // Filters one stack; commit() must have been called. Throws Error. The view's memory is
  // read in place (float or half, any strides) and only during the call.
  Result execute(const StackView& stack);
  Result execute(const AovStack& stack) { return execute(stack.view()); }
  const DeviceInfo& device() const;
  // Called during execute(); an empty function (the default) is never called.
  void setProgress(ProgressFn progress);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The same filter as scalar C++: the oracle the kernels are tested against.
Result referenceDenoise(const AovStack& stack, const Params& params);

// Validation shared by the CLI and the engine: throws Error(Usage) naming the parameter.
void validateParams(const Params& params);

// The kernel set that runs params.kernels on the device (Auto resolved as KernelSet says);
// throws Error(Usage) for a set the device or the radius rules out.
KernelSet chooseKernels(const Params& params, const DeviceInfo& device);

}  // namespace fhd
