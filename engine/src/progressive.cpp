// SPDX-License-Identifier: Apache-2.0
// Progressive accumulation with the tolerance schedule tau(n) = tau(1) n^-alpha.
#include <algorithm>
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

ProgressiveParams resolved(const ProgressiveParams& pp) {
  ProgressiveParams r = pp;
  const bool mean = pp.mode == ProgressiveMode::Mean;
  if (r.alpha < 0.0f) r.alpha = mean ? 0.0f : 0.25f;
  if (r.blendFrom <= 0) r.blendFrom = mean ? 16 : 2;
  return r;
}

Progressive::Progressive(const DeviceInfo& device, const Params& params,
                         const ProgressiveParams& pp)
    : Progressive(std::make_unique<Denoiser>(device), pp) {
  base_ = params;
  validateParams(base_);
}

Progressive::Progressive(std::unique_ptr<Denoiser> denoiser, const ProgressiveParams& pp)
    : dn_(std::move(denoiser)), pp_(resolved(pp)) {
  if (!dn_) throw Error(ErrorCode::InvalidArgument, "Progressive: no Denoiser given");
  base_ = dn_->params();
  if (!std::isfinite(pp.alpha))
    throw Error(ErrorCode::InvalidArgument,
                "ProgressiveParams::alpha must be finite (>= 0, or negative for automatic)");
}

Progressive::~Progressive() = default;

float Progressive::scale(int n) const { return std::pow(float(n), -pp_.alpha); }
bool Progressive::filters(int n) const { return base_.tauD * scale(n) >= pp_.stopTauD; }

Result Progressive::filterWith(const AovStack& stack, int n) {
  Params p = base_;
  p.scheduleScale = scale(n);
  p.scheduleGeometry = pp_.scheduleGeometry;
  if (!filters(n)) p.radius = 0;  // the identity: the estimator is the plain mean from here
  dn_->setParams(p);
  dn_->commit();
  Result r = dn_->execute(stack);
  r.filtered = filters(n);
  return r;
}

namespace {
void addPlane(std::vector<float>& dst, const std::vector<float>& src) {
  for (std::size_t i = 0; i < dst.size(); ++i) dst[i] += src[i];
}
// The colour a light plane is multiplied by in the beauty (prepare.cpp's plan), if any.
bool colourOf(Role light, Role& colour) {
  switch (light) {
    case Role::DiffuseLight:
    case Role::DiffuseIndirect:
      colour = Role::DiffuseColor;
      return true;
    case Role::GlossyLight:
      colour = Role::GlossyColor;
      return true;
    case Role::TransmissionLight:
      colour = Role::TransmissionColor;
      return true;
    default:
      return false;
  }
}
}  // namespace

