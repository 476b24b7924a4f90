// SPDX-License-Identifier: Apache-2.0
// Progressive mode on eight real one-sample frames of the room crop: the error against the
// 1024 spp reference falls at each doubling of n and stays below the plain running mean's.
#include <catch2/catch.hpp>
#include <cmath>
#include <fhd/error.hpp>
#include <fhd/io/layouts.hpp>
#include <fhd/progressive.hpp>

#include "helpers.hpp"
#include "synthetic.hpp"

using namespace fhd;
using namespace fhd::test;

namespace {
AovStack load(const std::string& path) {
  const io::ExrFile f = io::readExr(path);
  return io::buildStack(f, io::bindRoles(f, "auto", {}, io::Guides::Primary));
}
// relMSE on linear values, as docs/quality.md defines it.
double relMSE(const std::vector<float>& x, const std::vector<float>& r) {
  double s = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    s += (x[i] - r[i]) * (x[i] - r[i]) / (r[i] * r[i] + 0.01);
  return s / double(x.size());
}
}  // namespace

TEST_CASE("Progressive: relMSE falls at each doubling and stays below the running mean",
          "[progressive]") {
  const std::vector<float> ref = load(dataDir() + "/crops/room_ref1024.exr").at(Role::Beauty).data;
  for (ProgressiveMode mode : {ProgressiveMode::Frames, ProgressiveMode::Mean}) {
    ProgressiveParams pp;
    pp.mode = mode;
    Progressive prog(testDevice(), Params{}, pp);
    double last = 1e30;
    for (int n = 1; n <= 8; ++n) {
      prog.add(load(dataDir() + "/frames/room_frame_s" + std::to_string(n - 1) + ".exr"));
      if ((n & (n - 1)) != 0) continue;  // n = 1, 2, 4, 8
      const double filtered = relMSE(prog.result().beauty.data, ref);
      const double mean = relMSE(prog.accumulatedBeauty().data, ref);
      INFO("mode " << nameOf(mode) << ", n = " << n << ": filtered " << filtered
                   << ", running mean " << mean);
      // Both modes converge monotonically (docs/quality.md has both curves, to 64 frames).
      CHECK(filtered < last);
      CHECK(filtered < mean);
      last = filtered;
    }
  }
}

TEST_CASE("Progressive: the schedule tightens as n^-alpha and switches filtering off",
          "[progressive]") {
  Params p;
  p.tauD = 0.1f;
  ProgressiveParams pp;
  pp.alpha = 0.5f;
  Progressive prog(testDevice(), p, pp);
  CHECK(prog.scale(4) == Approx(0.5f));
  CHECK(prog.filters(24));        // 0.1 / sqrt(24) = 0.0204
  CHECK_FALSE(prog.filters(26));  // 0.1 / sqrt(26) = 0.0196 < 0.02
  // Once off, a frame passes through unchanged: the estimator is the plain mean.
  const AovStack f = load(dataDir() + "/frames/room_frame_s0.exr");
  for (int n = 0; n < 26; ++n) prog.add(f);
  const auto& b = f.at(Role::Beauty).data;
  const auto& acc = prog.accumulatedBeauty().data;
  for (std::size_t i = 0; i < acc.size(); ++i) REQUIRE(acc[i] == Approx(b[i]).epsilon(1e-5));
}

