// SPDX-License-Identifier: Apache-2.0
// Exact answers of the scalar reference (docs/algorithm.md, Descriptor and Similarity).
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <fhd/denoiser.hpp>
#include <numeric>
#include <random>

#include "reference/reference.hpp"
#include "synthetic.hpp"

using namespace fhd;
using namespace fhd::test;

namespace {
double dist(const reference::Descriptor& a, const reference::Descriptor& b) {
  double s = 0;
  for (int i = 0; i < 7; ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s);
}
std::vector<float> noise(int n, float mean, float sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(mean, sigma);
  std::vector<float> v(n);
  for (auto& x : v) x = g(rng);
  return v;
}
// The rms difference of a result's beauty from a stack's.
double rmsBeauty(const Result& r, const AovStack& truth) {
  double e = 0;
  const auto& t = truth.at(Role::Beauty).data;
  for (std::size_t i = 0; i < t.size(); ++i)
    e += (r.beauty.data[i] - t[i]) * (r.beauty.data[i] - t[i]);
  return std::sqrt(e / double(t.size()));
}
double meanOf(const std::vector<float>& v, int ch = 0) {
  double s = 0;
  for (std::size_t i = ch; i < v.size(); i += 3) s += v[i];
  return s / (v.size() / 3);
}
double varOf(const std::vector<float>& v, int ch = 0) {
  const double m = meanOf(v, ch);
  double s = 0;
  for (std::size_t i = ch; i < v.size(); i += 3) s += (v[i] - m) * (v[i] - m);
  return s / (v.size() / 3);
}
}  // namespace

// The beauty's first channel at (x, y) of a 40-pixel-wide result.
static float beautyAt40(const Result& r, int x, int y) {
  return r.beauty.data[3 * (std::size_t(y) * 40 + x)];
}

TEST_CASE("A constant image is returned unchanged", "[reference]") {
  const AovStack s = planeStack(
      32, 24, [](int, int, int c) { return 0.3f + 0.2f * c; },
      [](int x, int y) { return 3.0f + 0.001f * (x + y); });
  for (auto sim : {Similarity::Full, Similarity::Geometry}) {
    Params p;
    p.similarity = sim;
    const Result r = referenceDenoise(s, p);
    const auto& in = s.at(Role::Beauty).data;
    for (std::size_t i = 0; i < in.size(); ++i) REQUIRE(r.beauty.data[i] == in[i]);
  }
}

TEST_CASE("All tolerances zero is the identity", "[reference]") {
  const AovStack s = planeStack(
      24, 20, [](int x, int y, int c) { return 0.5f + 0.4f * std::sin(0.7f * x + 1.3f * y + c); },
      [](int x, int y) { return 2.0f + 0.01f * x + 0.02f * y; });
  Params p;
  p.tauD = p.tauN = p.tauX = 0.0f;
  // A window left with the pixel alone is starved and would take the coarse level's value
  // (docs/algorithm.md, "Coarse level"), and the second pass's geometric tests at zero
  // tolerance still accept pixels of equal depth: the identity is the filter's without them,
  // and without the edge blend, which mixes every neighbour whatever the tolerances.
  p.starved = 0.0f;
  p.refineRadius = 0;
  p.edgeSigma = 0.0f;
  const Result r = referenceDenoise(s, p);
  const auto& in = s.at(Role::Beauty).data;
  for (std::size_t i = 0; i < in.size(); ++i)
    REQUIRE(r.beauty.data[i] == Approx(in[i]).epsilon(1e-6));
}

TEST_CASE("The descriptor is invariant under v -> a*v + b and under permutation", "[reference]") {
  Params p;
  p.epsRel = 0.0f;  // the floors that carry units are off: only then is D scale-free
  const std::vector<float> v = noise(25, 1.0f, 0.3f, 11);
  reference::Interval i0, i1;
  reference::Descriptor d0, d1;
  reference::describe(v.data(), 25, p, 1e-12f, i0, d0);
  for (auto [a, b] : {std::pair{2.5f, 0.0f}, {0.1f, 3.0f}, {7.0f, -2.0f}}) {
    std::vector<float> w(v);
    for (auto& x : w) x = a * x + b;
    reference::describe(w.data(), 25, p, 1e-12f, i1, d1);
    CHECK(dist(d0, d1) < 1e-4);
    CHECK(i1.lo == Approx(a * i0.lo + b).epsilon(1e-4));
  }
  std::vector<float> w(v);
  std::mt19937 rng(3);
  for (int k = 0; k < 5; ++k) {
    std::shuffle(w.begin(), w.end(), rng);
    reference::describe(w.data(), 25, p, 1e-12f, i1, d1);
    CHECK(dist(d0, d1) < 1e-5);
  }
}

TEST_CASE("A unimodal and a bimodal window give distant descriptors", "[reference]") {
  // 60 seeded draws of each: windows of one noisy level, and windows that straddle a shadow
  // edge (two levels). Any two unimodal windows are closer than a unimodal and a bimodal one.
  // With the interval floor at kappa 1: the default's 0.5 narrows the interval, which then
  // holds fewer of a window's samples, and trades some of this margin for a tighter interval
  // test (docs/quality.md, "Tolerances and the outlier bound, chosen again").
  Params p;
  p.kappa = 1.0f;
  std::vector<double> same, edge;
  for (unsigned t = 0; t < 60; ++t) {
    std::vector<float> u1 = noise(25, 1.0f, 0.15f, 100 + t), u2 = noise(25, 1.0f, 0.15f, 200 + t);
    std::vector<float> bi = noise(25, 0.0f, 0.05f, 300 + t);
    for (int i = 0; i < 25; ++i) bi[i] += i % 2 ? 0.4f : 1.6f;
    reference::Interval i1, i2, ib;
    reference::Descriptor d1, d2, db;
    reference::describe(u1.data(), 25, p, 1e-6f, i1, d1);
    reference::describe(u2.data(), 25, p, 1e-6f, i2, d2);
    reference::describe(bi.data(), 25, p, 1e-6f, ib, db);
    same.push_back(dist(d1, d2));
    edge.push_back(dist(d1, db));
  }
  std::sort(same.begin(), same.end());
  std::sort(edge.begin(), edge.end());
  INFO("unimodal pairs: median " << same[30] << ", 90th percentile " << same[54]
                                 << "; unimodal-bimodal: median " << edge[30]
                                 << ", 10th percentile " << edge[6]);
  CHECK(edge[30] > 2.0 * same[30]);
  CHECK(edge[6] > same[54]);
}

TEST_CASE("A depth step and a normal step are never crossed", "[reference]") {
  // Left half: depth 1, radiance about 1. Right half: depth 1.5 (or a turned normal) and
  // radiance 1000: one leaked sample would lift a left pixel above 1000/441 > 2.
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(0.5f, 1.5f);
  std::vector<float> v(40 * 30);
  for (auto& x : v) x = u(rng);
  for (bool normalStep : {false, true}) {
    AovStack s = planeStack(
        40, 30, [&](int x, int y, int) { return x < 20 ? v[y * 40 + x] : 1000.0f * v[y * 40 + x]; },
        [&](int x, int) { return normalStep || x < 20 ? 1.0f : 1.5f; });
    s.fovDegrees = 2.5f;  // the pixel footprint of a 640-pixel-wide, 40-degree view
    if (normalStep)
      for (int y = 0; y < 30; ++y)
        for (int x = 20; x < 40; ++x) {
          float* n = &s.planes[Role::Normal].data[3 * (y * 40 + x)];
          n[0] = 0.6f, n[1] = 0.0f, n[2] = 0.8f;  // 37 degrees from the left half's
        }
    for (auto sim : {Similarity::Full, Similarity::Geometry}) {
      Params p;
      p.similarity = sim;
      p.outliers = Outliers::None;
      p.edgeSigma = 0.0f;  // the filter's tests (the edge blend mixes an edge's pixels by design)
      const Result r = referenceDenoise(s, p);
      float worstLeft = 0, leastRight = 1e30f;
      for (int y = 0; y < 30; ++y)
        for (int x = 0; x < 40; ++x) {
          const float o = r.beauty.data[3 * (y * 40 + x)];
          if (x < 20)
            worstLeft = std::max(worstLeft, o);
          else
            leastRight = std::min(leastRight, o);
        }
      INFO("normal step " << normalStep << ", geometry-only " << (sim == Similarity::Geometry));
      CHECK(worstLeft <= 1.5f);
      CHECK(leastRight >= 500.0f);
    }
  }
}

TEST_CASE("The plane test keeps a ledge apart that the vertex test lets through", "[reference]") {
  // A ledge 0.1 in front of the wall (2.7 footprints): within the vertex test's bound at every
  // distance, far outside the plane test's (half a footprint where the wall is flat).
  Params p;
  p.similarity = Similarity::Geometry;
  p.outliers = Outliers::None;
  p.coarseScale = 1, p.refineRadius = 0, p.edgeSigma = 0.0f;
  const AovStack s = ledgeStack(0.1f, 1.0f, 9.0f);
  auto at = [](const Result& r, int x, int y) { return r.beauty.data[3 * (y * 40 + x)]; };
  p.tauP = 0.0f;
  const Result off = referenceDenoise(s, p);
  CHECK(at(off, 19, 15) > 2.0f);  // without it, the ledge's light reaches the wall
  p.tauP = 0.5f;
  const Result on = referenceDenoise(s, p);
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) {
      INFO("x " << x << " y " << y);
      REQUIRE(at(on, x, y) == (x < 20 ? 1.0f : 9.0f));
    }
}

TEST_CASE("A pixel whose neighbours all lie off its plane widens its own plane bound",
          "[reference]") {
  // (10, 15) lies 0.05 in front of the wall (1.4 footprints): each of its neighbours is that
  // far off its plane, so its residual is 0.05 and its bound 0.018 + 4 x 0.05; it takes its
  // whole 5x5. Every other pixel's wall is flat along some line through it (residual 0):
  // they refuse (10, 15) and keep the wall's 1 exactly.
  Params p;
  p.similarity = Similarity::Geometry;
  p.outliers = Outliers::None;
  p.coarseScale = 1, p.refineRadius = 0, p.edgeSigma = 0.0f;
  p.radius = 2;
  p.tauP = 0.5f;
  const Result r = referenceDenoise(ledgeStack(0.0f, 1.0f, 1.0f, 0.05f, 10.0f), p);
  auto at = [&](int x, int y) { return r.beauty.data[3 * (y * 40 + x)]; };
  CHECK(at(10, 15) == Approx((10.0f + 24.0f) / 25.0f).epsilon(1e-6));
  for (int y = 12; y <= 18; ++y)
    for (int x = 7; x <= 13; ++x)
      if (x != 10 || y != 15) {
        INFO("x " << x << " y " << y);
        CHECK(at(x, y) == 1.0f);
      }
}