void Progressive::add(const AovStack& frame) {
  if (n_ == 0) {
    first_ = AovStack{};
    first_.width = frame.width;
    first_.height = frame.height;
    first_.fovDegrees = frame.fovDegrees;
    first_.fovWidth = frame.fovWidth;
    first_.samples = std::max(frame.samples, 1);  // per frame
    for (const auto& [role, plane] : frame.planes) {
      first_.planes[role].channels = plane.channels;
      sum_[role].assign(plane.data.size(), 0.0);
      count_[role].assign(plane.data.size(), 0);
      Role col = Role::Beauty;
      if (colourOf(role, col) && frame.has(col) && frame.at(col).channels == plane.channels) {
        sumCL_[role].assign(plane.data.size(), 0.0);
        sumC_[role].assign(plane.data.size(), 0.0);
      }
    }
    sumSq_.assign(frame.at(Role::Beauty).data.size(), 0.0);
  } else {
    if (frame.width != first_.width || frame.height != first_.height)
      throw Error(ErrorCode::BadInput,
                  "frame " + std::to_string(n_ + 1) + " is " + std::to_string(frame.width) + "x" +
                      std::to_string(frame.height) + ", frame 1 is " +
                      std::to_string(first_.width) + "x" + std::to_string(first_.height));
    for (const auto& kv : first_.planes) {
      if (!frame.has(kv.first))
        throw Error(ErrorCode::BadInput, "frame " + std::to_string(n_ + 1) + " has no " +
                                             roleName(kv.first) + " plane, frame 1 has one");
      const Plane& p = frame.at(kv.first);
      if (p.channels != kv.second.channels || p.data.size() != sum_.at(kv.first).size())
        throw Error(ErrorCode::BadInput,
                    "frame " + std::to_string(n_ + 1) + "'s " + roleName(kv.first) + " plane has " +
                        std::to_string(p.channels) + " channels, frame 1's has " +
                        std::to_string(kv.second.channels));
    }
  }
  ++n_;
  // Unfiltered running mean of every plane, each value over the frames where it was usable.
  for (auto& [role, sums] : sum_) {
    const std::vector<float>& v = frame.at(role).data;
    std::vector<int>& cnt = count_[role];
    for (std::size_t i = 0; i < sums.size(); ++i)
      if (std::isfinite(v[i])) sums[i] += v[i], ++cnt[i];
  }
  // A light's mean weighted by its colour: Cycles accumulates colour x light and the colour
  // over the samples and writes their ratio as the light pass, so a pixel's mean colour x
  // mean light is its mean contribution only this way (a plain mean of the lights is not,
  // where the colour changes from frame to frame: a texture or an edge within the pixel).
  for (auto& [role, cl] : sumCL_) {
    Role col = Role::Beauty;
    colourOf(role, col);
    const std::vector<float>& l = frame.at(role).data;
    const std::vector<float>& c = frame.at(col).data;
    std::vector<double>& cs = sumC_[role];
    for (std::size_t i = 0; i < cl.size(); ++i)
      if (std::isfinite(l[i]) && std::isfinite(c[i]) && c[i] > 0.0f)
        cl[i] += double(c[i]) * l[i], cs[i] += c[i];
  }
  const std::vector<float>& b = frame.at(Role::Beauty).data;
  for (std::size_t i = 0; i < sumSq_.size(); ++i)
    if (std::isfinite(b[i])) sumSq_[i] += double(b[i]) * b[i];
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
        filteredSum_.inputStats[role].zeroNormals += st.zeroNormals;
      }
      for (const auto& [stage, ms] : r.stageMs) filteredSum_.stageMs[stage] += ms;
      for (const auto& [step, ms] : r.hostMs) filteredSum_.hostMs[step] += ms;
      filteredSum_.totalMs += r.totalMs;
      filteredSum_.filtered = r.filtered;
    }
  }
}

Result Progressive::result() {
  if (n_ == 0) throw Error(ErrorCode::InvalidArgument, "no frames were added");
  Result r;
  if (pp_.mode == ProgressiveMode::Mean) {
    r = filterWith(meanStack(), n_);
  } else {
    r = filteredSum_;
    const float inv = 1.0f / float(n_);
    for (float& v : r.beauty.data) v *= inv;
    for (float& v : r.residual.data) v *= inv;
    for (auto& kv : r.components)
      for (float& v : kv.second.data) v *= inv;
  }
  blend(r);
  return r;
}

std::vector<float> Progressive::meanOf(Role role, float unusable) const {
  const auto& s = sum_.at(role);
  const auto& c = count_.at(role);
  std::vector<float> m(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) m[i] = c[i] > 0 ? float(s[i] / c[i]) : unusable;
  const auto w = sumCL_.find(role);
  if (w != sumCL_.end()) {  // where no frame had a colour, the plain mean of the light
    const std::vector<double>& cs = sumC_.at(role);
    for (std::size_t i = 0; i < m.size(); ++i)
      if (cs[i] > 0.0) m[i] = float(w->second[i] / cs[i]);
  }
  return m;
}

AovStack Progressive::meanStack() const {
  if (n_ == 0) throw Error(ErrorCode::InvalidArgument, "no frames were added");
  AovStack mean = first_;
  mean.samples = first_.samples * n_;  // the running mean holds n frames' samples
  for (auto& [role, plane] : mean.planes) plane.data = meanOf(role, std::nanf(""));
  return mean;
}