TEST_CASE("Progressive: automatic schedule and blend by mode; no blend before blendFrom frames",
          "[progressive]") {
  ProgressiveParams pp;  // Mean, alpha and blendFrom automatic
  CHECK(resolved(pp).alpha == 0.0f);
  CHECK(resolved(pp).blendFrom == 16);
  pp.mode = ProgressiveMode::Frames;
  CHECK(resolved(pp).alpha == 0.25f);
  CHECK(resolved(pp).blendFrom == 2);
  pp.alpha = 0.5f, pp.blendFrom = 3;
  CHECK(resolved(pp).alpha == 0.5f);
  CHECK(resolved(pp).blendFrom == 3);
  pp.alpha = std::nanf("");
  CHECK_THROWS_AS(Progressive(testDevice(), Params{}, pp), Error);
  // Mean mode: frames 2 and 3 filtered as they are, blended from the third on when asked.
  ProgressiveParams late, early;
  late.blendFrom = 4;
  early.blendFrom = 3;
  Progressive pl(testDevice(), Params{}, late), pe(testDevice(), Params{}, early);
  CHECK(pl.params().alpha == 0.0f);
  CHECK(pl.scale(64) == 1.0f);  // alpha 0: the tolerances stay tau(1)
  for (int k = 0; k < 3; ++k) {
    const AovStack f = load(dataDir() + "/frames/room_frame_s" + std::to_string(k) + ".exr");
    pl.add(f);
    pe.add(f);
    const Result rl = pl.result(), re = pe.result();
    CHECK(pl.blendWeights().empty());
    CHECK(pe.blendWeights().empty() == (k < 2));
    if (k < 2) CHECK(rl.beauty.data == re.beauty.data);
    if (k == 2) CHECK(rl.beauty.data != re.beauty.data);
  }
}

TEST_CASE("Progressive: frames of another size, with fewer planes or channels are refused",
          "[progressive]") {
  Progressive prog(testDevice(), Params{}, ProgressiveParams{});
  AovStack f = load(dataDir() + "/frames/room_frame_s0.exr");
  prog.add(f);
  CHECK_THROWS_AS(prog.add(noisyFlat(32, 32, 1.0f, 0.1f)), fhd::Error);
  AovStack g = f;  // a plane of fewer channels than frame 1's: refused, not read past its end
  Plane& d = g.planes.at(Role::DiffuseColor);
  d.channels = 1;
  d.data.resize(d.data.size() / 3);
  CHECK_THROWS_WITH(prog.add(g), Catch::Contains("frame 2's diffuse_color plane has 1 channels"));
  f.planes.erase(Role::GlossyLight);
  CHECK_THROWS_AS(prog.add(f), fhd::Error);
  CHECK(prog.frames() == 1);
}

TEST_CASE("Progressive: the blend is w F + (1 - w) A per tile, w from the measured error",
          "[progressive]") {
  std::vector<AovStack> frames;
  for (int k = 0; k < 3; ++k)
    frames.push_back(load(dataDir() + "/frames/room_frame_s" + std::to_string(k) + ".exr"));
  ProgressiveParams plain;
  plain.blendTile = 0;
  ProgressiveParams blended;
  blended.blendTile = 16;
  blended.blendFrom = 2;  // from the second frame on (Mean's own default waits for 16)
  Progressive pf(testDevice(), Params{}, plain), pb(testDevice(), Params{}, blended);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    pf.add(frames[k]);
    pb.add(frames[k]);
    const Result f = pf.result(), b = pb.result();
    const Plane a = pb.accumulatedBeauty();
    const auto& w = pb.blendWeights();
    if (k == 0) {  // one frame: no variance to measure, the filtered frame as it is
      CHECK(w.empty());
      CHECK(b.beauty.data == f.beauty.data);
      continue;
    }
    const int W = frames[0].width, tx = (W + 15) / 16;
    REQUIRE(w.size() == std::size_t(tx) * ((frames[0].height + 15) / 16));
    for (float v : w) REQUIRE((v >= 0.0f && v <= 1.0f));
    // Noise is all over the crop, so every tile keeps most of the filtered estimate early on.
    double mean = 0;
    for (float v : w) mean += v / double(w.size());
    CHECK(mean > 0.5);
    // At a tile's centre the weight is the tile's own; between centres it is interpolated.
    CHECK(pb.blendWeightAt(7, 7) == Approx(w[0]));
    // Pixel 23's centre is 1/32 of a tile short of tile 1's centre (23.5 + 0.5).
    CHECK(pb.blendWeightAt(23, 7) == Approx(w[1] + (w[0] - w[1]) / 32.0));
    CHECK(pb.blendWeightAt(15, 7) == Approx(0.5 * (w[0] + w[1])).margin(0.5 / 16));
    for (std::size_t i = 0; i < b.beauty.data.size(); ++i) {
      const int p = int(i / 3);
      const float wp = pb.blendWeightAt(p % W, p / W);
      REQUIRE((wp >= 0.0f && wp <= 1.0f));
      REQUIRE(b.beauty.data[i] ==
              Approx(wp * f.beauty.data[i] + (1 - wp) * a.data[i]).margin(1e-6));
    }
  }
}