TEST_CASE("A flat noisy region: variance drops 10x at radius 10, mean kept", "[reference]") {
  const AovStack s = noisyFlat(64, 64, 1.0f, 0.25f);
  Params p;
  p.outliers = Outliers::None;
  const Result r = referenceDenoise(s, p);
  const double vin = varOf(s.at(Role::Beauty).data), vout = varOf(r.beauty.data);
  const double min = meanOf(s.at(Role::Beauty).data), mout = meanOf(r.beauty.data);
  INFO("variance " << vin << " -> " << vout << ", mean " << min << " -> " << mout);
  CHECK(vout * 10.0 <= vin);
  CHECK(std::fabs(mout - min) <= 0.01 * min);
}

TEST_CASE("The outlier bound, from the window or from the window less its largest sample",
          "[reference]") {
  // 24 samples of 1 and one of 101: the mean is 5, the median 1, so h = 4, [lo, hi] = [-3, 5]
  // and the bound is 5 + 8 * 8 = 69. Less the 101, the mean is 1 and h the floor 0.25 * 1:
  // [0.75, 1.25] and the bound 1.25 + 8 * 0.5 = 5.25 (all exact in binary).
  std::vector<float> v(25, 1.0f);
  v[7] = 101.0f;
  Params p;
  p.epsRel = 0.25f;
  reference::Interval iv;
  reference::Descriptor d;
  reference::describe(v.data(), 25, p, 0.0f, iv, d);
  CHECK(iv.lo == -3.0f);
  CHECK(iv.hi == 5.0f);
  CHECK(iv.bound == 69.0f);
  p.outlierBound = OutlierBound::LeaveOneOut;
  reference::Interval loo;
  reference::describe(v.data(), 25, p, 0.0f, loo, d);
  CHECK(loo.lo == -3.0f);  // the similarity test's interval is the same
  CHECK(loo.hi == 5.0f);
  CHECK(loo.bound == 5.25f);
  // One sample: nothing to leave out; h = 0.25 * 101, so 126.25 + 8 * 50.5.
  reference::describe(v.data() + 7, 1, p, 0.0f, loo, d);
  CHECK(loo.bound == 530.25f);
  // Near: both, the window's for the samples beyond the 5x5 and the one less its largest for
  // those within it; one sample has nothing to leave out.
  p.outlierBound = OutlierBound::Near;
  reference::Interval nb;
  reference::describe(v.data(), 25, p, 0.0f, nb, d);
  CHECK(nb.lo == -3.0f);
  CHECK(nb.hi == 5.0f);
  CHECK(nb.bound == 69.0f);
  CHECK(nb.nearBound == 5.25f);
  reference::describe(v.data() + 7, 1, p, 0.0f, nb, d);
  CHECK(nb.bound == 530.25f);
  CHECK(nb.nearBound == 530.25f);
  // Without Near the near bound is the bound.
  p.outlierBound = OutlierBound::Interval;
  reference::describe(v.data(), 25, p, 0.0f, nb, d);
  CHECK(nb.nearBound == 69.0f);
}

TEST_CASE("Two fireflies in one 5x5 are both left out of the bound, a third sample is not",
          "[reference]") {
  // 23 samples of 1 and two of 101. Less the largest, the mean is (23 + 101) / 24 = 31 / 6
  // and h = 25 / 6 (the median 1): the bound (1 + 25/6) + 8 (50/6), about 71.8, lets the other
  // 101 in nearly whole. Less both, the mean is 1 and h the floor 0.25: the bound
  // 1.25 + 8 * 0.5 = 5.25 (exact), and the third sample (1) is under it.
  std::vector<float> v(25, 1.0f);
  v[3] = 101.0f, v[17] = 101.0f;
  Params p;
  p.epsRel = 0.25f;
  p.outlierBound = OutlierBound::LeaveOneOut;
  reference::Interval one, two;
  reference::Descriptor d;
  reference::describe(v.data(), 25, p, 0.0f, one, d);
  CHECK(one.bound == Approx(1.0 + 25.0 / 6 + 8 * 50.0 / 6).epsilon(1e-6));
  reference::describe(v.data(), 25, p, 0.0f, two, d, nullptr, true);
  CHECK(two.bound == 5.25f);
  CHECK(two.lo == one.lo);  // the similarity test's interval is the window's
  CHECK(two.hi == one.hi);
  // A third sample of 101: a patch of light, not two fireflies; the bound less one stays.
  v[11] = 101.0f;
  reference::Interval three, threeOne;
  reference::describe(v.data(), 25, p, 0.0f, threeOne, d);
  reference::describe(v.data(), 25, p, 0.0f, three, d, nullptr, true);
  CHECK(three.bound == threeOne.bound);
  CHECK(three.bound > 101.0f);
  // Without the leave-one-out bound there is nothing to leave out.
  p.outlierBound = OutlierBound::Interval;
  reference::Interval whole, whole2;
  reference::describe(v.data(), 25, p, 0.0f, whole, d);
  reference::describe(v.data(), 25, p, 0.0f, whole2, d, nullptr, true);
  CHECK(whole2.bound == whole.bound);
}

TEST_CASE("From 8 spp the direct light's bound leaves two out, and only the direct light's",
          "[reference]") {
  AovStack s = planeStack(
      24, 16, [](int, int, int) { return 0.5f; }, [](int, int) { return 2.0f; });
  for (Role r : {Role::DiffuseLight, Role::DiffuseIndirect, Role::DiffuseColor, Role::GlossyLight,
                 Role::GlossyColor})
    s.set(r, 3);
  for (int spp : {1, 4, 8, 16}) {
    s.samples = spp;
    Params p;
    const detail::Prepared prep = detail::prepare(s, p);
    for (std::size_t c = 0; c < prep.plan.entries.size(); ++c) {
      const auto& e = prep.plan.entries[c];
      INFO(spp << " spp, plane " << roleName(e.role));
      const int want =
          spp < 2 ? 0 : (spp >= 8 && e.role == Role::DiffuseLight && !e.isColour ? 2 : 1);
      CHECK(detail::leaveOut(p, prep, c) == want);
      p.leaveOutDirect = 1;
      CHECK(detail::leaveOut(p, prep, c) == (spp < 2 ? 0 : 1));
      p.leaveOutDirect = 2;
    }
  }
}

TEST_CASE("Leaving the largest sample out, a firefly no longer lights its 5x5 square",
          "[reference]") {
  // The 24 pixels whose 5x5 windows hold the firefly have an interval it widened: with the
  // window's bound they average it in nearly unclamped, a square brighter than the field.
  const AovStack s = fireflyStack();
  auto square = [&](OutlierBound b) {
    Params p;
    p.coarseScale = 1, p.refineRadius = 0, p.outlierBound = b;
    const Result r = referenceDenoise(s, p);
    double in = 0, out = 0;
    int nin = 0, nout = 0;
    for (int y = 24; y <= 40; ++y)
      for (int x = 24; x <= 40; ++x) {
        const int d = std::max(std::abs(x - 32), std::abs(y - 32));
        if (d == 0 || d > 6) continue;
        const float v = r.beauty.data[3 * (std::size_t(y) * 64 + x)];
        (d <= 2 ? in : out) += v, (d <= 2 ? nin : nout) += 1;
      }
    return in / nin - out / nout;  // the square's excess over the ring around it
  };
  const double window = square(OutlierBound::Interval), loo = square(OutlierBound::LeaveOneOut),
               nearb = square(OutlierBound::Near);
  INFO("excess of the firefly's 5x5 square: window bound " << window << ", leave one out " << loo
                                                           << ", near " << nearb);
  CHECK(window > 0.1);
  CHECK(std::fabs(loo) < 0.02);
  // Near: the 24 pixels clamp it by their windows less it, like the pixels beyond.
  CHECK(std::fabs(nearb) < 0.02);
}

// A mirror showing a window: the sky (escaped paths, zero denoising normal) at 30 and the
// reflected frame, a line one pixel wide at x = 20, at 0; one lone non-escaped pixel at
// (35, 10), also 0, as a coin-toss escape flag on a rough plate would leave. The guides see
// one flat surface.
static AovStack mirrorStack() {
  AovStack s = planeStack(
      48, 40, [](int x, int y, int) { return x == 20 || (x == 35 && y == 10) ? 0.0f : 30.0f; },
      [](int, int) { return 2.0f; });
  Plane& e = s.set(Role::DenoisingNormal, 3);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 48; ++x)
      if (x == 20 || (x == 35 && y == 10)) e.data[3 * (std::size_t(y) * 48 + x) + 2] = 1.0f;
  return s;
}

TEST_CASE("A frame reflected in a mirror is kept apart from the sky it crosses", "[reference]") {
  const AovStack s = mirrorStack();
  for (auto escaped : {Escaped::Split, Escaped::Ignore}) {
    Params p;
    p.escaped = escaped;
    p.edgeSigma = 0.0f;  // the filter's tests (the edge blend mixes an edge's pixels by design)
    const Result r = referenceDenoise(s, p);
    float lineMax = 0, skyMin = 1e30f;
    for (int y = 0; y < 40; ++y)
      for (int x = 0; x < 48; ++x) {
        const float o = r.beauty.data[3 * (std::size_t(y) * 48 + x)];
        if (x == 20) lineMax = std::max(lineMax, o);
        // Away from the lone pixel's reach (the window's radius and the second pass's):
        if (x != 20 && (std::abs(x - 35) > 16 || std::abs(y - 10) > 16))
          skyMin = std::min(skyMin, o);
      }
    const float lone = r.beauty.data[3 * (10 * 48 + 35)];
    INFO("escaped " << nameOf(escaped) << ": line at most " << lineMax << ", sky at least "
                    << skyMin << ", lone pixel " << lone);
    if (escaped == Escaped::Split) {
      CHECK(lineMax == 0.0f);  // the frame averages only with itself
      CHECK(skyMin == 30.0f);  // the sky only with the sky (away from the lone pixel)
      CHECK(lone > 20.0f);     // a lone flag is noise: filtered with the sky around it
    } else {
      CHECK(lineMax > 10.0f);  // one flat surface to the guides: the frame is averaged away
    }
  }
}

TEST_CASE("The 5x5 statistics count the neighbours of the pixel's kind alone", "[reference]") {
  // A 5 x 5 plane: p's kind (1) holds 0.1 on the left two columns and the centre, the other
  // kind (2) 30 elsewhere. Over p's kind alone the window is 11 samples of 0.1: median and
  // mean 0.1, IQR 0, so h is the floor eps_abs (1e-8 with Params::epsAbs 0) + 0.01 x 0.1.
  std::vector<detail::F4> plane(25), kinds(25);
  for (int i = 0; i < 25; ++i) {
    const bool mine = i % 5 < 2 || i == 12;
    plane[i] = {mine ? 0.1f : 30.0f, mine ? 0.1f : 30.0f, mine ? 0.1f : 30.0f, 1.0f};
    kinds[i] = {0.0f, 0.0f, 1.0f, mine ? 1.0f : 2.0f};
  }
  Params p;
  p.epsAbs = 0.0f;
  std::vector<reference::Interval> iv, all;
  std::vector<reference::Descriptor> d, dall;
  reference::descriptors(plane.data(), 5, 5, p, iv, d, nullptr, nullptr, nullptr, kinds.data());
  reference::descriptors(plane.data(), 5, 5, p, all, dall);
  const float h = 1e-8f + 0.01f * 0.1f;
  CHECK(iv[12].lo == Approx(0.1f - h).epsilon(1e-6));
  CHECK(iv[12].hi == Approx(0.1f + h).epsilon(1e-6));
  CHECK(iv[12].centre == Approx(0.1f));
  // Every sample of the kind in the interval: the histogram is one spike, |c_1| = 1.
  CHECK(d[12][0] == Approx(1.0f).epsilon(1e-5));
  // Without the kinds the other kind's 14 samples of 30 make the median 30.
  CHECK(all[12].lo > 1.0f);
  // A pixel of the other kind, (2, 1): 11 samples of 30 in its window, h = 0.01 x 30.
  CHECK(iv[7].lo == Approx(30.0f - 0.3f).epsilon(1e-5));
}

