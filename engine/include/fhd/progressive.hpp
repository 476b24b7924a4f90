// SPDX-License-Identifier: Apache-2.0
// fhd::Progressive: one-sample frames of one view accumulated with tightening tolerances
// (docs/algorithm.md, Progressive accumulation), so that the filtered estimate converges to
// the unfiltered mean.
#pragma once
#include <fhd/denoiser.hpp>
#include <memory>

namespace fhd {

enum class ProgressiveMode {
  Frames,  // filter frame n with tau(n) = tau(1) n^-alpha, keep the running mean
  Mean,    // keep the running mean of every plane, filter it with tau(n) (default)
};
template <>
const std::vector<std::pair<std::string, ProgressiveMode>>& enumNames();

struct ProgressiveParams {
  // tau(n) = tau(1) * n^-alpha. Negative: automatic, 0 with Mean (the filter of an n-sample
  // mean already knows n, docs/quality.md), 0.25 with Frames (0.25 against 0.5).
  float alpha = -1.0f;
  float stopTauD = 0.02f;  // filtering switches off once tau_d(n) falls below this
  ProgressiveMode mode = ProgressiveMode::Mean;
  bool scheduleGeometry = false;  // also tighten tau_n and tau_x (off: tau_d alone)
  // Blend the estimate towards the unfiltered running mean, with the weight that minimises
  // the error estimated per tile of blendTile^2 pixels, interpolated between tile centres
  // (docs/algorithm.md, docs/quality.md):
  // the filter's bias stops falling, the running mean's variance does not. 0: no blending.
  int blendTile = 16;
  // The blend from this many frames on (the frames' variance is too noisy a measure before).
  // 0: automatic, 16 with Mean, 2 with Frames.
  int blendFrom = 0;
};
// The parameters with their automatic values resolved for their mode.
ProgressiveParams resolved(const ProgressiveParams& pp);

class Progressive {
 public:
  // Accumulates on its own Denoiser: on `device` with the frame-1 parameters `params`, or
  // the one given (its parameters are frame 1's; it is re-parameterised per frame without a
  // rebuild, tolerances being kernel arguments). Throws Error(InvalidArgument).
  Progressive(const DeviceInfo& device, const Params& params, const ProgressiveParams& pp);
  Progressive(std::unique_ptr<Denoiser> denoiser, const ProgressiveParams& pp);
  ~Progressive();
  Progressive(const Progressive&) = delete;
  Progressive& operator=(const Progressive&) = delete;

  // Adds the next frame. Throws Error(BadInput) when its size or roles differ from frame 1.
  void add(const AovStack& frame);
  int frames() const { return n_; }
  // The scale of every tolerance at frame n, and whether frame n is filtered at all.
  float scale(int n) const;
  bool filters(int n) const;

  // The current estimate (beauty and components). Frames mode: the running mean of the
  // filtered frames; Mean mode: the running mean, filtered with tau(n).
  Result result();
  // The unfiltered running mean of the beauty (RGB), for comparison.
  Plane accumulatedBeauty() const;
  // The unfiltered running mean of every plane: what Mean mode filters. A light plane whose
  // colour plane is in the frames is the mean of colour x light over the mean colour (as a
  // renderer accumulates it over samples), so that mean colour x mean light is the mean of
  // the frames' contributions; a value no frame could use is NaN.
  AovStack meanStack() const;
  // The filtered estimate's share per blend tile in the last result() (row-major tiles);
  // empty before the second frame or without blending.
  const std::vector<float>& blendWeights() const { return weights_; }
  // Its parameters, automatic values resolved.
  const ProgressiveParams& params() const { return pp_; }
  // The filtered estimate's share at pixel (x, y): bilinear between the tile centres.
  float blendWeightAt(int x, int y) const;

 private:
  Result filterWith(const AovStack& stack, int n);
  void blend(Result& r);
  std::vector<float> meanOf(Role role, float unusable = 0.0f) const;

  std::unique_ptr<Denoiser> dn_;
  Params base_;
  ProgressiveParams pp_;
  int n_ = 0;
  AovStack first_;                           // frame 1's shape and roles
  std::map<Role, std::vector<double>> sum_;  // per role, sums of usable samples
  std::map<Role, std::vector<int>> count_;   // per role and pixel, usable samples
  std::vector<double> sumSq_;                // beauty: sums of squares, for its variance
  // Per light role with a colour role: sums of colour x light and of the colour, per value.
  std::map<Role, std::vector<double>> sumCL_, sumC_;
  Result filteredSum_;  // Frames mode: sums of the filtered frames
  std::vector<float> weights_;
};

}  // namespace fhd
