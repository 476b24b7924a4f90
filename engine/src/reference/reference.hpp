// SPDX-License-Identifier: Apache-2.0
// The scalar C++ reference of every kernel: the oracle of the kernel tests. Each function
// mirrors one kernel of kernels/*.cl, operation for operation, in float.
#pragma once
#include <array>
#include <vector>

#include "prepare.hpp"

namespace fhd::reference {

struct Interval {
  float lo = 0, hi = 0, centre = 0, valid = 0;  // as descriptor.cl writes intv
};
using Descriptor = std::array<float, 8>;

// The descriptor of one window of luminances (ALGORITHM.md 2, steps 2 to 8). n >= 1.
void describe(const float* values, int n, const Params& params, float epsAbs, Interval& iv,
              Descriptor& d);

// Mean luminance of the usable samples of a plane, as the engine computes it for eps_abs.
float frameMean(const detail::F4* plane, int width, int height);

// descriptor.cl: intervals and descriptors of one plane.
// eps_abs is relative to the frame-mean luminance of `meanOf` (the plane itself when null).
void descriptors(const detail::F4* plane, int width, int height, const Params& params,
                 std::vector<Interval>& intv, std::vector<Descriptor>& desc,
                 const detail::F4* meanOf = nullptr);

// combine.cl demodulate, in place on prep.planes.
void demodulate(detail::Prepared& prep);
// combine.cl residual and combine.
std::vector<detail::F4> residual(const detail::Prepared& prep);
std::vector<detail::F4> combine(const detail::Prepared& prep, const std::vector<detail::F4>& f,
                                const std::vector<detail::F4>& res);
// filter.cl: every plane, with intv/desc per plane (or one shared plane).
std::vector<detail::F4> filter(const detail::Prepared& prep, const Params& params,
                               const std::vector<Interval>& intv,
                               const std::vector<Descriptor>& desc);

// stages.cl pixel_filter: prep.planes with every colour plane through the 3x3 pixel filter.
std::vector<detail::F4> pixelFilter(const detail::Prepared& prep, const Params& params);
// stages.cl coarse_down: the coarse grid of `factor` x `factor` blocks, at level 1: the
// light planes, the beauty and the guides (the colour planes unusable).
detail::Prepared downsample(const detail::Prepared& prep, int factor);
// stages.cl coarse_merge: the coarse level's result (prep.coarse) into the filtered planes.
void merge(const detail::Prepared& prep, const Params& params, std::vector<detail::F4>& filt);

}  // namespace fhd::reference