TEST_CASE("A mirrored bar across the sky keeps the bright samples of its kind out below 8 spp",
          "[reference]") {
  // The bar's pixels (x = 20, 21) take the 5x5 statistics of the bar alone: an interval at
  // 0.05, which the glazing bar's samples (30, at x = 26, 27) do not overlap. Without the rule the
  // sky's 30s in the bar's 5x5 widen its interval over them, and the clamp lets them in.
  const AovStack s = mirroredBarStack();
  for (int on : {1, 0}) {
    Params p;
    p.kindStats = on;
    p.edgeSigma = 0.0f;  // the filter's tests (the edge blend mixes an edge's pixels by design)
    const Result r = referenceDenoise(s, p);
    float barMax = 0.0f, glazingMin = 1e30f;
    for (int y = 8; y < 22; ++y) {
      for (int x = 20; x <= 21; ++x) barMax = std::max(barMax, beautyAt40(r, x, y));
      for (int x = 26; x <= 27; ++x) glazingMin = std::min(glazingMin, beautyAt40(r, x, y));
    }
    INFO("kind stats " << on << ": the bar at most " << barMax << ", the glazing at least "
                       << glazingMin);
    if (on) {
      CHECK(barMax == Approx(0.05f).epsilon(1e-5));
      CHECK(glazingMin == Approx(30.0f).epsilon(1e-5));
    } else {  // the two bars averaged together: (0.05 + 30) / 2
      CHECK(barMax > 10.0f);
      CHECK(glazingMin < 20.0f);
    }
  }
  // From 8 spp the rule is off (the hit fraction tells the bar from the sky's hits).
  AovStack s8 = s;
  s8.samples = 8;
  Params a, b;
  a.edgeSigma = b.edgeSigma = 0.0f;
  b.kindStats = 0;
  CHECK(referenceDenoise(s8, a).beauty.data == referenceDenoise(s8, b).beauty.data);
}

TEST_CASE("A light seen directly is a kind of its own, its edge through the emission's filter",
          "[reference]") {
  const AovStack s = lightSilhouetteStack();
  Params p;
  p.edgeSigma = 0.0f;      // the filter's tests (the edge blend mixes an edge's pixels by design)
  p.emissionUnlit = 1.0f;  // the emission's filter alone (the unlit pixels' share: below)
  const detail::Prepared prep = detail::prepare(s, p);
  auto kind = [&](int x, int y) { return prep.geo0[std::size_t(y) * 40 + x].w; };
  CHECK(kind(5, 5) == 3.0f);     // the light
  CHECK(kind(14, 5) == 3.0f);    // its edge: its column agrees
  CHECK(kind(20, 5) == 1.0f);    // the surface
  CHECK(kind(30, 15) == 1.75f);  // a lone light sample on the surface: settled to the surface,
                                 // whose pixels it gives nothing
  const Result r = referenceDenoise(s, p);
  auto at = [&](Role role, int x, int y) {
    return r.components.at(role).data[3 * (std::size_t(y) * 40 + x)];
  };
  // The emission through the 3x3 Gaussian of sigma 0.4 at 1 spp, over every neighbour.
  const double e1 = std::exp(-1 / (2 * 0.16)), e2 = std::exp(-2 / (2 * 0.16));
  const double norm = 1 + 4 * e1 + 4 * e2;
  CHECK(at(Role::Emission, 15, 10) == Approx(10 * (e1 + 2 * e2) / norm).epsilon(1e-5));
  CHECK(at(Role::Emission, 16, 10) == 0.0f);
  CHECK(at(Role::Emission, 5, 5) == Approx(10.0).epsilon(1e-6));
  // The light's own edge pixel: the emission's Gaussian, or with emissionSigmaLight 1 (lit).
  CHECK(at(Role::Emission, 14, 10) == Approx(10 * (1 + 3 * e1 + 2 * e2) / norm).epsilon(1e-5));
  Params lit = p;
  lit.emissionSigmaLight = 1.0f;
  const double l1 = std::exp(-0.5), l2 = std::exp(-1.0);
  CHECK(referenceDenoise(s, lit).components.at(Role::Emission).data[3 * (10 * 40 + 14)] ==
        Approx(10 * (1 + 3 * l1 + 2 * l2) / (1 + 4 * l1 + 4 * l2)).epsilon(1e-5));
  // The lone sample is spread over its 5x5 by a Gaussian of sigma 1, its energy kept.
  const double g1 = std::exp(-0.5), g2 = std::exp(-2.0), z = std::pow(1 + 2 * g1 + 2 * g2, 2);
  CHECK(at(Role::Emission, 30, 15) == Approx(10 / z).epsilon(1e-5));
  CHECK(at(Role::Emission, 31, 15) == Approx(10 * g1 / z).epsilon(1e-5));
  CHECK(at(Role::Emission, 32, 17) == Approx(10 * g2 * g2 / z).epsilon(1e-5));
  CHECK(at(Role::Emission, 33, 15) == 0.0f);
  double spread = 0, lit5 = 0;
  for (int y = 13; y <= 17; ++y)
    for (int x = 28; x <= 32; ++x)
      spread += at(Role::Emission, x, y), lit5 += r.beauty.data[3 * (std::size_t(y) * 40 + x)];
  CHECK(spread == Approx(10).epsilon(1e-5));
  CHECK(lit5 == Approx(10 + 25 * 1.0).epsilon(1e-5));  // 25 pixels of light 1, and the sample
  Params keep = p;
  keep.loneLightSigma = 0.0f;  // through the emission's own 3x3 Gaussian, as any light pixel
  CHECK(referenceDenoise(s, keep).components.at(Role::Emission).data[3 * (15 * 40 + 30)] ==
        Approx(10 / norm).epsilon(1e-5));
  keep.emissionSigmaLight = 1.0f;  // and with the lit pixels' Gaussian there
  const double k1 = std::exp(-0.5), k2 = std::exp(-1.0);
  CHECK(referenceDenoise(s, keep).components.at(Role::Emission).data[3 * (15 * 40 + 30)] ==
        Approx(10 / (1 + 4 * k1 + 4 * k2)).epsilon(1e-5));
  // The light planes never average the light's pixels (no diffuse light) into the surface.
  CHECK(at(Role::DiffuseLight, 15, 10) == 1.0f);
  CHECK(at(Role::DiffuseLight, 14, 10) == 0.0f);
  // emission sigma 0: the window filter, and the kinds keep the light's edge sharp.
  p.emissionSigma = 0.0f;
  const Result w = referenceDenoise(s, p);
  CHECK(w.components.at(Role::Emission).data[3 * (10 * 40 + 15)] == 0.0f);
  CHECK(w.components.at(Role::Emission).data[3 * (10 * 40 + 14)] == 10.0f);
}