TEST_CASE("Progressive: frames without noise converge to their mean, not to the filter",
          "[progressive]") {
  // The same frame twice: zero variance, so the filter's bias is all the error there is.
  const AovStack s = load(dataDir() + "/frames/room_frame_s0.exr");
  auto dn = std::make_unique<Denoiser>(testDevice());
  dn->setParams(Params{});
  ProgressiveParams pp;
  pp.blendFrom = 2;
  Progressive p(std::move(dn), pp);
  p.add(s);
  p.add(s);
  const Result r = p.result();
  const Plane a = p.accumulatedBeauty();
  for (float v : p.blendWeights()) REQUIRE(v == 0.0f);
  for (std::size_t i = 0; i < a.data.size(); ++i) REQUIRE(r.beauty.data[i] == Approx(a.data[i]));
}

TEST_CASE("Progressive: the running mean of a light is weighted by its colour, as a renderer's",
          "[progressive]") {
  // Two frames of a pixel whose colour changes from frame to frame (a texture within the
  // pixel): colour 0.2 with light 5, then colour 0.8 with light 1. The mean contribution is
  // (0.2 * 5 + 0.8 * 1) / 2 = 0.9; the mean colour is 0.5, so the mean light must be 1.8
  // (= (0.2 * 5 + 0.8 * 1) / (0.2 + 0.8)), where the plain mean of the lights (3) would
  // make the contribution 1.5. Pixel 1 has colour 0 in both frames (nothing to weight by):
  // its light is the plain mean. The glossy light has no colour plane: a plain mean.
  auto frame = [](float col, float light, float gloss) {
    AovStack s = planeStack(
        2, 1, [&](int, int, int) { return col * light + gloss; }, [](int, int) { return 2.0f; });
    Plane& c = s.set(Role::DiffuseColor, 3);
    Plane& l = s.set(Role::DiffuseLight, 3);
    Plane& g = s.set(Role::GlossyLight, 3);
    for (int k = 0; k < 3; ++k) {
      c.data[k] = col, l.data[k] = light, g.data[k] = gloss;
      c.data[3 + k] = 0.0f, l.data[3 + k] = light, g.data[3 + k] = gloss;
    }
    return s;
  };
  ProgressiveParams pp;
  pp.mode = ProgressiveMode::Mean;
  Progressive p(testDevice(), Params{}, pp);
  CHECK_THROWS_AS(p.meanStack(), Error);
  p.add(frame(0.2f, 5.0f, 0.5f));
  p.add(frame(0.8f, 1.0f, 1.5f));
  const AovStack m = p.meanStack();
  CHECK(m.samples == 2);
  for (int k = 0; k < 3; ++k) {
    CHECK(m.at(Role::DiffuseColor).data[k] == Approx(0.5));
    CHECK(m.at(Role::DiffuseLight).data[k] == Approx(1.8));
    CHECK(m.at(Role::DiffuseColor).data[k] * m.at(Role::DiffuseLight).data[k] == Approx(0.9));
    CHECK(m.at(Role::DiffuseLight).data[3 + k] == Approx(3.0));
    CHECK(m.at(Role::GlossyLight).data[k] == Approx(1.0));
    CHECK(m.at(Role::Beauty).data[k] == Approx(0.5 * (1.0 + 0.5 + 0.8 + 1.5)));
  }
  // Unfiltered (radius 0), Mean mode's result is that stack recombined: the frames' mean
  // beauty, with nothing left over in the residual.
  Params id;
  id.radius = 0;
  Progressive q(testDevice(), id, pp);
  q.add(frame(0.2f, 5.0f, 0.5f));
  q.add(frame(0.8f, 1.0f, 1.5f));
  const Result r = q.result();
  for (int k = 0; k < 3; ++k) {
    CHECK(r.beauty.data[k] == Approx(0.9 + 1.0));
    CHECK(r.residual.data[k] == Approx(0.0).margin(1e-6));
  }
}
