// SPDX-License-Identifier: Apache-2.0
// The scalar C++ reference of every kernel: the oracle of the kernel tests. Each function
// mirrors one kernel of kernels/*.cl, operation for operation, in float.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "prepare.hpp"

namespace fhd::reference {

struct Interval {
  float lo = 0, hi = 0, centre = 0, valid = 0;  // as descriptor.cl writes intv
  float bound = 0;  // the outlier bound (descriptor.cl writes it into the descriptor's s7)
  // With OutlierBound::Near, the bound of the samples within p's 5x5: the 5x5 less its
  // largest sample (descriptor.cl writes it into nearb); else bound.
  float nearBound = 0;
};
using Descriptor = std::array<float, 8>;

// The values a decision near its threshold may have set, for the kernel tests: one flag per
// plane and pixel, indexed as the F4 vectors (or one per pixel for a whole result). A decision
// is near when its two sides differ by at most kNear of the larger. Only decisions with a side
// that OpenCL does not fix to the bit are tracked: the descriptor distance and magnitude (from
// sincos) and the geometric tests (dot, length and fused multiply-adds in the kernels), whose
// last bits may take a near decision the other way. The intervals, the luminances and the
// outlier bound are sorting, +, -, * and / in the same order as the kernels, equal to the bit
// where division is correctly rounded (PoCL), so their ties, common with half-float inputs
// (intervals [-0.25, 0.25] and [0.25, 0.75]), are decided alike. Every value a near decision
// feeds, in its stage and the later ones, is flagged. Continuous choices (the outlier clamp,
// smooth weights, the starved blend) need no flag.
using Flags = std::vector<unsigned char>;
constexpr float kNear = 1e-6f;
inline bool near(float a, float b) {
  const float m = std::max(std::fabs(a), std::fabs(b));
  return std::fabs(a - b) <= kNear * m;
}

// The descriptor of one window of luminances (docs/algorithm.md, Descriptor). n >= 1. The
// outlier bound from the interval of the window, or of the window less its largest sample
// when params.outlierBound is LeaveOneOut (Auto is resolved by the caller: denoise() does;
// with Near, the latter is iv.nearBound and the former iv.bound),
// and with drop2 less its two largest where the third is under the bound that gives
// (detail::leaveOut 2). *nearThreshold (when given) is set if the magnitude is near its
// threshold (the phase is then removed, or not), or the third sample near that bound.
void describe(const float* values, int n, const Params& params, float epsAbs, Interval& iv,
              Descriptor& d, bool* nearThreshold = nullptr, bool drop2 = false);

// Mean luminance of the usable samples of a plane, as the engine computes it for eps_abs.
float frameMean(const detail::F4* plane, int width, int height);

// descriptor.cl: intervals and descriptors of one plane.
// eps_abs is relative to the frame-mean luminance of `meanOf` (the plane itself when null).
// With `out`, a pixel is flagged where its window reads a flagged sample (`in`, per pixel of
// this plane) or its magnitude is near. With `kinds` (geo0, Params::kindStats) a pixel's
// window counts only the neighbours of its kind (detail::kindTakes within kindTol).
// With drop2, describe()'s bound less the two largest samples.
void descriptors(const detail::F4* plane, int width, int height, const Params& params,
                 std::vector<Interval>& intv, std::vector<Descriptor>& desc,
                 const detail::F4* meanOf = nullptr, const unsigned char* in = nullptr,
                 Flags* out = nullptr, const detail::F4* kinds = nullptr, float kindTol = 0.0f,
                 bool drop2 = false);

// combine.cl demodulate, in place on prep.planes.
void demodulate(detail::Prepared& prep);
// combine.cl residual and combine.
std::vector<detail::F4> residual(const detail::Prepared& prep);
// With `pixels`, a pixel is flagged where one of the planes it sums is (`in`).
std::vector<detail::F4> combine(const detail::Prepared& prep, const std::vector<detail::F4>& f,
                                const std::vector<detail::F4>& res, const Flags* in = nullptr,
                                Flags* pixels = nullptr);
// kernels/common.cl plane_bound2 at every pixel: the plane test's squared bound, tau_p
// footprints plus kPlaneResidual times the residual of the pixel's own plane.
std::vector<float> planeBounds(const detail::Prepared& prep, float tauP);

// filter.cl: every plane, with intv/desc per plane (or one shared plane).
// With `out`: a value is flagged where a test it depends on is near, or it averages a flagged
// input sample (`in`, per plane) or reads a flagged descriptor (`descIn`, per descriptor).
std::vector<detail::F4> filter(const detail::Prepared& prep, const Params& params,
                               const std::vector<Interval>& intv,
                               const std::vector<Descriptor>& desc, const Flags* in = nullptr,
                               const Flags* descIn = nullptr, Flags* out = nullptr,
                               std::vector<detail::F4>* oriented = nullptr);
// common.cl orient_result: the oriented estimate's value and, in *t, its weight.
detail::F4 orientResult(const detail::F4& b, const detail::F4& a, float ws, bool usable,
                        const detail::F4& oa, float ows, float ow2, float ol, float ol2, float ot,
                        float starved, float* t);

// stages.cl pixel_filter: prep.planes with every colour plane through the 3x3 pixel filter.
// With `out`, the colour planes are flagged where a geometric test is near.
std::vector<detail::F4> pixelFilter(const detail::Prepared& prep, const Params& params,
                                    Flags* out = nullptr);
// stages.cl edge_blend: `f` with every plane of detail::edgePlane through the 3x3 Gaussian of
// Params::edgeSigma over every usable neighbour. With `flags`, a pixel's flag of a blended
// plane becomes the OR of its 3x3's.
std::vector<detail::F4> edgeBlend(const detail::Prepared& prep, const Params& params,
                                  const std::vector<detail::F4>& f, Flags* flags = nullptr);
// The coarse grid of `factor` x `factor` blocks (prepare.cpp detail::downsample, which the
// engine runs on the host too), with `out`: every plane of a block whose mean normal is near
// the length test flagged.
detail::Prepared downsample(const detail::Prepared& prep, int factor, Flags* out = nullptr);
// stages.cl coarse_merge: the coarse level's result (prep.coarse) into the filtered planes.
// With `flags` (the fine planes', updated) and `coarseIn` (the coarse pass's): a merged value
// is flagged where it reads a flagged coarse value or a geometric test is near.
void merge(const detail::Prepared& prep, const Params& params, std::vector<detail::F4>& filt,
           Flags* flags = nullptr, const Flags* coarseIn = nullptr);

// referenceDenoise, and with `pixels` a flag per pixel of the result where a decision near
// its threshold may have set the beauty or a component.
Result denoise(const AovStack& stack, const Params& params, Flags* pixels);

}  // namespace fhd::reference