TEST_CASE("At a light's straight edge the emission is the mean of the pixel's run", "[reference]") {
  Params p;
  p.edgeSigma = 0.0f;      // the emission's own filter alone (the edge blend leaves it anyway)
  p.emissionUnlit = 1.0f;  // and not the unlit pixels' share (the next case)
  const double e1 = std::exp(-1 / (2 * 0.16)), e2 = std::exp(-2 / (2 * 0.16));
  const double norm = 1 + 4 * e1 + 4 * e2;
  for (bool transposed : {false, true}) {
    INFO("along a " << (transposed ? "row" : "column"));
    const AovStack s = straightLightStack(transposed);
    const int w = s.width;
    auto emission = [&](const Params& q, int along, int across) {
      const int x = transposed ? along : across, y = transposed ? across : along;
      return referenceDenoise(s, q)
          .components.at(Role::Emission)
          .data[3 * (std::size_t(y) * w + x)];
    };
    // Column 15 is lit on rows 9 and 12: its run of 5 around row 10 holds 2 lit pixels, around
    // row 9 one, around row 13 two.
    CHECK(emission(p, 10, 15) == Approx(10 * 2 / 5.0).epsilon(1e-6));
    CHECK(emission(p, 9, 15) == Approx(10 * 1 / 5.0).epsilon(1e-6));
    CHECK(emission(p, 13, 15) == Approx(10 * 2 / 5.0).epsilon(1e-6));
    // A run of 3 around row 10 holds one.
    Params three = p;
    three.emissionEdge = 1;
    CHECK(emission(three, 10, 15) == Approx(10 / 3.0).epsilon(1e-6));
    // Off, the 3x3 Gaussian: of (15, 10)'s neighbours (14, 9..11) and (15, 9) are lit.
    Params off = p;
    off.emissionEdge = 0;
    CHECK(emission(off, 10, 15) == Approx(10 * (2 * e1 + 2 * e2) / norm).epsilon(1e-5));
    // A run that leaves the image, all lit or all unlit runs: the Gaussian. On row 1 the
    // neighbours (14, 0..2) and (15, 0) are lit; (14, 10) has (13..14, 9..11) and (15, 9).
    CHECK(emission(p, 1, 15) == Approx(10 * (2 * e1 + 2 * e2) / norm).epsilon(1e-5));
    CHECK(emission(p, 10, 14) == Approx(10 * (1 + 3 * e1 + 3 * e2) / norm).epsilon(1e-5));
    CHECK(emission(p, 10, 16) == Approx(10 * e2 / norm).epsilon(1e-5));
    CHECK(emission(p, 10, 5) == Approx(10.0).epsilon(1e-6));
    // A light of 10 and 12 on alternate rows is even (12 <= 1.25 x 10): rows 9 and 12 give
    // 12 + 10. Of 10 and 14 it is not, and (15, 10) keeps the Gaussian of (14, 9..11) and
    // (15, 9): 14 e2 + 10 e1 + 14 e2 + 14 e1.
    const AovStack even = straightLightStack(transposed, 2.0f);
    CHECK(referenceDenoise(even, p)
              .components.at(Role::Emission)
              .data[3 * (transposed ? std::size_t(15) * 30 + 10 : std::size_t(10) * 40 + 15)] ==
          Approx((12 + 10) / 5.0).epsilon(1e-6));
    const AovStack uneven = straightLightStack(transposed, 4.0f);
    CHECK(referenceDenoise(uneven, p)
              .components.at(Role::Emission)
              .data[3 * (transposed ? std::size_t(15) * 30 + 10 : std::size_t(10) * 40 + 15)] ==
          Approx((24 * e1 + 28 * e2) / norm).epsilon(1e-5));
    // At 16 spp column 15's run around row 10, 0, 10, 0, 0, 10, is not one share of the
    // light (prepare.hpp kEdgeSpread): the pixel keeps its own value of 0 (the Gaussian, 0.1
    // wide at 16 spp, gives its neighbours e^-50 each). A run of one sample of 16 on every
    // other row (0.625, 0, 0.625, 0, 0.625) is one share, and takes the run's mean.
    AovStack s16 = s;
    s16.samples = 16;
    const std::size_t at10 = transposed ? std::size_t(15) * 30 + 10 : std::size_t(10) * 40 + 15;
    CHECK(referenceDenoise(s16, p).components.at(Role::Emission).data[3 * at10] < 1e-6f);
    AovStack shares = s16;
    Plane& e = shares.planes.at(Role::Emission);
    for (int along = 0; along < 30; ++along) {
      const std::size_t i =
          transposed ? std::size_t(15) * 30 + along : std::size_t(along) * 40 + 15;
      for (int c = 0; c < 3; ++c) e.data[3 * i + c] = along % 2 == 0 ? 10.0f / 16.0f : 0.0f;
    }
    CHECK(referenceDenoise(shares, p).components.at(Role::Emission).data[3 * at10] ==
          Approx(3 * 0.625 / 5.0).epsilon(1e-6));
  }
  // The rule itself: lit on one side, unlit on the other, within kEdgeReach ('#' lit at 10,
  // '+' lit at 13 or 12.5, '.' unlit, 'x' unusable).
  auto edge = [](int run, std::vector<std::string> rows, int samples = 1) {
    auto cell = [rows](int dx, int dy) { return rows[std::size_t(dy + 2)][std::size_t(dx + 2)]; };
    auto state = [cell](int dx, int dy) {
      const char c = cell(dx, dy);
      return c == '#' || c == '+' || c == '*' ? 1 : c == '.' ? 0 : -1;
    };
    auto lum = [cell](int dx, int dy) {
      const char c = cell(dx, dy);
      return c == '#' ? 10.0f : c == '+' ? 13.0f : c == '*' ? 12.5f : 0.0f;
    };
    return detail::straightEdge(run, state, lum, samples);
  };
  CHECK(edge(2, {"##.#.", "##...", "###..", "##...", "##.#."}) == 1);
  CHECK(edge(2, {"#.#..", "#....", "#.#..", "#....", "#.#.."}) == 1);  // 2 pixels across
  CHECK(edge(2, {"##.##", "##.##", "###.#", "##.##", "##.##"}) == 0);  // lit on both sides
  CHECK(edge(2, {"##...", "##...", "##...", "##...", "##..."}) == 0);  // the pixel's run unlit
  CHECK(edge(2, {"##x..", "##...", "###..", "##...", "##..."}) == 0);  // not all usable
  CHECK(edge(2, {"#####", "#####", ".#.#.", ".....", "....."}) == 2);  // along the row
  CHECK(edge(0, {"##.#.", "##...", "###..", "##...", "##.#."}) == 0);
  CHECK(edge(1, {".....", "##...", "###..", "##...", "....."}) == 1);
  // A lit run counts where its largest luminance is at most kEdgeEven (1.25) times its
  // smallest: 12.5 beside 10 is, 13 is not.
  CHECK(edge(2, {"#*.#.", "##...", "#*#..", "##...", "##.#."}) == 1);
  CHECK(edge(2, {"++.#.", "##...", "#+#..", "##...", "##.#."}) == 0);
  CHECK(edge(2, {"#+.#.", "##...", "#+#..", "##...", "##.#."}) == 1);  // the one 2 across is
  // From kEdgeSpreadSamples the pixel's own run must hold one share of the light: 0, 0, 10,
  // 0, 0 against a lit level of 10 is a variance of 20 (80 over 4), where a share of 2 / 10
  // counted from 16 samples varies by 2 x 8 / 16 = 1: no straight edge at 16 spp, one at 1.
  CHECK(edge(2, {"##.#.", "##...", "###..", "##...", "##.#."}, 16) == 0);
  CHECK(edge(2, {"##.#.", "##...", "###..", "##...", "##.#."}, 1) == 1);
  // From 2 samples the bound is 3 x 2 x 8 / 2 = 24 against 20: the edge stands.
  CHECK(edge(2, {"##.#.", "##...", "###..", "##...", "##.#."}, 2) == 1);
  // A run of one small share (one sample of 16 on every other row: 0.625, 0, 0.625, 0,
  // 0.625; a variance of 0.12 against 3 x 0.375 x 9.625 / 16 = 0.68) stands.
  auto shares = [](int dx, int dy) {
    if (dx < 0) return 10.0f;
    if (dx > 0) return 0.0f;
    return dy % 2 == 0 ? 10.0f / 16.0f : 0.0f;
  };
  auto shareState = [&](int dx, int dy) { return shares(dx, dy) > 0.0f ? 1 : 0; };
  CHECK(detail::straightEdge(2, shareState, shares, 16) == 1);
}

TEST_CASE("From 8 spp a pixel lit by one sample gives as an unlit one does", "[reference]") {
  // The straight light's stack at 16 spp, with (17, 10) lit by one sample of 16 (0.625 of a
  // light of 10; the brightest of its 5x5, (15, 9) and (15, 12), are 10). None of its
  // 4-neighbours is lit and no straight edge runs through it: it keeps Params::emissionUnlit
  // (0.5) of its emission, and the rest goes to the lit pixels of its 5x5.
  AovStack s = straightLightStack(false);
  const std::size_t p = std::size_t(10) * 40 + 17;
  for (int c = 0; c < 3; ++c) s.planes.at(Role::Emission).data[3 * p + c] = 0.625f;
  s.samples = 16;
  Params on;
  on.edgeSigma = 0.0f;
  Params off = on;
  off.emissionUnlit = 1.0f;
  auto emission = [](const Result& r) { return r.components.at(Role::Emission).data; };
  auto total = [](const std::vector<float>& d) { return std::accumulate(d.begin(), d.end(), 0.0); };
  const detail::Prepared prep = detail::prepare(s, on);
  const std::vector<std::uint8_t> lit = detail::emissionLit(on, prep);
  REQUIRE(lit.size() == std::size_t(40 * 30));
  CHECK(lit[p] == 3);
  CHECK(lit[std::size_t(9) * 40 + 15] == 1);  // lit by the whole light
  const std::vector<float> e1 = emission(referenceDenoise(s, on)),
                           e0 = emission(referenceDenoise(s, off));
  REQUIRE(e0[3 * p] == Approx(0.625).epsilon(1e-4));
  CHECK(e1[3 * p] == Approx(0.5 * e0[3 * p]).epsilon(1e-5));
  CHECK(total(e1) == Approx(total(e0)).epsilon(1e-5));
  CHECK(e1[3 * (std::size_t(9) * 40 + 15)] > e0[3 * (std::size_t(9) * 40 + 15)]);  // a taker
  // Below 8 spp it is a lit pixel, and keeps its emission.
  AovStack s4 = s;
  s4.samples = 4;
  CHECK(detail::emissionLit(on, detail::prepare(s4, on))[p] == 1);
  // (Its unlit neighbours give it their share of what the 3x3 Gaussian, 0.2 wide at 4 spp,
  // spread to them from it: e^-12.5 of it.)
  CHECK(emission(referenceDenoise(s4, on))[3 * p] ==
        Approx(emission(referenceDenoise(s4, off))[3 * p]).epsilon(1e-5));
}

TEST_CASE("An unlit pixel beside one lit pixel keeps its share, the rest going to the lit side",
          "[reference]") {
  // Lit up to column 14, column 15 on every third row (9 and 12 among them): (16, 9) is unlit
  // with one lit 4-neighbour, (16, 10) with none (its diagonal (15, 9) lit), (15, 10) with
  // two, and (17, 10) gets no emission from the filter.
  const AovStack s = straightLightStack(false);
  Params off;
  off.edgeSigma = 0.0f;
  off.emissionUnlit = 1.0f;
  const Result r0 = referenceDenoise(s, off);
  auto at = [](const Result& r, int x, int y) {
    return r.components.at(Role::Emission).data[3 * (std::size_t(y) * 40 + x)];
  };
  auto total = [](const Result& r, bool emission) {
    const std::vector<float>& d = emission ? r.components.at(Role::Emission).data : r.beauty.data;
    return std::accumulate(d.begin(), d.end(), 0.0);
  };
  const double e1 = std::exp(-1 / (2 * 0.16)), e2 = std::exp(-2 / (2 * 0.16));
  REQUIRE(at(r0, 16, 9) == Approx(10 * e1 / (1 + 4 * e1 + 4 * e2)).epsilon(1e-5));
  for (float share : {0.5f, 0.25f, 0.0f}) {
    INFO("share " << share);
    Params p = off;
    p.emissionUnlit = share;
    const Result r = referenceDenoise(s, p);
    CHECK(at(r, 16, 9) == Approx(share * at(r0, 16, 9)).epsilon(1e-5));
    CHECK(at(r, 16, 10) == Approx(share * at(r0, 16, 10)).epsilon(1e-5));
    CHECK(at(r, 15, 10) == at(r0, 15, 10));  // two lit neighbours: left as it was
    CHECK(at(r, 17, 10) == 0.0f);
    // What they gave went to the lit pixels of their 5x5s: the tooth (15, 9) and (14, 9)
    // behind it take some, (12, 9), out of every giver's reach, none.
    CHECK(at(r, 15, 9) > at(r0, 15, 9));
    CHECK(at(r, 14, 9) > at(r0, 14, 9));
    CHECK(at(r, 12, 9) == at(r0, 12, 9));
    // The emission's total and the beauty's are kept.
    CHECK(total(r, true) == Approx(total(r0, true)).epsilon(1e-6));
    CHECK(total(r, false) == Approx(total(r0, false)).epsilon(1e-6));
    // The rest of the frame, away from the teeth, is unchanged to the bit.
    CHECK(at(r, 5, 5) == at(r0, 5, 5));
    CHECK(at(r, 30, 20) == at(r0, 30, 20));
  }
  // The default is 0.5.
  CHECK(Params{}.emissionUnlit == 0.5f);
}

TEST_CASE("A pixel settled at a clean edge gives its sample to no pixel of its new kind",
          "[reference]") {
  const AovStack s = jaggedEdgeStack();
  Params p;
  p.edgeSigma = 0.0f;  // the filter's tests (the edge blend mixes an edge's pixels by design)
  const detail::Prepared prep = detail::prepare(s, p);
  auto kind = [&](int x, int y) { return prep.geo0[std::size_t(y) * 40 + x].w; };
  CHECK(kind(18, 10) == 1.0f);
  CHECK(kind(19, 10) == 1.5f);  // escaped, settled into the frame at the sky's edge
  CHECK(kind(25, 10) == 2.0f);
  auto beauty = [](const Result& r, int x, int y) {
    return r.beauty.data[3 * (std::size_t(y) * 40 + x)];
  };
  const Result r = referenceDenoise(s, p);
  // The frame's pixels average the frame alone: exactly its value beside the sky's samples.
  for (int y : {9, 10, 11, 20}) CHECK(beauty(r, 18, y) == 1.0f);
  CHECK(beauty(r, 19, 11) == 1.0f);
  // The settled pixel takes the frame's samples and keeps its own.
  CHECK(beauty(r, 19, 10) > 1.0f);
  CHECK(beauty(r, 19, 10) < 30.0f);
  // Giving, as before: the frame beside it takes the sky's sample.
  p.escaped = Escaped::SplitGiving;
  const detail::Prepared g = detail::prepare(s, p);
  CHECK(g.geo0[10 * 40 + 19].w == 1.0f);
  CHECK(beauty(referenceDenoise(s, p), 18, 10) > 1.0f);
}

