// SPDX-License-Identifier: Apache-2.0
// Host-side preparation shared by the kernels and the reference: planes as float4 with a
// validity flag, the guide buffers, the tolerance block. Both paths start from this.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fhd/denoiser.hpp>
#include <memory>
#include <thread>
#include <vector>

namespace fhd::detail {

// IEEE 754 binary16 to float (ImageView's Float16).
float halfToFloat(std::uint16_t h);

struct F4 {
  float x = 0, y = 0, z = 0, w = 0;
};
static_assert(sizeof(F4) == 16, "F4 must match cl_float4");

struct Coarse;

struct Prepared {
  int width = 0, height = 0;
  ComponentPlan plan;
  std::vector<F4> beauty;  // w = 1 valid, 0 excluded
  // plan.entries.size() planes of width*height, plane-major. With plan.demodulateBeauty,
  // planes 0 and 1 hold the raw beauty and albedo until demodulation rewrites them.
  std::vector<F4> planes;
  std::vector<F4> geo0;  // normal xyz (unit or 0), w: the kind (0 background, 1 surface, 2
                         // escaped, 3 a light seen directly; + 0.5 settled, see kindTakes;
                         // a surface 1 + 0.25 (1 - h) from 2 spp, h its hit fraction)
  std::vector<F4> geo1;  // vertex: position xyz or (depth, 0, 0); w = footprint s_p
  bool hasNormal = false;
  bool hasVertex = false;
  float pixelAngle = 0.0f;
  std::string vertexSource = "none";
  std::map<Role, InputStats> stats;
  // The level this pass filters: 0 the full-resolution pass, 1 the coarse level's, 2 the
  // second pass over the diffuse light (on the first pass's result).
  int level = 0;
  int samples = 1;  // samples per pixel (Params::samples, else the stack's, else 1)
  // Lights' lone samples (Params::loneLightSigma): pixel and emission, taken out of the
  // emission plane and the beauty before the filter, spread by spreadLoneLights after it.
  std::vector<std::pair<std::size_t, F4>> loneLights;
  float kindTol = 0.0f;  // kinds closer than this agree (0.25 Params::tauH from 8 spp)
  int rowOffset = 0;     // the first row of this band in the whole frame
  // On the full-resolution pass, the coarse level's result, merged after the filter.
  std::shared_ptr<const Coarse> coarse;
  // On the full-resolution pass, the oriented estimate's directions and weights (orientation).
  std::vector<F4> orient;
};

// The coarse level's result (docs/algorithm.md): every light plane filtered on a grid
// `factor` times coarser, with that grid's guides.
struct Coarse {
  int width = 0, height = 0, factor = 0;
  std::vector<F4> filt;        // the coarse pass's filtered planes, plane-major
  std::vector<F4> geo0, geo1;  // its guides
};

// Whether this pass filters plane c: on the full-resolution pass the planes of levels 0 and 2
// (colour planes only with their own descriptor tests); on the coarse level's, every light
// plane but those of level 2.
bool planeActive(const Params& params, const Prepared& prep, std::size_t c);
// Whether plane c's 5x5 interval and descriptor count only the neighbours of the pixel's own
// kind (Params::kindStats): the glossy and transmission light below kHitFractionSamples, with
// a descriptor per component.
bool kindStats(const Params& params, const Prepared& prep, std::size_t c);
// Whether this stack has a coarse level: a grid of 2 or more, the full filter (the geometry-
// only baseline stays the plain filter), and a plane that is filtered there alone or may
// fall back to it.
bool coarseLevel(const Params& params, const Prepared& prep);
// The window weight below which a plane's window counts as starved (Params::starved, a count
// of samples): starved / n at n samples per pixel, as a window of k accepted pixels holds
// k n samples.
inline float starvedWeight(const Params& params, const Prepared& prep) {
  return params.starved / float(std::max(prep.samples, 1));
}
// Whether the colour planes get the pixel filter (not in the geometry-only baseline).
bool pixelFilter(const Params& params);
// Whether the full-resolution pass ends with the edge blend (Params::edgeSigma), and whether
// it blends plane c: every light and colour plane but the emission, which has its own pixel
// filter (or, with --emission-sigma 0, keeps the window filter's result). edgePlane is 0 for
// a plane left alone, 1 for the edge blend's weights (P_EDGE_W1, W2), 2 for the diffuse
// indirect light's where it is filtered at full resolution (P_EDGEI_W1, W2).
bool edgeBlend(const Params& params, const Prepared& prep);
int edgePlane(const Prepared& prep, std::size_t c);
// Whether the outlier bound leaves the window's largest sample out (Params::outlierBound).
bool leaveOneOut(const Params& params, const Prepared& prep);
// Whether the samples within p's 5x5 are clamped by its 5x5 less the largest sample, the
// others by the whole 5x5 (OutlierBound::Near; Auto below kLeaveOneOutSamples).
bool nearBound(const Params& params, const Prepared& prep);
// The bound of the samples within this many pixels of p (each way) is nearBound's.
inline constexpr int kNearBoundReach = 2;
// How many of the largest samples plane c's outlier bound leaves out of its 5x5: 0 (the
// whole window), 1 (leaveOneOut), or 2 on the direct diffuse light from kRestoreSamples with
// Params::leaveOutDirect 2, where the third largest is under that bound (descriptor.cl).
int leaveOut(const Params& params, const Prepared& prep, std::size_t c);
// The parameters of the coarse level's pass: no outlier rule (the box average has already
// spread the rare bright samples, and a clamp would drop their energy), no pixel filter.
Params coarseParams(const Params& params);
// Whether the full-resolution pass is followed by the second pass over the diffuse light,
// and that pass's parameters: its radius (Params::refineRadius up to kRefineSamples samples
// per pixel, Params::refineIndirectRadius above), the geometric tests alone, no outlier rule,
// no pixel filter. Its planes (planeActive at level 2): the diffuse lights, and above
// kRefineSamples the diffuse indirect light alone.
bool refinePass(const Params& params, const Prepared& prep);
Params refineParams(const Params& params, const Prepared& prep);
// The coarse level's grid (docs/algorithm.md, Coarse level): `factor` x `factor` blocks of
// prep, at level 1, on the host for every kernel set and the reference. Each light plane and
// the beauty the mean of the block's usable samples (the colour planes unusable, but for the
// albedo a demodulated beauty needs); the guides those of the block's hits, where at least
// half of it is. With `normalLength`, each coarse pixel's length of its hits' summed normals
// (for the kernel tests' flags near the length test).
Prepared downsample(const Prepared& prep, int factor, std::vector<float>* normalLength = nullptr);
// The bytes of prep's planes, beauty and guides; and the most a pass keeps of such storage
// on the host for the next frame (a larger frame, 8K say, frees it as soon as it can).
std::size_t preparedBytes(const Prepared& prep);
constexpr std::size_t kKeepBytes = std::size_t(1) << 30;
// A Prepared with prep's plan and guide flags and no planes, at `level`: what kernelDefines
// and descriptorSlots read.
Prepared shapeOf(const Prepared& prep, int level);
// The second pass's taps whose geometric tests the fast kernels' first pass passes on (one
// bit per tap, 64 at most): the second pass's radius where it runs, is at most 3 and within
// the first pass's window, else 0. Its tests are the first pass's: the same guides, kinds
// and tolerances (refineParams changes neither).
int maskRadius(const Params& params, const Prepared& prep);
// The second pass's build switches: kernelDefines of refineParams at level 2, reading the
// first pass's bits where maskRadius is not 0.
std::string secondDefines(const Params& params, const Prepared& prep);

// The plane the covered-share test applies to (Params::coverRatio): the glossy light, on
// the full-resolution pass of the full filter from kHitFractionSamples; -1 where none.
int coverPlane(const Params& params, const Prepared& prep);
// The covered share's dark run (Params::darkRun) where it applies: with coverPlane, a window
// of radius 2 or more (the test reads p's 5x5 cross); else 0.
int darkRun(const Params& params, const Prepared& prep);

// `reuse`, when given, lends its planes' storage (it is left empty): a sequence of frames
// of one size then allocates, and faults in, its host planes once.
Prepared prepare(const StackView& stack, const Params& params, Prepared* reuse = nullptr);
Prepared prepare(const AovStack& stack, const Params& params, Prepared* reuse = nullptr);

// Host threads for a loop over n items: one per core (at most 8), one for small loops.
inline unsigned hostThreads(std::size_t n) {
  if (n < (std::size_t(1) << 16)) return 1;
  return std::max(1u, std::min(std::thread::hardware_concurrency(), 8u));
}
// f(begin, end, thread) over hostThreads(n) contiguous ranges of [0, n), one thread each; f
// must not throw.
template <class F>
void parallelRanges(std::size_t n, F&& f) {
  const unsigned t = hostThreads(n);
  const std::size_t chunk = (n + t - 1) / t;
  std::vector<std::thread> pool;
  for (unsigned i = 1; i < t; ++i)
    pool.emplace_back(
        [&f, i, chunk, n] { f(std::min(n, i * chunk), std::min(n, (i + 1) * chunk), i); });
  f(0, std::min(n, chunk), 0u);
  for (auto& th : pool) th.join();
}

// The tolerance block, in the order the kernels read it (common.cl P_*).
// The pixel filter's width there is params.pixelSigma / sqrt(prep.samples).
std::vector<float> toleranceBlock(const Params& params, const Prepared& prep);

// The plane test (Params::tauP) runs: on, with normals and a Position pass (with
// `--vertex depth` a pixel has no position to take a plane through).
bool planeTest(const Params& params, const Prepared& prep);
// Its bound adds this many times the residual of p's own plane (kernels/common.cl
// PLANE_RESIDUAL): 2 and 4 measured alike, 0 left a motion-blurred sphere speckled, since its
// positions scatter off every plane (docs/quality.md).
inline constexpr float kPlaneResidual = 4.0f;

// A Result for the prepared stack, every plane zero: the one place both the device path
// and the reference build their results.
void beginResult(Result& r, const Prepared& prep);
// Rows [y0, y0 + rows) of the result from host copies of the filtered planes (planeStride
// pixels apart), the residual and the output, starting `skip` pixels into each: a band.
void putRows(Result& r, const Prepared& prep, int y0, int rows, const F4* filtered,
             const F4* residual, const F4* out, std::size_t planeStride, std::size_t skip);
// The whole frame at once: what beginResult and then putRows over every row give, each plane
// built in one pass, the planes shared among the host's threads.
void fillResult(Result& r, const Prepared& prep, const std::vector<F4>& filtered,
                const std::vector<F4>& residual, const std::vector<F4>& out);
// The lights' lone samples (Prepared::loneLights) added to the result's emission and beauty,
// each spread over its 5x5 by Params::loneLightSigma's Gaussian, normalised over the taps
// inside the image: the sample's energy is kept.
void spreadLoneLights(Result& r, const Prepared& prep, const Params& params);
// The emission's input by pixel for shareUnlitEmission (Params::emissionUnlit): 1 where lit
// (a usable sample with a channel above 0, the lights' lone samples already taken out), 0
// where usable and unlit, 2 where unusable, and from kWeakLightSamples samples per pixel 3
// where lit by about one sample (its luminance at most kWeakLightShare / N times the
// brightest lit pixel's of its 5x5); empty where the rule is off. Taken before the prepared
// planes are released.
std::vector<std::uint8_t> emissionLit(const Params& params, const Prepared& prep);
inline constexpr int kWeakLightSamples = 8;
inline constexpr float kWeakLightShare = 1.5f;
// An unlit pixel (0) or one lit by about one sample (3) with at most one lit 4-neighbour (1
// or 3) keeps Params::emissionUnlit of the emission its filter gave it. The rest goes to the
// lit pixels (1 or 3) of its 5x5, in proportion to their filtered emission's luminance times
// exp(-d^2 / (2 kUnlitShareSigma^2)), d their distance (as the filter left them, before any
// pixel gives): the emission's total is kept. The beauty moves with it. A pixel with no lit
// pixel in its 5x5 keeps what it has.
void shareUnlitEmission(Result& r, const Prepared& prep, const Params& params,
                        const std::vector<std::uint8_t>& lit);
// Wide enough that what is given back spreads over the lit side of the edge rather than onto
// the one lit neighbour (sigma 0.4, the emission's own filter, raised dining-room's relMSE;
// docs/quality.md).
inline constexpr float kUnlitShareSigma = 2.0f;
// The direct diffuse light's energy (Params::restoreSigma, docs/algorithm.md): the plane it
// applies to (the full-resolution DiffuseLight of a stack with light and colour planes,
// from kRestoreSamples samples per pixel, with the outlier clamp), else -1.
int restorePlane(const Params& params, const Prepared& prep);
// Every plane whose energy is restored, with the margin of its factor: restorePlane's (its
// margin Params::restoreMargin below kRestoreSamples, 0 above), then below kRestoreSamples
// the glossy and the transmission light (Params::restoreGlossy) under the same conditions.
struct RestoreEntry {
  int plane;
  double margin;
};
std::vector<RestoreEntry> restorePlanes(const Params& params, const Prepared& prep);
// The direct diffuse light's oriented estimate (Params::orientSigma, docs/algorithm.md): the
// plane it applies to (the full-resolution DiffuseLight, with the photometric tests and a
// descriptor per component), else -1.
int orientPlane(const Params& params, const Prepared& prep);
// Per pixel of that plane (nx, ny, t, 0): the direction across its input's structure (the
// structure tensor's major eigenvector, the luminance blurred by kOrientPreSigma, the tensor
// over kOrientRho on the kOrientCell grid, geometric edges left out) and the weight t at
// which the oriented estimate may replace the filtered value (coherence and relative
// gradient ramps; 0 where the pixel has no hit, the gradients within kOrientEdge pixels of
// a geometric edge out of the tensor). Empty where orientPlane is -1.
// `reuse`, when given, lends its storage (it is left empty).
std::vector<F4> orientation(const Params& params, const Prepared& prep,
                            std::vector<F4>* reuse = nullptr);
inline constexpr float kOrientPreSigma = 2.0f;
inline constexpr float kOrientRho = 10.0f;
inline constexpr int kOrientCell = 4;
inline constexpr int kOrientEdge = 3;
inline constexpr float kOrientCoherence0 = 0.1f, kOrientCoherence1 = 0.3f;
inline constexpr float kOrientGradient0 = 0.05f, kOrientGradient1 = 0.08f;
// kernels/common.cl ORIENT_MIN_WEIGHT, ORIENT_Z0, ORIENT_Z1.
inline constexpr float kOrientMinWeight = 12.0f, kOrientZ0 = 1.0f, kOrientZ1 = 2.0f;
inline constexpr float kOrientCut = 9.0f;  // ORIENT_CUT: the Gaussian's exponent left out beyond
inline constexpr float kOrientSeFloor = 1e-2f;  // ORIENT_SE_FLOOR: the error's floor, of the mean
// Those planes' input luminance summed over cells of kRestoreCell x kRestoreCell pixels, row
// by row, one plane's cells after another's in restorePlanes' order (empty where it has none):
// taken before the prepared planes are released.
std::vector<double> restoreInput(const Params& params, const Prepared& prep);
// Scales each of the result's planes by the ratio of the input's blurred cells to the
// output's (1 to kRestoreCap, less the entry's margin and at least 1, bilinear between cell
// centres), and adds what that adds to the beauty.
void restoreLight(Result& r, const Prepared& prep, const Params& params,
                  const std::vector<double>& input);
inline constexpr int kRestoreCell = 16;
inline constexpr float kRestoreCap = 2.0f;
// The glossy light's energy (Params::glossyShare, docs/algorithm.md): the plane it applies to
// (the full-resolution GlossyLight, from kGlossySamples samples per pixel, with the outlier
// clamp and a coarse level), else -1.
int glossyPlane(const Params& params, const Prepared& prep);
// That plane's input luminance summed over cells of kGlossyCell x kGlossyCell pixels (empty
// where glossyPlane is -1): taken before the prepared planes are released.
std::vector<double> glossyInput(const Params& params, const Prepared& prep);
// Where the share of the glossy light the clamp took (1 - output / input, the cells blurred
// by Gaussians of kGlossyWide and kGlossyNarrow pixels, the smaller share) exceeds
// Params::glossyShare, blends the result's plane towards the coarse level's value (bilinear
// over the coarse pixels whose geometry agrees, as the merge reads it) by
// (share - glossyShare) / kGlossyRamp, at most 1, and adds the change to the beauty. Reads
// prep.geo0, geo1 and prep.coarse.
void restoreGlossy(Result& r, const Prepared& prep, const Params& params,
                   const std::vector<double>& input);
inline constexpr int kGlossyCell = 8;
inline constexpr float kGlossyWide = 32.0f, kGlossyNarrow = 6.0f, kGlossyRamp = 0.4f;

// The frame-mean luminance of each descriptor plane (the beauty when the descriptor is
// shared), after demodulation, summed per row in float as the row_sums kernel does: the
// eps_abs floor of a tile must come from the whole frame. 0 for a plane without a descriptor
// slot (descriptorSlots), which needs none.
std::vector<float> frameMeans(const Prepared& prep, const Params& params);
// The same for the planes `slot` describes (descriptorSlots of another level's pass).
std::vector<float> frameMeans(const Prepared& prep, const Params& params,
                              const std::vector<int>& slot);

// Rows [y0, y1) of a prepared stack: the tile a band of the fast pass filters.
Prepared rowsOf(const Prepared& prep, int y0, int y1);

// The descriptor slots of the fast kernels: slot[c] for plane c, -1 when the filter reads no
// descriptor of it (colour planes without --color-filter descriptor, every plane of the
// geometry-only filter); with a shared descriptor every plane reads slot 0.
std::vector<int> descriptorSlots(const Params& params, const Prepared& prep);

// Build-time switches for the kernels (-D...), from the parameters and the plan.
std::string kernelDefines(const Params& params, const Prepared& prep);

// Below this a colour channel does not demodulate: the light keeps it (docs/algorithm.md,
// Components).
inline constexpr float kMinColour = 1e-3f;

// Mirrors and glass (Params::seenAlbedo, prepare.cpp seeThroughMirrors): a pixel has no diffuse
// colour below kSeenNoDiffuse (luminance), a specular component counts from kSeenMinColour;
// the decision's Gaussian (pixels), the local variation's floor, and the smallest colour
// channel the light is divided by.
inline constexpr float kSeenNoDiffuse = 0.005f;
inline constexpr float kSeenMinColour = 0.01f;
inline constexpr float kSeenAlbedoSigma = 8.0f;
inline constexpr float kSeenVariationFloor = 1e-4f;
inline constexpr float kSeenMinChannel = 1e-4f;
// Params::seenLoose: a pixel's albedo seen is clean where its local variation is below
// kSeenClean; the loose vote counts fully where the Gaussian share of clean pixels around it
// is kSeenCleanShare1 or more, not at all below kSeenCleanShare0.
inline constexpr float kSeenClean = 0.2f;
inline constexpr float kSeenCleanShare0 = 0.5f, kSeenCleanShare1 = 0.8f;
// Below 8 spp (Params::seenGuide, prepare.cpp seenGuide): a pixel has no diffuse colour below
// this luminance.
inline constexpr float kSeenGuideNoDiffuse = 1e-4f;

// Below this 1 - |Denoising Normal| is rounding, not escaped samples (Prepared::geo0).
// The hit fraction counts from this many samples per pixel: at 2 and 4 it is a coin toss of
// few samples, and splitting by it cost SSIM on room and veach-mis (docs/quality.md).
inline constexpr int kHitFractionSamples = 8;
inline constexpr float kHitFractionFloor = 0.01f;

// Whether a pixel of kind kp takes samples from one of kind kq (kernels/common.cl
// kind_takes): kinds within tol (the same kind, or surfaces of near hit fractions), or, for a
// settled pixel (K + 0.5, settleEscaped in prepare.cpp), the plain kind K it was settled into.
// A settled pixel's own sample belongs to its first kind's image, so it goes to no pixel but
// the settled ones.
inline float kindBase(float k) { return k - std::floor(k) >= 0.5f ? std::floor(k) : k; }
inline bool kindTakes(float kp, float kq, float tol) {
  return std::fabs(kq - kp) <= tol || kq == kindBase(kp);
}

inline float luminance(const F4& v) { return 0.2126f * v.x + 0.7152f * v.y + 0.0722f * v.z; }

// The outlier bound of a pixel of kind kp whose interval is [lo, hi] (Params::kOutEscaped,
// kernels/common.cl escaped_bound): on the escaped kind (kKindEscaped, not settled) at most
// hi + k (hi - lo). What a mirror shows is exact but at its edges, so a sample brighter than
// the pixel's interval is a share of what lies across an edge, not noise to average in.
inline constexpr float kKindEscaped = 2.0f;
inline float escapedBound(float bound, float lo, float hi, float kp, float k) {
  return kp == kKindEscaped && k >= 0.0f ? std::min(bound, hi + k * (hi - lo)) : bound;
}

// The covered-share test on the glossy light (Params::coverRatio, kernels/common.cl
// cover_edge and cover_refuses). A partly covered surface pixel (kind in (1, 1.5)) is at an
// edge when its kind agrees within kCoverTol (hit fractions within 0.05) with both
// neighbours in its row or both in its column; kl, kr, ku, kd are theirs, -1 outside the
// image. Such a pixel p refuses a sample q of lower hit fraction (a higher kind) whose
// glossy luminance lq exceeds ratio lp + kCoverFloor.
inline constexpr float kCoverTol = 0.25f * 0.05f;
inline constexpr float kCoverFloor = 0.01f;
inline bool coverEdge(float kp, float kl, float kr, float ku, float kd) {
  if (!(kp > 1.0f && kp < 1.5f)) return false;
  return (std::fabs(kl - kp) <= kCoverTol && std::fabs(kr - kp) <= kCoverTol) ||
         (std::fabs(ku - kp) <= kCoverTol && std::fabs(kd - kp) <= kCoverTol);
}
inline bool coverRefuses(float kp, float kq, float lp, float lq, float ratio) {
  return kq > kp && lq > ratio * lp + kCoverFloor;
}
// A thin dark line (Params::darkRun; kernels/common.cl dark_line): the pixel's own sample
// usable (luminance lp), its `run` neighbours on each side along its column (or row) usable
// and at most kLineDark lp + kCoverFloor, and its two neighbours on one side across above
// ratio lp + kCoverFloor with a kind above kLineKind (a hit fraction below 0.9, escaped, or
// a light). lum(dx, dy) and kind(dx, dy) are p's neighbour's luminance (-1 where unusable or
// outside the image) and kind (-1 outside).
inline constexpr float kLineDark = 2.0f;
inline constexpr float kLineKind = 1.025f;
template <class Lum, class Kind>
bool darkLine(float lp, int run, float ratio, Lum lum, Kind kind) {
  const float dark = kLineDark * lp + kCoverFloor, lim = ratio * lp + kCoverFloor;
  auto isDark = [&](int dx, int dy) {
    const float l = lum(dx, dy);
    return l >= 0.0f && l <= dark;
  };
  auto isBright = [&](int dx, int dy) { return lum(dx, dy) > lim && kind(dx, dy) > kLineKind; };
  bool col = true, row = true;
  for (int i = 1; i <= run; ++i) {
    col = col && isDark(0, -i) && isDark(0, i);
    row = row && isDark(-i, 0) && isDark(i, 0);
  }
  col = col && ((isBright(-1, 0) && isBright(-2, 0)) || (isBright(1, 0) && isBright(2, 0)));
  row = row && ((isBright(0, -1) && isBright(0, -2)) || (isBright(0, 1) && isBright(0, 2)));
  return col || row;
}

// A light's straight edge (Params::emissionEdge; kernels/stages.cl straight_edge).
// state(dx, dy) of p's neighbour: 1 where its emission is lit (a usable sample with a
// channel above 0), 0 where usable and unlit, -1 where unusable or outside the image; lum(dx,
// dy) its emission's luminance. A run is 2 run + 1 pixels along a column (axis 0) or a row
// (axis 1), centred on p's row (column). Where p's own run is usable and partly lit, and
// within kEdgeReach pixels across one side has a run all unlit and the other one all lit and
// even (its largest luminance at most kEdgeEven times its smallest: one light's radiance, not
// a 16 spp edge's shares of it), the edge is straight there: 1 for the column, else 2 for
// the row, else 0. From kEdgeSpreadSamples samples per pixel the pixel's own run must also
// hold one share of the light: with m its mean luminance, L the largest of the lit runs'
// largest luminance and N the samples per pixel, its variance (over 2 run) at most
// kEdgeSpread times that of a share m / L counted from N samples, m (L - m) / N. A run whose
// light falls from the lit side's level to none along it (an edge that leaves the run, a
// stem before a window) is no straight edge.
inline constexpr int kEdgeReach = 2;
inline constexpr float kEdgeEven = 1.25f;
inline constexpr int kEdgeSpreadSamples = 2;
inline constexpr float kEdgeSpread = 3.0f;
template <class State, class Lum>
int straightEdge(int run, State state, Lum lum, int samples = 1) {
  for (int axis = 0; axis < 2; ++axis) {
    auto at = [&](int across, int along) {
      return axis == 0 ? state(across, along) : state(along, across);
    };
    auto all = [&](int across, int v) {
      for (int i = -run; i <= run; ++i)
        if (at(across, i) != v) return false;
      return true;
    };
    float level = 0.0f;  // the lit runs' largest luminance
    auto lit = [&](int across) {
      if (!all(across, 1)) return false;
      float lo = 0.0f, hi = 0.0f;
      for (int i = -run; i <= run; ++i) {
        const float l = axis == 0 ? lum(across, i) : lum(i, across);
        lo = i == -run ? l : std::min(lo, l), hi = i == -run ? l : std::max(hi, l);
      }
      if (!(hi <= kEdgeEven * lo)) return false;
      level = std::max(level, hi);
      return true;
    };
    bool usable = run > 0;
    for (int i = -run; i <= run; ++i) usable = usable && at(0, i) >= 0;
    if (!usable || all(0, 0) || all(0, 1)) continue;
    bool lowOn = false, lowOff = false, highOn = false, highOff = false;
    for (int d = 1; d <= kEdgeReach; ++d) {
      const bool lo = lit(-d), hi = lit(d);  // both evaluated: each may raise the level
      lowOn = lowOn || lo, lowOff = lowOff || all(-d, 0);
      highOn = highOn || hi, highOff = highOff || all(d, 0);
    }
    if (!((lowOff && highOn) || (lowOn && highOff))) continue;
    if (samples >= kEdgeSpreadSamples) {
      float m = 0.0f, ss = 0.0f;
      for (int i = -run; i <= run; ++i) m += axis == 0 ? lum(0, i) : lum(i, 0);
      m /= float(2 * run + 1);
      for (int i = -run; i <= run; ++i) {
        const float e = (axis == 0 ? lum(0, i) : lum(i, 0)) - m;
        ss += e * e;
      }
      if (ss * float(samples) > kEdgeSpread * float(2 * run) * std::max(m * (level - m), 0.0f))
        continue;
    }
    return axis + 1;
  }
  return 0;
}

// Pixel angle (radians per pixel) from the field of view, or estimated from position and
// depth, or a 50 mm lens (39.6 degrees) when neither is known.
float estimatePixelAngle(const StackView& stack, float fovDegrees);

}  // namespace fhd::detail
