// SPDX-License-Identifier: Apache-2.0
// Progressive accumulation with the tolerance schedule tau(n) = tau(1) n^-alpha.
#include <cmath>
#include <fhd/error.hpp>
#include <fhd/progressive.hpp>

namespace fhd {

template <>
const std::vector<std::pair<std::string, ProgressiveMode>>& enumNames() {
  static const std::vector<std::pair<std::string, ProgressiveMode>> t = {
      {"frames", ProgressiveMode::Frames}, {"mean", ProgressiveMode::Mean}};
  return t;
}

Progressive::Progressive(Denoiser& denoiser, const ProgressiveParams& params)
    : dn_(denoiser), base_(denoiser.params()), pp_(params) {
  if (!(pp_.alpha >= 0.0f) || !std::isfinite(pp_.alpha))
    throw Error(ErrorCode::Usage, "--alpha must be finite and >= 0");
}

Progressive::~Progressive() {
  try {
    dn_.setParams(base_);
    dn_.commit();
  } catch (...) {  // destructors never throw; the next commit() reports any problem
  }
}

float Progressive::scale(int n) const { return std::pow(float(n), -pp_.alpha); }
bool Progressive::filters(int n) const { return base_.tauD * scale(n) >= pp_.stopTauD; }

Result Progressive::filterWith(const AovStack& stack, int n) {
  Params p = base_;
  p.scheduleScale = scale(n);
  p.scheduleGeometry = pp_.scheduleGeometry;
  if (!filters(n)) p.radius = 0;  // the identity: the estimator is the plain mean from here
  dn_.setParams(p);
  dn_.commit();
  Result r = dn_.execute(stack);
  r.filtered = filters(n);
  return r;
}

namespace {
void addPlane(std::vector<float>& dst, const std::vector<float>& src) {
  for (std::size_t i = 0; i < dst.size(); ++i) dst[i] += src[i];
}
}  // namespace

void Progressive::add(const AovStack& frame) {
  if (n_ == 0) {
    first_ = AovStack{};
    first_.width = frame.width;
    first_.height = frame.height;
    first_.fovDegrees = frame.fovDegrees;
    for (const auto& [role, plane] : frame.planes) {
      first_.planes[role].channels = plane.channels;
      sum_[role].assign(plane.data.size(), 0.0);
      count_[role].assign(plane.data.size(), 0);
    }
  } else {
    if (frame.width != first_.width || frame.height != first_.height)
      throw Error(ErrorCode::BadInput,
                  "frame " + std::to_string(n_ + 1) + " is " + std::to_string(frame.width) + "x" +
                      std::to_string(frame.height) + ", frame 1 is " +
                      std::to_string(first_.width) + "x" + std::to_string(first_.height));
    for (const auto& kv : first_.planes)
      if (!frame.has(kv.first))
        throw Error(ErrorCode::BadInput, "frame " + std::to_string(n_ + 1) + " has no " +
                                             roleName(kv.first) + " plane, frame 1 has one");
  }
  ++n_;
  // Unfiltered running mean of every plane, each value over the frames where it was usable.
  for (auto& [role, sums] : sum_) {
    const std::vector<float>& v = frame.at(role).data;
    std::vector<int>& cnt = count_[role];
    for (std::size_t i = 0; i < sums.size(); ++i)
      if (std::isfinite(v[i])) sums[i] += v[i], ++cnt[i];
  }
  if (pp_.mode == ProgressiveMode::Frames) {
    Result r = filterWith(frame, n_);
    if (n_ == 1) {
      filteredSum_ = r;
    } else {
      addPlane(filteredSum_.beauty.data, r.beauty.data);
      addPlane(filteredSum_.residual.data, r.residual.data);
      for (auto& [role, plane] : filteredSum_.components)
        addPlane(plane.data, r.components.at(role).data);
      for (const auto& [role, st] : r.inputStats) {
        filteredSum_.inputStats[role].nonFinite += st.nonFinite;
        filteredSum_.inputStats[role].negative += st.negative;
      }
      for (const auto& [stage, ms] : r.stageMs) filteredSum_.stageMs[stage] += ms;
      filteredSum_.totalMs += r.totalMs;
      filteredSum_.filtered = r.filtered;
    }
  }
}

Result Progressive::result() {
  if (n_ == 0) throw Error(ErrorCode::Usage, "no frames were added");
  if (pp_.mode == ProgressiveMode::Mean) {
    AovStack mean = first_;
    for (auto& [role, plane] : mean.planes) {
      const auto& s = sum_.at(role);
      const auto& c = count_.at(role);
      plane.data.resize(s.size());
      for (std::size_t i = 0; i < s.size(); ++i)
        plane.data[i] = c[i] > 0 ? float(s[i] / c[i]) : std::nanf("");
    }
    return filterWith(mean, n_);
  }
  Result r = filteredSum_;
  const float inv = 1.0f / float(n_);
  for (float& v : r.beauty.data) v *= inv;
  for (float& v : r.residual.data) v *= inv;
  for (auto& kv : r.components)
    for (float& v : kv.second.data) v *= inv;
  return r;
}

Plane Progressive::accumulatedBeauty() const {
  Plane p;
  p.channels = 3;
  const auto& s = sum_.at(Role::Beauty);
  const auto& c = count_.at(Role::Beauty);
  const int ch = first_.planes.at(Role::Beauty).channels;
  const std::size_t n = first_.pixels();
  p.data.assign(n * 3, 0.0f);
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      const std::size_t j = i * ch + std::min(k, ch - 1);
      p.data[3 * i + k] = c[j] > 0 ? float(s[j] / c[j]) : 0.0f;
    }
  return p;
}

}  // namespace fhd