TEST_CASE("From 8 spp pixels of unlike hit fractions are not averaged", "[reference]") {
  auto line = [](const AovStack& s, const Params& p) {
    return referenceDenoise(s, p).beauty.data[3 * (15 * 40 + 20)];
  };
  const AovStack s16 = hitFractionStack(16);
  Params p;
  p.edgeSigma = 0.0f;  // the filter's tests (the edge blend mixes an edge's pixels by design)
  const detail::Prepared prep = detail::prepare(s16, p);
  CHECK(prep.geo0[15 * 40 + 20].w == Approx(1.0 + 0.25 * 0.1).epsilon(1e-6));
  CHECK(prep.geo0[15 * 40 + 5].w == Approx(1.0 + 0.25 * 0.5).epsilon(1e-6));
  CHECK(prep.kindTol == Approx(0.25 * 0.15).epsilon(1e-6));
  // The frame, one pixel wide, keeps its value: its neighbours' fraction is 0.4 away.
  CHECK(line(s16, p) == 0.0f);
  CHECK(referenceDenoise(s16, p).beauty.data[3 * (15 * 40 + 21)] == 10.0f);
  // Without the test, or at 4 spp, the window's samples pass the interval test and are averaged in.
  Params off = p;
  off.tauH = 0.0f;
  CHECK(line(s16, off) > 1.0f);
  CHECK(line(hitFractionStack(4), p) > 1.0f);
  CHECK(detail::prepare(hitFractionStack(4), p).geo0[15 * 40 + 20].w == 1.0f);
  // A tolerance over the fractions' difference takes them together again.
  Params loose = p;
  loose.tauH = 0.5f;
  CHECK(line(s16, loose) > 1.0f);
}

TEST_CASE(
    "From 8 spp a partly covered pixel at an edge refuses brighter glossy samples of "
    "lower hit fraction",
    "[reference]") {
  const AovStack s = coverEdgeStack(16);
  Params p;
  p.edgeSigma = 0.0f;  // the filter's tests (the edge blend mixes an edge's pixels by design)
  p.darkRun = 0;       // the edge's test alone (the dark lines: the next case)
  const detail::Prepared prep = detail::prepare(s, p);
  REQUIRE(detail::coverPlane(p, prep) >= 0);
  CHECK(prep.plan.entries[std::size_t(detail::coverPlane(p, prep))].role == Role::GlossyLight);
  auto kind = [&](int x, int y) { return prep.geo0[std::size_t(y) * 40 + x].w; };
  CHECK(kind(20, 15) == Approx(1.0 + 0.25 * 0.1).epsilon(1e-6));
  CHECK(kind(10, 15) == Approx(1.0 + 0.25 * 0.2).epsilon(1e-6));
  // The coherent bar's kind agrees with its column's; the coin toss's with neither side's.
  CHECK(detail::coverEdge(kind(20, 15), kind(19, 15), kind(21, 15), kind(20, 14), kind(20, 16)));
  CHECK(!detail::coverEdge(kind(30, 14), kind(29, 14), kind(31, 14), kind(30, 13), kind(30, 15)));
  // A window pixel's column agrees too, but no neighbour has a lower hit fraction.
  CHECK(detail::coverEdge(kind(10, 15), kind(9, 15), kind(11, 15), kind(10, 14), kind(10, 16)));
  // The window's hit fractions are within tau_h of the bars' (0.1), so without the test the
  // bars take the window's light.
  auto at = beautyAt40;
  Params off = p;
  off.coverRatio = 0.0f;
  const Result on = referenceDenoise(s, p), without = referenceDenoise(s, off);
  CHECK(at(without, 20, 15) > 1.0f);
  // With it the coherent bar takes only the bars' samples: exactly its value.
  for (int y : {5, 15, 24}) CHECK(at(on, 20, y) == 0.1f);
  // The coin toss, and the window pixels (which take only samples of higher hit fraction
  // than theirs from the bars), come out as without the test.
  for (int y : {14, 15, 16}) CHECK(at(on, 30, y) == at(without, 30, y));
  CHECK(at(on, 30, 14) > 1.0f);
  for (int x : {5, 19, 21, 29}) CHECK(at(on, x, 15) == at(without, x, 15));
  // Below 8 spp there are no hit fractions, and the test has nothing to read.
  const detail::Prepared prep4 = detail::prepare(coverEdgeStack(4), p);
  CHECK(detail::coverPlane(p, prep4) == -1);
  // A ratio that the window's 10 against the bar's 0.1 does not exceed keeps the test off.
  Params high = p;
  high.coverRatio = 200.0f;
  CHECK(at(referenceDenoise(s, high), 20, 15) == at(without, 20, 15));
  // The geometry-only baseline has no photometric tests, this one included.
  Params geo = p;
  geo.similarity = Similarity::Geometry;
  CHECK(detail::coverPlane(geo, prep) == -1);
}

TEST_CASE("From 8 spp a pixel on a thin dark line of the glossy light refuses brighter samples",
          "[reference]") {
  // coverEdgeStack's two bars, one pixel wide, 0.1 against the window's 10 (100 times, above
  // the ratio 32), the window's hit fraction 0.8 (a kind above a full hit's).
  const AovStack s = coverEdgeStack(16);
  Params p;
  p.edgeSigma = 0.0f;
  const detail::Prepared prep = detail::prepare(s, p);
  REQUIRE(detail::darkRun(p, prep) == 2);
  auto at = beautyAt40;
  Params off = p;
  off.darkRun = 0;
  const Result on = referenceDenoise(s, p), without = referenceDenoise(s, off);
  // Without the lines the coin-toss bar's even rows take the window's light (the edge's test
  // does not apply to them); with them both bars take only the bars' samples: exactly their
  // value, wherever the run of two rows each way stays in the image.
  CHECK(at(without, 30, 14) > 1.0f);
  for (int y : {2, 5, 14, 15, 26, 27}) {
    CHECK(at(on, 30, y) == 0.1f);
    CHECK(at(on, 20, y) == 0.1f);
  }
  // In the first and last two rows the run leaves the image: no line there.
  for (int y : {0, 1, 28, 29}) CHECK(at(on, 30, y) == at(without, 30, y));
  CHECK(at(on, 30, 0) > 1.0f);
  // The window's pixels are not on a dark line: as without the lines.
  for (int x : {0, 5, 19, 21, 29, 31, 39})
    for (int y : {0, 15, 29}) CHECK(at(on, x, y) == at(without, x, y));
  // Across a window whose hit fraction is as high as a full hit's (0.95: kind 1.0125, below
  // 1.025) the bars are not lines: the coin toss takes the light as without them.
  const AovStack full = coverEdgeStack(16, 0.95f);
  Params fullOff = off;
  const Result fo = referenceDenoise(full, p), fw = referenceDenoise(full, fullOff);
  CHECK(at(fw, 30, 14) > 1.0f);
  for (int y : {5, 14, 15}) CHECK(at(fo, 30, y) == at(fw, 30, y));
  // Off below 8 spp (no hit fractions), with a window under radius 2, or without the ratio.
  CHECK(detail::darkRun(p, detail::prepare(coverEdgeStack(4), p)) == 0);
  Params small = p;
  small.radius = 1;
  CHECK(detail::darkRun(small, detail::prepare(s, small)) == 0);
  Params noRatio = p;
  noRatio.coverRatio = 0.0f;
  CHECK(detail::darkRun(noRatio, detail::prepare(s, noRatio)) == 0);
  // darkLine itself: a column of 0.1 across 10 of kind 2 on the right, for runs 1 and 2.
  auto lum = [](int dx, int dy) { return dx == 0 ? 0.1f : dx > 0 ? 10.0f : 0.1f; };
  auto kind = [](int dx, int) { return dx > 0 ? 2.0f : 1.0f; };
  CHECK(detail::darkLine(0.1f, 2, 32.0f, lum, kind));
  CHECK(detail::darkLine(0.1f, 1, 32.0f, lum, kind));
  // One neighbour along the column brighter than 2 lp + 0.01 breaks the line.
  auto broken = [](int dx, int dy) { return dx > 0 ? 10.0f : dy == 2 ? 0.25f : 0.1f; };
  CHECK(!detail::darkLine(0.1f, 2, 32.0f, broken, kind));
  CHECK(detail::darkLine(0.1f, 1, 32.0f, broken, kind));
  // Only one of the two pixels across bright: no line.
  auto thin = [](int dx, int) { return dx == 1 ? 10.0f : 0.1f; };
  CHECK(!detail::darkLine(0.1f, 2, 32.0f, thin, kind));
  // The bright side below the ratio (3.2 < 32 * 0.1 + 0.01): no line.
  auto dim = [](int dx, int) { return dx > 0 ? 3.2f : 0.1f; };
  CHECK(!detail::darkLine(0.1f, 2, 32.0f, dim, kind));
  // An unusable neighbour along the column (-1) breaks it too.
  auto hole = [](int dx, int dy) { return dx > 0 ? 10.0f : dy == -1 ? -1.0f : 0.1f; };
  CHECK(!detail::darkLine(0.1f, 2, 32.0f, hole, kind));
}

