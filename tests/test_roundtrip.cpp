// SPDX-License-Identifier: Apache-2.0
// Round trip: read, demodulate/remodulate on the device (radius 0), write. The beauty comes
// back within 1e-6 relative, passed-through layers bit for bit, half stays half.
#include <OpenImageIO/filesystem.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <fhd/denoiser.hpp>
#include <fhd/io/layouts.hpp>

#include "helpers.hpp"

using namespace fhd;
using namespace fhd::test;

namespace {
Result runIdentity(const AovStack& s) {
  Denoiser dn(testDevice());
  Params p;
  p.radius = 0;
  dn.setParams(p);
  dn.commit();
  return dn.execute(s);
}

double maxRelError(const std::vector<float>& a, const std::vector<float>& b) {
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    worst =
        std::max(worst, std::fabs(double(a[i]) - b[i]) / std::max(1e-6, std::fabs(double(b[i]))));
  return worst;
}

void roundTrip(const std::string& in, const std::string& out) {
  const io::ExrFile f = io::readExr(in);
  const io::Binding b = io::bindRoles(f, "auto", {}, io::Guides::Denoising);
  const AovStack s = io::buildStack(f, b);
  const Result r = runIdentity(s);
  REQUIRE(r.width == s.width);
  CHECK(maxRelError(r.beauty.data, s.at(Role::Beauty).data) <= 1e-6);

  io::WriteSpec ws;
  ws.replace.push_back({b.outputPart, b.outputChannels, &r.beauty.data});
  const OIIO::TypeDesc bt = f.parts[b.beautyPart].spec.channelformat(b.beautyChannels[0]);
  io::writeExr(f, ws, out);

  const io::ExrFile g = io::readExr(out);
  REQUIRE(g.parts.size() == f.parts.size());
  const auto& gs = g.parts[b.beautyPart].spec;
  const auto& fs = f.parts[b.beautyPart].spec;
  // The beauty under its own channel names, in the input's type; every other channel bit
  // for bit.
  REQUIRE(gs.nchannels == fs.nchannels);
  for (int k = 0; k < 3; ++k) {
    const std::string& name = fs.channelnames[b.outputChannels[k]];
    INFO("beauty channel " << name);
    const int gi = gs.channelindex(name);
    REQUIRE(gi >= 0);
    CHECK(gs.channelformat(gi) == bt);
    const std::vector<float> v = g.parts[b.beautyPart].channelAsFloat(gi);
    const std::vector<float> want = f.parts[b.beautyPart].channelAsFloat(b.outputChannels[k]);
    CHECK(maxRelError(v, want) <= (bt == OIIO::TypeDesc::HALF ? 0.0 : 1e-6));
  }
  int compared = 0;
  for (int c = 0; c < fs.nchannels; ++c) {
    if (std::find(b.outputChannels.begin(), b.outputChannels.end(), c) != b.outputChannels.end())
      continue;
    const int gi = gs.channelindex(fs.channelnames[c]);
    INFO("channel " << fs.channelnames[c]);
    REQUIRE(gi >= 0);
    REQUIRE(gs.channelformat(gi) == fs.channelformat(c));
    const std::size_t sz = fs.channelformat(c).size();
    std::size_t fo = 0, go = 0;
    for (int k = 0; k < c; ++k) fo += fs.channelformat(k).size();
    for (int k = 0; k < gi; ++k) go += gs.channelformat(k).size();
    const auto& fp = f.parts[b.beautyPart];
    const auto& gp = g.parts[b.beautyPart];
    bool same = true;
    for (std::size_t i = 0; i < std::size_t(fs.width) * fs.height && same; ++i)
      same = std::memcmp(fp.native.data() + i * fp.pixelBytes() + fo,
                         gp.native.data() + i * gp.pixelBytes() + go, sz) == 0;
    CHECK(same);
    ++compared;
  }
  CHECK(compared == fs.nchannels - 3);
  CHECK(gs.get_string_attribute("compression") == fs.get_string_attribute("compression"));
}
}  // namespace

TEST_CASE("Round trip on a Blender crop: all light passes", "[roundtrip]") {
  OIIO::Filesystem::create_directory(tmpDir());
  roundTrip(dataDir() + "/crops/room_1spp_s0.exr", tmpDir() + "/rt_room.exr");
}

TEST_CASE("Round trip on beauty + albedo + normal (demodulation on the device)", "[roundtrip]") {
  OIIO::Filesystem::create_directory(tmpDir());
  const std::string in = tmpDir() + "/rt_plain_in.exr";
  writeTestExr(in, concat({layer("", "R,G,B,A"), layer("albedo", "R,G,B"), layer("N", "X,Y,Z")}),
               17, 11, OIIO::TypeDesc::FLOAT, [](int c, int x, int y) {
                 // albedo channel 1 black on some pixels: the light keeps that channel
                 if (c == 5 && (x + y) % 3 == 0) return 0.0f;
                 return pattern(c, x, y) * (c < 3 ? 7.0f : 1.0f);
               });
  roundTrip(in, tmpDir() + "/rt_plain.exr");
}

TEST_CASE("Data window offset and display window are kept", "[roundtrip]") {
  OIIO::Filesystem::create_directory(tmpDir());
  const std::string in = tmpDir() + "/rt_window_in.exr";
  OIIO::ImageSpec spec(12, 8, 3, OIIO::TypeDesc::HALF);
  spec.x = 5, spec.y = 3, spec.full_width = 40, spec.full_height = 30;
  std::vector<float> px(12 * 8 * 3, 0.25f);
  auto out = OIIO::ImageOutput::create(in);
  out->open(in, spec);
  out->write_image(OIIO::TypeDesc::FLOAT, px.data());
  out->close();
  roundTrip(in, tmpDir() + "/rt_window.exr");
  const io::ExrFile g = io::readExr(tmpDir() + "/rt_window.exr");
  CHECK(g.parts[0].spec.x == 5);
  CHECK(g.parts[0].spec.y == 3);
  CHECK(g.parts[0].spec.full_width == 40);
}