// Per tile T, with A the running mean and F the filtered estimate of the beauty:
//   V = mean over T of Var(A) = s^2 / n (s^2 the frames' sample variance),
//   B = max(0, mean over T of |F - A|^2 - V), the filter's squared bias,
// and out = w F + (1 - w) A with w = V / (V + B): the weight that minimises w^2 B +
// (1 - w)^2 V, the error of the blend when F's own variance is small against A's. At n = 1
// there is no variance to measure and w = 1, and so up to blendFrom frames, whose sample
// variance is too noisy to weigh by (docs/quality.md). The components blend with the same
// weight.
void Progressive::blend(Result& r) {
  weights_.clear();
  if (pp_.blendTile <= 0 || n_ < std::max(2, pp_.blendFrom)) return;
  const int W = first_.width, H = first_.height, T = pp_.blendTile;
  const int tx = (W + T - 1) / T, ty = (H + T - 1) / T;
  const Plane acc = accumulatedBeauty();
  const auto& cnt = count_.at(Role::Beauty);
  const auto& sum = sum_.at(Role::Beauty);
  const int ch = first_.planes.at(Role::Beauty).channels;
  weights_.assign(std::size_t(tx) * ty, 1.0f);
  for (int by = 0; by < ty; ++by)
    for (int bx = 0; bx < tx; ++bx) {
      double v = 0, d = 0;
      std::size_t m = 0;
      for (int y = by * T; y < std::min(H, (by + 1) * T); ++y)
        for (int x = bx * T; x < std::min(W, (bx + 1) * T); ++x) {
          const std::size_t i = std::size_t(y) * W + x;
          for (int k = 0; k < 3; ++k) {
            const std::size_t j = i * ch + std::min(k, ch - 1);
            const double c = cnt[j];
            if (c < 2) continue;
            const double mean = sum[j] / c;
            const double var = std::max(0.0, (sumSq_[j] - c * mean * mean) / (c - 1));
            v += var / c;
            const double e = double(r.beauty.data[3 * i + k]) - acc.data[3 * i + k];
            d += e * e;
            ++m;
          }
        }
      if (m == 0) continue;
      v /= double(m), d /= double(m);
      const double bias = std::max(0.0, d - v);
      weights_[std::size_t(by) * tx + bx] = v + bias > 0 ? float(v / (v + bias)) : 1.0f;
    }
  auto mix = [&](std::vector<float>& f, const std::vector<float>& a, int channels) {
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const float w = blendWeightAt(x, y);
        const std::size_t i = (std::size_t(y) * W + x) * channels;
        for (int k = 0; k < channels; ++k) f[i + k] = w * f[i + k] + (1.0f - w) * a[i + k];
      }
  };
  mix(r.beauty.data, acc.data, 3);
  for (auto& [role, plane] : r.components) {
    // The albedo plane is the demodulation colour (near-black channels set to 1), not a mean.
    if (role == Role::Albedo || !sum_.count(role) ||
        first_.planes.at(role).channels != plane.channels)
      continue;
    mix(plane.data, meanOf(role), plane.channels);
  }
}

float Progressive::blendWeightAt(int x, int y) const {
  if (weights_.empty()) return 1.0f;
  const int T = pp_.blendTile, tx = (first_.width + T - 1) / T, ty = (first_.height + T - 1) / T;
  // Bilinear between the centres of the tiles around (x, y), so that no tile edge shows.
  const float fx = std::clamp((x + 0.5f) / T - 0.5f, 0.0f, float(tx - 1));
  const float fy = std::clamp((y + 0.5f) / T - 0.5f, 0.0f, float(ty - 1));
  const int x0 = int(fx), y0 = int(fy);
  const int x1 = std::min(x0 + 1, tx - 1), y1 = std::min(y0 + 1, ty - 1);
  const float ax = fx - x0, ay = fy - y0;
  auto w = [&](int i, int j) { return weights_[std::size_t(j) * tx + i]; };
  return (1 - ay) * ((1 - ax) * w(x0, y0) + ax * w(x1, y0)) +
         ay * ((1 - ax) * w(x0, y1) + ax * w(x1, y1));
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