TEST_CASE("On the escaped kind a sample above the pixel's interval is clamped to its top",
          "[reference]") {
  // escapedLineStack: a mirror of 1 with a bright line of 30 at x = 20. Every window of 5 x 5
  // that holds the line holds 20 samples of 1 and 5 of 30: median 1, mean 6.8, so its
  // interval is [1 - 5.8, 1 + 5.8] = [-4.8, 6.8], and the histograms (hence descriptors) are
  // alike. The outlier bound of every pixel is hi + 8 (hi - lo) = 99.6 (no sample reaches
  // it); on the escaped kind it is at most hi + k (hi - lo).
  Params p;
  p.radius = 1;  // p's 3 x 3: its own column, the line's column, the one beyond
  p.edgeSigma = 0.0f, p.starved = 0.0f, p.refineRadius = 0, p.refineIndirectRadius = 0;
  p.restoreGlossy = -1.0f;  // the clamp's values themselves, not scaled back after it
  const AovStack s = escapedLineStack();
  const detail::Prepared prep = detail::prepare(s, p);
  REQUIRE(prep.geo0[15 * 40 + 19].w == detail::kKindEscaped);
  auto at = beautyAt40;
  Params off = p;
  off.kOutEscaped = -1.0f;
  Params one = p;
  one.kOutEscaped = 1.0f;  // a bound of 6.8 + 11.6 = 18.4
  const Result on = referenceDenoise(s, p), without = referenceDenoise(s, off),
               wide = referenceDenoise(s, one);
  for (int y : {5, 15, 24}) {
    // Beside the line: six samples of 1 (its own included) and the line's three, clamped to
    // 6.8 by default, to 18.4 at k 1, and taken as they are without the bound.
    CHECK(at(on, 19, y) == Approx(1.0 + 3.0 * (6.8 - 1.0) / 9.0).epsilon(1e-5));
    CHECK(at(wide, 21, y) == Approx(1.0 + 3.0 * (18.4 - 1.0) / 9.0).epsilon(1e-5));
    CHECK(at(without, 19, y) == Approx(1.0 + 3.0 * (30.0 - 1.0) / 9.0).epsilon(1e-5));
    // On the line: its own 30, six samples of 1, its two neighbours on the line clamped.
    CHECK(at(on, 20, y) ==
          Approx(30.0 + (6.0 * (1.0 - 30.0) + 2.0 * (6.8 - 30.0)) / 9.0).epsilon(1e-5));
    CHECK(at(without, 20, y) == Approx(30.0 + 6.0 * (1.0 - 30.0) / 9.0).epsilon(1e-5));
    // Away from the line the windows hold only 1s: exactly 1 either way.
    CHECK(at(on, 10, y) == 1.0f);
  }
  // On a plain surface the same values keep every pixel's bound.
  const AovStack flat = escapedLineStack(true);
  const Result fOn = referenceDenoise(flat, p), fOff = referenceDenoise(flat, off);
  for (int x : {18, 19, 20, 21})
    for (int y : {5, 15}) CHECK(at(fOn, x, y) == at(fOff, x, y));
  CHECK(at(fOn, 19, 15) == Approx(1.0 + 3.0 * (30.0 - 1.0) / 9.0).epsilon(1e-5));
  // escapedBound itself: only on the escaped kind, never above the bound, off when negative.
  CHECK(detail::escapedBound(99.6f, -4.8f, 6.8f, 2.0f, 0.0f) == 6.8f);
  CHECK(detail::escapedBound(99.6f, -4.8f, 6.8f, 2.0f, 1.0f) == 6.8f + 1.0f * (6.8f + 4.8f));
  CHECK(detail::escapedBound(10.0f, -4.8f, 6.8f, 2.0f, 1.0f) == 10.0f);
  CHECK(detail::escapedBound(99.6f, -4.8f, 6.8f, 2.0f, -1.0f) == 99.6f);
  for (float kind : {0.0f, 1.0f, 1.05f, 1.5f, 2.5f, 3.0f})
    CHECK(detail::escapedBound(99.6f, -4.8f, 6.8f, kind, 0.0f) == 99.6f);
}

TEST_CASE("From 8 spp the direct light keeps the energy that the outlier clamp drops",
          "[reference]") {
  // A flat wall at 16 spp whose direct light is 1 with a rare bright sample of 100 on every
  // 41st pixel (a small lamp's, sampled rarely): 3.4% of the pixels carry 71% of the light.
  // The clamp keeps those samples out of every window.
  const int W = 96, H = 64;
  const AovStack s = rareLampStack(16, 41, 100.0f, W, H);
  const Plane& d = s.at(Role::DiffuseLight);
  Params on;
  // The same clamp with the restore and without it (which also leaves one sample out of the
  // direct light's bound, not two: detail::leaveOut goes with the restore).
  on.leaveOutDirect = 1;
  Params off = on;
  off.restoreSigma = 0.0f;
  const detail::Prepared prep = detail::prepare(s, on);
  REQUIRE(detail::restorePlane(on, prep) >= 0);
  const Result a1 = referenceDenoise(s, on), a0 = referenceDenoise(s, off);
  auto mean = [&](const std::vector<float>& v) {
    double m = 0;
    for (std::size_t i = 0; i < v.size(); i += 3) m += v[i];
    return m / double(v.size() / 3);
  };
  const double in = mean(d.data);
  const double lit0 = mean(a0.components.at(Role::DiffuseLight).data);
  const double lit1 = mean(a1.components.at(Role::DiffuseLight).data);
  INFO("input " << in << ", clamped " << lit0 << ", restored " << lit1);
  CHECK(lit0 < 0.6 * in);                           // the clamp drops most of the light
  CHECK(lit1 == Approx(2.0 * lit0).epsilon(1e-4));  // the ratio is capped at 2
  // What the light gains, the beauty gains times the colour; the colour is left alone.
  const auto& b0 = a0.beauty.data;
  const auto& b1 = a1.beauty.data;
  const auto& l0 = a0.components.at(Role::DiffuseLight).data;
  const auto& l1 = a1.components.at(Role::DiffuseLight).data;
  const auto& c1 = a1.components.at(Role::DiffuseColor).data;
  double worst = 0;
  for (std::size_t i = 0; i < b0.size(); ++i)
    worst = std::max(worst, double(std::fabs((b1[i] - b0[i]) - (l1[i] - l0[i]) * c1[i])));
  CHECK(worst <= 1e-4);
  CHECK(a1.components.at(Role::DiffuseColor).data == a0.components.at(Role::DiffuseColor).data);
  // With rarer bright samples the ratio is below the cap, and the light's mean is the
  // input's: every 97th pixel at 20 (17% of the light).
  const AovStack r = rareLampStack(16, 97, 20.0f, W, H);
  const double rin = mean(r.at(Role::DiffuseLight).data);
  const double r0 = mean(referenceDenoise(r, off).components.at(Role::DiffuseLight).data);
  const double r1 = mean(referenceDenoise(r, on).components.at(Role::DiffuseLight).data);
  INFO("input " << rin << ", clamped " << r0 << ", restored " << r1);
  CHECK(r0 < 0.9 * rin);
  CHECK(r1 == Approx(rin).epsilon(0.01));
  // A plane the clamp does not touch is left exactly as it was.
  const AovStack flat = noisyFlat(W, H, 1.0f, 0.0f);
  AovStack f = flat;
  f.samples = 16;
  f.set(Role::DiffuseLight, 3).data = f.at(Role::Beauty).data;
  CHECK(referenceDenoise(f, on).beauty.data == referenceDenoise(f, off).beauty.data);
  // Below 8 spp only with a margin (Params::restoreMargin, negative: off); without the clamp
  // and in the geometry-only baseline it is off.
  AovStack s4 = s;
  s4.samples = 4;
  CHECK(detail::restorePlane(on, detail::prepare(s4, on)) >= 0);
  Params noMargin = on;
  noMargin.restoreMargin = -1.0f;
  CHECK(detail::restorePlane(noMargin, detail::prepare(s4, noMargin)) == -1);
  Params none = on;
  none.outliers = Outliers::None;
  CHECK(detail::restorePlane(none, prep) == -1);
  Params geo = on;
  geo.similarity = Similarity::Geometry;
  CHECK(detail::restorePlane(geo, prep) == -1);
}

TEST_CASE("Below 8 spp the direct light gets back what the clamp took beyond the margin",
          "[reference]") {
  auto mean = [](const std::vector<float>& v) {
    double m = 0;
    for (std::size_t i = 0; i < v.size(); i += 3) m += v[i];
    return m / double(v.size() / 3);
  };
  Params on;
  on.restoreMargin = 0.2f;
  // The lamp's samples lie on a lattice, which the oriented estimate reads as a structure of
  // the light: it would move each cell's clamped share, and this is about the restore alone.
  on.orientSigma = 0.0f;
  Params off = on;
  off.restoreMargin = -1.0f;
  // The wall of the test above at 1 spp: the clamp drops 43% of the light, the same share in
  // every cell, so the factor is input / clamped everywhere, and less the margin the light
  // comes back to input - margin x clamped.
  const AovStack s = rareLampStack(1, 41, 100.0f);
  const Result a1 = referenceDenoise(s, on), a0 = referenceDenoise(s, off);
  const double in = mean(s.at(Role::DiffuseLight).data);
  const double lit0 = mean(a0.components.at(Role::DiffuseLight).data);
  const double lit1 = mean(a1.components.at(Role::DiffuseLight).data);
  INFO("input " << in << ", clamped " << lit0 << ", restored " << lit1);
  CHECK(lit0 < 0.6 * in);
  CHECK(lit1 == Approx(in - 0.2 * lit0).epsilon(1e-3));
  Params half = on;
  half.restoreMargin = 0.5f;
  CHECK(mean(referenceDenoise(s, half).components.at(Role::DiffuseLight).data) ==
        Approx(in - 0.5 * lit0).epsilon(1e-3));
  Params whole = on;  // the default: the whole factor (in / clamped is below the cap of 2)
  whole.restoreMargin = 0.0f;
  CHECK(mean(referenceDenoise(s, whole).components.at(Role::DiffuseLight).data) ==
        Approx(in).epsilon(1e-3));
  // Rarer, dimmer samples (every 97th pixel at 3): the clamp takes less than the margin, and
  // the result is the one without the restore to the bit.
  const AovStack r = rareLampStack(1, 97, 3.0f);
  const double rin = mean(r.at(Role::DiffuseLight).data);
  const Result r0 = referenceDenoise(r, off);
  const double rl0 = mean(r0.components.at(Role::DiffuseLight).data);
  INFO("input " << rin << ", clamped " << rl0);
  REQUIRE(rl0 < rin);
  REQUIRE(rin < 1.2 * rl0);
  CHECK(referenceDenoise(r, on).beauty.data == r0.beauty.data);
}

TEST_CASE("Below 8 spp the glossy light gets back what the clamp took beyond its margin",
          "[reference]") {
  auto mean = [](const std::vector<float>& v) {
    double m = 0;
    for (std::size_t i = 0; i < v.size(); i += 3) m += v[i];
    return m / double(v.size() / 3);
  };
  // The lamp's wall of the test above as a rough plate's glossy light at 1 spp: the same share
  // taken in every cell, so the light comes back to input - margin x clamped.
  Params on;  // Params::restoreGlossy 0.2 by default
  on.orientSigma = 0.0f;
  Params off = on;
  off.restoreGlossy = -1.0f;
  const AovStack s = rareLampStack(1, 41, 100.0f, 96, 64, Role::GlossyLight, Role::GlossyColor);
  const detail::Prepared prep = detail::prepare(s, on);
  const std::vector<detail::RestoreEntry> planes = detail::restorePlanes(on, prep);
  REQUIRE(planes.size() == 1);
  CHECK(prep.plan.entries[std::size_t(planes[0].plane)].role == Role::GlossyLight);
  CHECK(planes[0].margin == Approx(0.2));
  const Result a1 = referenceDenoise(s, on), a0 = referenceDenoise(s, off);
  const double in = mean(s.at(Role::GlossyLight).data);
  const double lit0 = mean(a0.components.at(Role::GlossyLight).data);
  const double lit1 = mean(a1.components.at(Role::GlossyLight).data);
  INFO("input " << in << ", clamped " << lit0 << ", restored " << lit1);
  CHECK(lit0 < 0.6 * in);
  CHECK(lit1 == Approx(in - 0.2 * lit0).epsilon(1e-3));
  Params whole = on;
  whole.restoreGlossy = 0.0f;
  CHECK(mean(referenceDenoise(s, whole).components.at(Role::GlossyLight).data) ==
        Approx(in).epsilon(1e-3));
  // What the light gains, the beauty gains times the colour; the colour is left alone.
  const auto& b0 = a0.beauty.data;
  const auto& b1 = a1.beauty.data;
  const auto& l0 = a0.components.at(Role::GlossyLight).data;
  const auto& l1 = a1.components.at(Role::GlossyLight).data;
  const auto& c1 = a1.components.at(Role::GlossyColor).data;
  double worst = 0;
  for (std::size_t i = 0; i < b0.size(); ++i)
    worst = std::max(worst, double(std::fabs((b1[i] - b0[i]) - (l1[i] - l0[i]) * c1[i])));
  CHECK(worst <= 1e-4);
  CHECK(a1.components.at(Role::GlossyColor).data == a0.components.at(Role::GlossyColor).data);
  // From 8 spp the glossy light is not scaled (restoreGlossy's coarse blend serves it from 16),
  // nor without the clamp.
  AovStack s8 = s;
  s8.samples = 8;
  CHECK(detail::restorePlanes(on, detail::prepare(s8, on)).empty());
  Params none = on;
  none.outliers = Outliers::None;
  CHECK(detail::restorePlanes(none, prep).empty());
  // The transmission light is restored alike, beside the direct light.
  AovStack t =
      rareLampStack(1, 41, 100.0f, 96, 64, Role::TransmissionLight, Role::TransmissionColor);
  const AovStack d = rareLampStack(1, 41, 100.0f);
  t.set(Role::DiffuseLight, 3).data = d.at(Role::DiffuseLight).data;
  t.set(Role::DiffuseColor, 3).data = d.at(Role::DiffuseColor).data;
  const detail::Prepared tp = detail::prepare(t, on);
  const std::vector<detail::RestoreEntry> both = detail::restorePlanes(on, tp);
  REQUIRE(both.size() == 2);
  CHECK(tp.plan.entries[std::size_t(both[0].plane)].role == Role::DiffuseLight);
  CHECK(both[0].margin == 0.0);
  CHECK(tp.plan.entries[std::size_t(both[1].plane)].role == Role::TransmissionLight);
}

TEST_CASE("From 8 spp a mirror's glossy light is divided by the albedo seen in it", "[reference]") {
  auto planeOf = [](const detail::Prepared& p, Role role) {
    for (std::size_t c = 0; c < p.plan.entries.size(); ++c)
      if (p.plan.entries[c].role == role) return p.planes.data() + c * p.width * p.height;
    return static_cast<const detail::F4*>(nullptr);
  };
  Params on;
  REQUIRE(on.seenAlbedo > 0.0f);
  // Without noise the light over the albedo seen is 2 everywhere: flat, where the light itself
  // is the checker, so every pixel takes the albedo whole. The product is kept.
  {
    const AovStack s = mirrorCheckerStack(16, 0.0f);
    const detail::Prepared p = detail::prepare(s, on);
    const detail::F4* light = planeOf(p, Role::GlossyLight);
    const detail::F4* colour = planeOf(p, Role::GlossyColor);
    REQUIRE(light);
    REQUIRE(colour);
    const auto& a = s.at(Role::Albedo).data;
    const auto& l = s.at(Role::GlossyLight).data;
    // Away from the frame's corners, where the local variation of the light is 0 as well (no
    // decision to take) and the Gaussian of radius 24 carries it.
    const int W = s.width, H = s.height;
    for (std::size_t i = 0; i < std::size_t(s.pixels()); i += 37) {
      const int x = int(i) % W, y = int(i) / W;
      if (std::min(x, W - 1 - x) <= 24 && std::min(y, H - 1 - y) <= 24) continue;
      INFO("pixel " << x << ", " << y);
      CHECK(colour[i].x == Approx(a[3 * i]).epsilon(1e-5));
      CHECK(light[i].x == Approx(2.0f).epsilon(1e-5));
      CHECK(colour[i].y * light[i].y == Approx(0.9f * l[3 * i + 1]).epsilon(1e-5));
    }
    // Below 8 spp, with seenAlbedo 0 and in the geometry-only baseline the planes stay.
    AovStack s4 = s;
    s4.samples = 4;
    Params off = on;
    off.seenAlbedo = 0.0f;
    Params geo = on;
    geo.similarity = Similarity::Geometry;
    for (const auto& [stack, params] :
         {std::pair<const AovStack&, const Params&>{s4, on}, {s, off}, {s, geo}}) {
      const detail::Prepared q = detail::prepare(stack, params);
      CHECK(planeOf(q, Role::GlossyColor)[100].x == 0.9f);
      CHECK(planeOf(q, Role::GlossyLight)[100].x == l[300]);
    }
    // A diffuse colour at the pixel: not a mirror, left alone.
    AovStack d = s;
    Plane& dc = d.set(Role::DiffuseColor, 3);
    std::fill(dc.data.begin(), dc.data.end(), 0.5f);
    d.set(Role::DiffuseLight, 3);
    const detail::Prepared q = detail::prepare(d, on);
    CHECK(planeOf(q, Role::GlossyColor)[100].x == 0.9f);
  }
  // A rough plate: the albedo seen is a coin toss per pixel, and dividing by it would make the
  // light noisier than it is: no pixel takes it.
  {
    const AovStack s = mirrorCheckerStack(16, 0.0f, true);
    const detail::Prepared p = detail::prepare(s, on);
    const detail::F4* colour = planeOf(p, Role::GlossyColor);
    const detail::F4* light = planeOf(p, Role::GlossyLight);
    const auto& l = s.at(Role::GlossyLight).data;
    for (std::size_t i = 0; i < std::size_t(s.pixels()); ++i) {
      CHECK(colour[i].x == 0.9f);
      CHECK(light[i].x == l[3 * i]);
    }
  }
  // With noise the filter keeps the checker that the mirror shows: the error against the
  // noise-free image is far lower with the albedo than without it.
  {
    const AovStack s = mirrorCheckerStack(16, 0.1f), truth = mirrorCheckerStack(16, 0.0f);
    Params off = on;
    off.seenAlbedo = 0.0f;
    const double e1 = rmsBeauty(referenceDenoise(s, on), truth),
                 e0 = rmsBeauty(referenceDenoise(s, off), truth);
    INFO("rms error with the albedo seen " << e1 << ", without " << e0);
    CHECK(e1 < 0.5 * e0);
  }
  // A faint checker (0.75 and 0.8) under noise of deviation 0.3: the light's noise hides the
  // texture from the first vote (dividing leaves the light's variation about as it was), and
  // the albedo seen is clean, so the loose vote (seenLoose) takes it; without it most pixels
  // keep the mirror's colour. Counted away from the frame's edges.
  {
    const AovStack s = mirrorCheckerStack(16, 0.3f, false, 96, 80, 0.75f);
    const auto& a = s.at(Role::Albedo).data;
    auto taken = [&](const Params& params) {
      const detail::Prepared p = detail::prepare(s, params);
      const detail::F4* colour = planeOf(p, Role::GlossyColor);
      int n = 0, all = 0;
      for (int y = 24; y < s.height - 24; ++y)
        for (int x = 24; x < s.width - 24; ++x, ++all) {
          const std::size_t i = std::size_t(y) * s.width + x;
          n += std::fabs(colour[i].x - a[3 * i]) <= 1e-4f;
        }
      return double(n) / all;
    };
    Params strict = on;
    strict.seenLoose = 0.0f;
    REQUIRE(on.seenLoose > 0.0f);
    const double t1 = taken(on), t0 = taken(strict);
    INFO("share of pixels taking the albedo whole: loose " << t1 << ", strict " << t0);
    CHECK(t1 == 1.0);
    CHECK(t0 < 0.5);
  }
}

TEST_CASE("Below 8 spp the albedo seen in a mirror is a guide, by its vertex's offset",
          "[reference]") {
  // The mirror of mirrorCheckerStack facing the camera at depth 2, with a Position pass; its
  // pixel (10, 10), inside a light square, shows an albedo far brighter than its square's (a
  // stray sample).
  auto withPosition = [](AovStack s) {
    const int W = s.width, H = s.height;
    const float step = 2.0f * std::tan(0.5f * s.fovDegrees * 3.14159265f / 180.0f) / float(W);
    Plane& pos = s.set(Role::Position, 3);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        float* v = &pos.data[3 * (std::size_t(y) * W + x)];
        v[0] = (float(x) - 0.5f * W) * step * 2.0f, v[1] = (float(y) - 0.5f * H) * step * 2.0f;
        v[2] = 2.0f;
      }
    return s;
  };
  AovStack s = withPosition(mirrorCheckerStack(1, 0.0f));
  const int W = s.width, H = s.height;
  auto& seen = s.planes.at(Role::Albedo).data;
  const std::size_t odd = std::size_t(10) * W + 10;
  for (int k = 0; k < 3; ++k) seen[3 * odd + k] = 0.9f * 3.0f;
  Params on;
  REQUIRE(on.seenGuide > 0.0f);
  const detail::Prepared p = detail::prepare(s, on);
  const auto& pos = s.at(Role::Position).data;
  // Every pixel's 3x3 median is its square's albedo (at a square's corner 5 of the 9 are
  // its square's or brighter), the odd pixel's too: the vertex moves along the normal (0, 0, 1) by
  // seenGuide footprints times log(albedo seen / colour) = log(albedo).
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t i = std::size_t(y) * W + x;
      const float albedo = (x / 4 + y / 4) % 2 ? 0.2f : 0.8f;
      INFO("pixel " << x << ", " << y);
      const detail::F4 g = p.geo1[i];
      CHECK(g.x == pos[3 * i]);
      CHECK(g.y == pos[3 * i + 1]);
      CHECK(g.z == Approx(2.0f + on.seenGuide * g.w * std::log(albedo)).margin(1e-5));
    }
  // Left alone: from 8 spp (the albedo seen divides the light there), off, in the
  // geometry-only baseline, without a Position pass, and on a pixel with a diffuse colour.
  AovStack s16 = s;
  s16.samples = 16;
  Params off = on, geo = on;
  off.seenGuide = 0.0f;
  geo.similarity = Similarity::Geometry;
  AovStack diffuse = s;
  std::fill_n(diffuse.set(Role::DiffuseColor, 3).data.begin(), 3 * odd + 3, 0.5f);
  diffuse.set(Role::DiffuseLight, 3);
  for (const auto& [stack, params] :
       {std::pair<const AovStack&, const Params&>{s16, on}, {s, off}, {s, geo}, {diffuse, on}}) {
    const detail::Prepared q = detail::prepare(stack, params);
    for (std::size_t i = 0; i <= odd; ++i) REQUIRE(q.geo1[i].z == 2.0f);
  }
  AovStack depthOnly = s;
  depthOnly.planes.erase(Role::Position);
  const detail::Prepared q = detail::prepare(depthOnly, on);
  for (std::size_t i = 0; i < std::size_t(W) * H; ++i) REQUIRE(q.geo1[i].x == 2.0f);
  // At 1 spp with noise the filter keeps the checker the mirror shows.
  {
    const AovStack n = withPosition(mirrorCheckerStack(1, 0.3f)),
                   truth = mirrorCheckerStack(1, 0.0f);
    const double e1 = rmsBeauty(referenceDenoise(n, on), truth),
                 e0 = rmsBeauty(referenceDenoise(n, off), truth);
    INFO("rms error with the albedo seen as a guide " << e1 << ", without " << e0);
    CHECK(e1 < 0.5 * e0);
  }
}

TEST_CASE("The second pass evens out the first's result within a surface, up to 2 spp",
          "[reference]") {
  // Light that the first pass leaves blotchy: blocks of 6 x 6 pixels at 0.5 and 1.5, which
  // its photometric tests keep apart, on one flat surface; a depth step at x = 30.
  AovStack s = planeStack(
      60, 48,
      [](int x, int y, int) {
        const float base = x < 30 ? 1.0f : 10.0f;
        return base * ((x / 6 + y / 6) % 2 ? 0.5f : 1.5f);
      },
      [](int x, int) { return x < 30 ? 2.0f : 3.0f; });
  Params off;
  off.refineRadius = 0;
  Params on;  // the default radius, 3
  const Result a = referenceDenoise(s, off), b = referenceDenoise(s, on);
  auto at = [](const Result& r, int x, int y) { return r.beauty.data[3 * (y * 60 + x)]; };
  // A box of radius 3 over the first pass's blocks: a block's corner pixel, (5, 5), sees
  // 4 x 4 of its own block's 1.5 and the rest at 0.5 and 1.5 around it.
  float spreadA = 0, spreadB = 0, leak = 0;
  for (int y = 3; y < 45; ++y)
    for (int x = 3; x < 27; ++x) {
      spreadA = std::max(spreadA, std::fabs(at(a, x, y) - 1.0f));
      spreadB = std::max(spreadB, std::fabs(at(b, x, y) - 1.0f));
    }
  for (int y = 0; y < 48; ++y) leak = std::max(leak, at(b, 29, y));  // the near side's edge
  INFO("largest distance from the mean 1: " << spreadA << " without, " << spreadB
                                            << " with the second pass; near edge at most " << leak);
  CHECK(spreadA >= 0.45f);           // the first pass keeps the blocks
  CHECK(spreadB <= 0.8f * spreadA);  // the second evens them out
  CHECK(leak <= 1.5f);               // and never crosses the depth step to the 5..15 side
  // Above 2 samples per pixel there is no second pass over a beauty's light.
  s.samples = 16;
  const Result c = referenceDenoise(s, off), d = referenceDenoise(s, on);
  CHECK(c.beauty.data == d.beauty.data);
}

TEST_CASE("The edge blend mixes an edge's two sides by the 3x3 Gaussian, the emission apart",
          "[reference]") {
  // Two surfaces, a depth step at x = 10: light 1 (indirect 2) and colour 0.5 on the left,
  // light 3 (indirect 6) and colour 0.9 on the right; an emission step too. Zero tolerances
  // and no coarse level or second pass: the filter returns every plane as it is, and the
  // edge blend alone remains.
  const int W = 20, H = 16;
  AovStack s = planeStack(
      W, H, [](int x, int, int) { return x < 10 ? 1.5f : 8.1f; },
      [](int x, int) { return x < 10 ? 2.0f : 3.0f; });
  for (Role r : {Role::DiffuseLight, Role::DiffuseIndirect, Role::DiffuseColor, Role::Emission}) {
    Plane& pl = s.set(r, 3);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        for (int c = 0; c < 3; ++c)
          pl.data[3 * (std::size_t(y) * W + x) + c] =
              r == Role::DiffuseLight      ? (x < 10 ? 1.0f : 3.0f)
              : r == Role::DiffuseIndirect ? (x < 10 ? 2.0f : 6.0f)
              : r == Role::DiffuseColor    ? (x < 10 ? 0.5f : 0.9f)
                                           : (x < 10 ? 0.0f : 5.0f);
  }
  Params p;
  p.tauD = p.tauN = p.tauX = 0.0f;
  p.starved = 0.0f, p.coarseScale = 1, p.refineRadius = 0;
  Params off = p;
  off.edgeSigma = 0.0f;
  auto at = [&](const Result& r, Role role, int x, int y) {
    return r.components.at(role).data[3 * (std::size_t(y) * W + x)];
  };
  for (int spp : {1, 8, 16}) {
    s.samples = spp;
    const Result a = referenceDenoise(s, off), b = referenceDenoise(s, p);
    REQUIRE(at(a, Role::DiffuseLight, 9, 8) == 1.0f);  // the filter leaves the step as it is
    REQUIRE(at(a, Role::DiffuseLight, 10, 8) == 3.0f);
    // sigma 0.4 up to 8 spp, 0.4 sqrt(8 / spp) above.
    const double sg = 0.4 * std::min(1.0, std::sqrt(8.0 / spp));
    const double w1 = std::exp(-1 / (2 * sg * sg)), w2 = std::exp(-2 / (2 * sg * sg));
    const double norm = 1 + 4 * w1 + 4 * w2, cross = (w1 + 2 * w2) / norm;
    INFO(spp << " spp, sigma " << sg);
    // Beside the step each side takes the other's three taps in the column next to it.
    CHECK(at(b, Role::DiffuseLight, 9, 8) == Approx(1 + cross * 2).epsilon(1e-5));
    CHECK(at(b, Role::DiffuseLight, 10, 8) == Approx(3 - cross * 2).epsilon(1e-5));
    CHECK(at(b, Role::DiffuseColor, 9, 8) == Approx(0.5 + cross * 0.4).epsilon(1e-5));
    // The indirect light, filtered at full resolution here (no coarse level), by its own
    // deviation (edgeSigmaIndirect 0.8, narrower above 8 spp alike); with 0, by edgeSigma's.
    const double si = 0.8 * std::min(1.0, std::sqrt(8.0 / spp));
    const double v1 = std::exp(-1 / (2 * si * si)), v2 = std::exp(-2 / (2 * si * si));
    const double crossI = (v1 + 2 * v2) / (1 + 4 * v1 + 4 * v2);
    CHECK(at(b, Role::DiffuseIndirect, 9, 8) == Approx(2 + crossI * 4).epsilon(1e-5));
    CHECK(at(b, Role::DiffuseIndirect, 10, 8) == Approx(6 - crossI * 4).epsilon(1e-5));
    Params same = p;
    same.edgeSigmaIndirect = 0.0f;
    CHECK(at(referenceDenoise(s, same), Role::DiffuseIndirect, 9, 8) ==
          Approx(2 + cross * 4).epsilon(1e-5));
    // Away from it, and where a side is constant, exactly as it was.
    CHECK(at(b, Role::DiffuseLight, 5, 8) == 1.0f);
    CHECK(at(b, Role::DiffuseLight, 15, 0) == 3.0f);
    // At the image's border the taps outside are left out: 6 taps in the top row's pixel.
    CHECK(at(b, Role::DiffuseLight, 9, 0) ==
          Approx(1 + (w1 + w2) * 2 / (1 + 3 * w1 + 2 * w2)).epsilon(1e-5));
    // A row's light is kept: what one side gives the other takes.
    double ra = 0, rb = 0;
    for (int x = 0; x < W; ++x)
      ra += at(a, Role::DiffuseLight, x, 8), rb += at(b, Role::DiffuseLight, x, 8);
    CHECK(rb == Approx(ra).epsilon(1e-5));
    // The emission has its own pixel filter and is not blended again.
    for (int x = 0; x < W; ++x) CHECK(at(b, Role::Emission, x, 8) == at(a, Role::Emission, x, 8));
    // The beauty is the blended components' product.
    CHECK(b.beauty.data[3 * (8 * W + 9)] ==
          Approx((at(b, Role::DiffuseLight, 9, 8) + at(b, Role::DiffuseIndirect, 9, 8)) *
                     at(b, Role::DiffuseColor, 9, 8) +
                 at(b, Role::Emission, 9, 8))
              .epsilon(1e-5));
  }
  // Where the indirect light comes from the coarse level (up to 4 spp, the default), it is
  // blended as the other planes are.
  for (int spp : {1, 4, 8}) {
    s.samples = spp;
    const detail::Prepared prep = detail::prepare(s, Params{});
    for (std::size_t c = 0; c < prep.plan.entries.size(); ++c)
      if (prep.plan.entries[c].role == Role::DiffuseIndirect)
        CHECK(detail::edgePlane(prep, c) == (spp <= 4 ? 1 : 2));
  }
}

TEST_CASE("Above 2 spp the second pass is a 3x3 over the indirect light alone, within a surface",
          "[reference]") {
  // Noisy direct and indirect diffuse light on two flat surfaces, a depth step at x = 20.
  const int W = 40, H = 30;
  AovStack s = noisyFlat(W, H, 1.0f, 0.3f);
  s.samples = 16;
  Plane& z = s.planes[Role::Depth];
  for (int y = 0; y < H; ++y)
    for (int x = 20; x < W; ++x) z.data[std::size_t(y) * W + x] = 3.0f;
  for (Role r : {Role::DiffuseLight, Role::DiffuseIndirect, Role::DiffuseColor}) {
    Plane& pl = s.set(r, 3);
    for (std::size_t i = 0; i < pl.data.size(); ++i)
      pl.data[i] = r == Role::DiffuseColor ? 0.6f
                   : r == Role::DiffuseLight
                       ? s.at(Role::Beauty).data[i]
                       : 0.5f * s.at(Role::Beauty).data[(i * 7) % pl.data.size()];
  }
  Params off;
  off.refineIndirectRadius = 0;
  off.edgeSigma = 0.0f;  // the second pass alone (the edge blend comes after it)
  Params on = off;
  on.refineIndirectRadius = Params{}.refineIndirectRadius;  // the default radius, 1
  REQUIRE(on.refineIndirectRadius == 1);
  const Result a = referenceDenoise(s, off), b = referenceDenoise(s, on);
  // The direct light is the first pass's.
  CHECK(b.components.at(Role::DiffuseLight).data == a.components.at(Role::DiffuseLight).data);
  // The indirect light: at each pixel the mean of the first pass's over its 3x3 on its own
  // side of the step, clipped at the image's border.
  const auto& ia = a.components.at(Role::DiffuseIndirect).data;
  const auto& ib = b.components.at(Role::DiffuseIndirect).data;
  int checked = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < 3; ++c) {
        double sum = 0;
        int k = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int qx = x + dx, qy = y + dy;
            if (qx < 0 || qy < 0 || qx >= W || qy >= H || (qx < 20) != (x < 20)) continue;
            sum += ia[3 * (std::size_t(qy) * W + qx) + c], ++k;
          }
        REQUIRE(ib[3 * (std::size_t(y) * W + x) + c] == Approx(sum / k).epsilon(1e-5));
        ++checked;
      }
  CHECK(checked == W * H * 3);
  CHECK(ia != ib);
}
