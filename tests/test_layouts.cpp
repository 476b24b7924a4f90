// SPDX-License-Identifier: Apache-2.0
// Role detection for every preset on small EXRs written with each renderer's names.
#include <Imath/ImathMatrix.h>
#include <OpenImageIO/filesystem.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <fhd/denoiser.hpp>
#include <fhd/error.hpp>
#include <fhd/io/layouts.hpp>

#include "helpers.hpp"
#include "synthetic.hpp"

using namespace fhd;
using namespace fhd::test;

namespace {
io::Binding bindFile(const std::string& name, const std::vector<std::string>& channels,
                     const std::string& layout = "auto",
                     std::map<std::string, std::string> maps = {},
                     io::Guides guides = io::Guides::Denoising) {
  OIIO::Filesystem::create_directory(tmpDir());
  const std::string path = tmpDir() + "/" + name + ".exr";
  writeTestExr(path, channels, 8, 6);
  const io::ExrFile f = io::readExr(path);
  return io::bindRoles(f, layout, maps, guides);
}
std::string src(const io::Binding& b, Role r) {
  auto it = b.roles.find(r);
  return it == b.roles.end() ? "(none)" : it->second.describe();
}
}  // namespace

TEST_CASE("Blender 4.x names: every light pass and the denoising guides", "[layouts]") {
  const std::string V = "ViewLayer.";
  auto b = bindFile(
      "blender4", concat({layer(V + "Combined", "R,G,B,A"), layer(V + "Denoising Albedo", "R,G,B"),
                          layer(V + "Denoising Normal", "X,Y,Z"), layer(V + "Denoising Depth", "Z"),
                          layer(V + "Normal", "X,Y,Z"), layer(V + "Position", "X,Y,Z"),
                          layer(V + "Depth", "Z"), layer(V + "DiffDir", "R,G,B"),
                          layer(V + "DiffInd", "R,G,B"), layer(V + "DiffCol", "R,G,B"),
                          layer(V + "GlossDir", "R,G,B"), layer(V + "GlossInd", "R,G,B"),
                          layer(V + "GlossCol", "R,G,B"), layer(V + "TransDir", "R,G,B"),
                          layer(V + "TransInd", "R,G,B"), layer(V + "TransCol", "R,G,B"),
                          layer(V + "Emit", "R,G,B"), layer(V + "Env", "R,G,B")}));
  CHECK(b.layout == "blender");
  CHECK(src(b, Role::Beauty) == "ViewLayer.Combined");
  CHECK(src(b, Role::Albedo) == "ViewLayer.Denoising Albedo");
  CHECK(src(b, Role::Normal) == "ViewLayer.Denoising Normal");
  CHECK(src(b, Role::Depth) == "ViewLayer.Denoising Depth (z)");
  CHECK(src(b, Role::Position) == "ViewLayer.Position");
  // Direct and indirect diffuse light are bound apart: the indirect is filtered coarse.
  CHECK(src(b, Role::DiffuseLight) == "ViewLayer.DiffDir");
  CHECK(src(b, Role::DiffuseIndirect) == "ViewLayer.DiffInd");
  CHECK(src(b, Role::DiffuseColor) == "ViewLayer.DiffCol");
  CHECK(src(b, Role::GlossyLight) == "ViewLayer.GlossDir + ViewLayer.GlossInd");
  CHECK(src(b, Role::TransmissionColor) == "ViewLayer.TransCol");
  CHECK(src(b, Role::Emission) == "ViewLayer.Emit + ViewLayer.Env");
  CHECK(b.alphaChannel >= 0);
}

TEST_CASE("Blender 4.x: --guides primary prefers Normal and Depth", "[layouts]") {
  const std::string V = "ViewLayer.";
  auto b =
      bindFile("blender4p",
               concat({layer(V + "Combined", "R,G,B,A"), layer(V + "Denoising Normal", "X,Y,Z"),
                       layer(V + "Denoising Depth", "Z"), layer(V + "Normal", "X,Y,Z"),
                       layer(V + "Depth", "Z")}),
               "auto", {}, io::Guides::Primary);
  CHECK(src(b, Role::Normal) == "ViewLayer.Normal");
  CHECK(src(b, Role::Depth) == "ViewLayer.Depth (z)");
}

TEST_CASE("Blender 5.x names and the raw beauty of Blender's denoiser", "[layouts]") {
  const std::string V = "Scene Layer.";
  auto b =
      bindFile("blender5",
               concat({layer(V + "Combined", "R,G,B,A"), layer(V + "Noisy Image", "R,G,B,A"),
                       layer(V + "Diffuse Direct", "R,G,B"), layer(V + "Diffuse Indirect", "R,G,B"),
                       layer(V + "Diffuse Color", "R,G,B"), layer(V + "Glossy Direct", "R,G,B"),
                       layer(V + "Glossy Color", "R,G,B"), layer(V + "Emission", "R,G,B"),
                       layer(V + "Environment", "R,G,B"), layer(V + "Denoising Normal", "X,Y,Z")}));
  CHECK(b.layout == "blender");
  CHECK(src(b, Role::Beauty) == "Scene Layer.Noisy Image");
  CHECK(src(b, Role::DiffuseLight) == "Scene Layer.Diffuse Direct");
  CHECK(src(b, Role::DiffuseIndirect) == "Scene Layer.Diffuse Indirect");
  CHECK(src(b, Role::DiffuseColor) == "Scene Layer.Diffuse Color");
  CHECK(src(b, Role::GlossyLight) == "Scene Layer.Glossy Direct");
  CHECK(src(b, Role::Emission) == "Scene Layer.Emission + Scene Layer.Environment");
  CHECK(src(b, Role::Albedo) == "Scene Layer.Diffuse Color");
}

TEST_CASE("pbrt-v4 gbuffer, new and old names", "[layouts]") {
  auto nw = bindFile("pbrt_new", concat({layer("", "R,G,B"),
                                         layer("Albedo", "R,G,B"),
                                         layer("P", "X,Y,Z"),
                                         layer("N", "X,Y,Z"),
                                         layer("Ns", "X,Y,Z"),
                                         {"dzdx", "dzdy", "u", "v"},
                                         layer("Variance", "R,G,B")}));
  CHECK(nw.layout == "pbrt");
  CHECK(src(nw, Role::Beauty) == "R,G,B");
  CHECK(src(nw, Role::Albedo) == "Albedo");
  CHECK(src(nw, Role::Normal) == "Ns");
  CHECK(src(nw, Role::Position) == "P");
  CHECK(src(nw, Role::Depth) == "P (z)");
  auto old =
      bindFile("pbrt_old", concat({layer("", "R,G,B"),
                                   layer("Albedo", "R,G,B"),
                                   {"Px", "Py", "Pz", "Nsx", "Nsy", "Nsz", "Nx", "Ny", "Nz"}}));
  CHECK(old.layout == "pbrt");
  CHECK(src(old, Role::Normal) == "Ns");
  CHECK(src(old, Role::Position) == "P");
}

TEST_CASE("Mitsuba 3 aov: user-named layers, depth as .T", "[layouts]") {
  auto b = bindFile("mitsuba", concat({layer("", "R,G,B,A"), layer("albedo", "R,G,B"),
                                       layer("nn", "X,Y,Z"), layer("dd", "T")}));
  CHECK(b.layout == "mitsuba");
  CHECK(src(b, Role::Albedo) == "albedo");
  CHECK(src(b, Role::Normal) == "nn");
  CHECK(src(b, Role::Depth) == "dd (t)");
}

TEST_CASE("Arnold AOVs", "[layouts]") {
  auto b = bindFile("arnold", concat({layer("", "R,G,B,A"), layer("diffuse_albedo", "R,G,B"),
                                      layer("diffuse_direct", "R,G,B"), layer("N", "R,G,B"),
                                      layer("P", "R,G,B"), layer("Z", "R")}));
  CHECK(b.layout == "arnold");
  CHECK(src(b, Role::Albedo) == "diffuse_albedo");
  CHECK(src(b, Role::Normal) == "N");
  CHECK(src(b, Role::Depth) == "Z (r)");
}

TEST_CASE("Plain R,G,B + albedo + N + Z, and case-insensitive matching", "[layouts]") {
  auto b = bindFile(
      "plain", concat({layer("", "R,G,B"), layer("ALBEDO", "R,G,B"), layer("N", "X,Y,Z"), {"Z"}}));
  CHECK(b.layout == "plain");
  CHECK(src(b, Role::Beauty) == "R,G,B");
  CHECK(src(b, Role::Albedo) == "ALBEDO");
  CHECK(src(b, Role::Normal) == "N");
  CHECK(src(b, Role::Depth) == "Z (z)");
  bool says = false;
  for (const auto& n : b.notes) says |= n.find("beauty / albedo") != std::string::npos;
  CHECK(says);
}

TEST_CASE("A preset forced by --layout, and roles overridden by --map", "[layouts]") {
  auto chans = concat(
      {layer("", "R,G,B"), layer("albedo", "R,G,B"), layer("myalb", "R,G,B"), layer("N", "X,Y,Z")});
  auto b = bindFile("mapped", chans, "plain", {{"albedo", "myalb"}});
  CHECK(b.layout == "plain");
  CHECK(src(b, Role::Albedo) == "myalb");
  auto sum = bindFile("mapped_sum", chans, "auto", {{"diffuse_light", "albedo+myalb"}});
  CHECK(src(sum, Role::DiffuseLight) == "albedo + myalb");
  CHECK_THROWS_AS(bindFile("mapped_bad", chans, "auto", {{"albedo", "nosuch"}}), fhd::Error);
  try {
    bindFile("mapped_bad2", chans, "auto", {{"albedo", "nosuch"}});
  } catch (const fhd::Error& e) {
    CHECK(e.code() == ErrorCode::BadInput);
    CHECK(std::string(e.what()).find("nosuch") != std::string::npos);
  }
  try {
    bindFile("mapped_role", chans, "auto", {{"albedoo", "albedo"}});
    FAIL("an unknown role must be refused");
  } catch (const fhd::Error& e) {
    CHECK(e.code() == ErrorCode::InvalidArgument);
  }
}

TEST_CASE("Multi-part EXR: one layer per part", "[layouts]") {
  OIIO::Filesystem::create_directory(tmpDir());
  const std::string path = tmpDir() + "/multipart.exr";
  const char* names[3] = {"rgba", "albedo", "normal"};
  std::vector<OIIO::ImageSpec> specs;
  for (int p = 0; p < 3; ++p) {
    OIIO::ImageSpec s(8, 6, 3, OIIO::TypeDesc::HALF);
    s.channelnames =
        p == 2 ? std::vector<std::string>{"X", "Y", "Z"} : std::vector<std::string>{"R", "G", "B"};
    s.attribute("oiio:subimagename", names[p]);
    specs.push_back(s);
  }
  auto out = OIIO::ImageOutput::create(path);
  REQUIRE(out->open(path, 3, specs.data()));
  std::vector<float> px(8 * 6 * 3, 0.5f);
  for (int p = 0; p < 3; ++p) {
    if (p) REQUIRE(out->open(path, specs[p], OIIO::ImageOutput::AppendSubimage));
    REQUIRE(out->write_image(OIIO::TypeDesc::FLOAT, px.data()));
  }
  out->close();
  const io::ExrFile f = io::readExr(path);
  REQUIRE(f.parts.size() == 3);
  auto b = io::bindRoles(f, "auto", {}, io::Guides::Denoising);
  CHECK(src(b, Role::Beauty) == "rgba");
  CHECK(src(b, Role::Albedo) == "albedo");
  CHECK(src(b, Role::Normal) == "normal");
  CHECK(b.beautyPart == 0);
}

TEST_CASE("The field of view comes from the header when it records one", "[layouts][fov]") {
  OIIO::ImageSpec spec(8, 6, 3, OIIO::TypeDesc::HALF);
  CHECK(io::headerFovDegrees(spec) == 0.0f);
  spec.attribute("fov", 40.0f);
  std::string src;
  CHECK(io::headerFovDegrees(spec, &src) == Approx(40.0f));
  CHECK(src == "fov");

  // worldToCamera: a rotation about y and a translation; the projection for a 50 degree
  // horizontal field of view, in each convention a renderer may use.
  const double t = std::tan(0.5 * 50.0 * 3.14159265358979 / 180.0);
  Imath::M44f cam;
  cam.setEulerAngles(Imath::V3f(0.0f, 0.7f, 0.0f));
  cam[3][0] = 1.5f, cam[3][1] = -2.0f, cam[3][2] = 4.0f;
  Imath::M44f centred(float(1 / t), 0, 0, 0, 0, float(1.6 / t), 0, 0, 0, 0, 1.001f, 1, 0, 0, -0.1f,
                      0);  // NDC in [-1, 1], row vectors
  Imath::M44f unit(float(0.5 / t), 0, 0, 0, 0, float(0.8 / t), 0, 0, 0.5f, 0.5f, 1.001f, 1, 0, 0,
                   -0.1f, 0);  // NDC in [0, 1] (pbrt-v4)
  for (bool columnVectors : {false, true})
    for (const Imath::M44f* proj : {&centred, &unit}) {
      Imath::M44f ndc = cam * *proj;
      Imath::M44f c = cam;
      if (columnVectors) ndc.transpose(), c.transpose();
      OIIO::ImageSpec m(8, 6, 3, OIIO::TypeDesc::HALF);
      m.attribute("worldToCamera", OIIO::TypeMatrix44, &c);
      m.attribute("worldToNDC", OIIO::TypeMatrix44, &ndc);
      INFO((proj == &unit ? "NDC [0,1]" : "NDC [-1,1]") << (columnVectors ? ", transposed" : ""));
      CHECK(io::headerFovDegrees(m, &src) == Approx(50.0f).epsilon(1e-4));
      CHECK(src == "worldToCamera and worldToNDC");
    }
  // pbrt-v4: column vectors, NDC in [0, 1], one scale for both axes over the shorter one
  // (the height of this 8x6 image): its 40 degrees vertical are 2 atan(tan(20) 8/6) across.
  {
    const double ts = std::tan(0.5 * 40.0 * 3.14159265358979 / 180.0);
    Imath::M44f pbrt(float(0.5 / ts), 0, 0, 0, 0, float(0.5 / ts), 0, 0, 0.5f, 0.5f, 1.001f, 1, 0,
                     0, -0.1f, 0);
    Imath::M44f ndc = cam * pbrt, c = cam;
    ndc.transpose(), c.transpose();
    OIIO::ImageSpec m(8, 6, 3, OIIO::TypeDesc::HALF);
    m.attribute("worldToCamera", OIIO::TypeMatrix44, &c);
    m.attribute("worldToNDC", OIIO::TypeMatrix44, &ndc);
    const double across = 2.0 * std::atan(ts * 8.0 / 6.0) * 180.0 / 3.14159265358979;
    CHECK(io::headerFovDegrees(m) == Approx(across).epsilon(1e-4));
  }
  // An orthographic projection has no field of view.
  Imath::M44f ortho(0.1f, 0, 0, 0, 0, 0.1f, 0, 0, 0, 0, 0.01f, 0, 0, 0, 0, 1);
  Imath::M44f ndc = cam * ortho;
  OIIO::ImageSpec o(8, 6, 3, OIIO::TypeDesc::HALF);
  o.attribute("worldToCamera", OIIO::TypeMatrix44, &cam);
  o.attribute("worldToNDC", OIIO::TypeMatrix44, &ndc);
  CHECK(io::headerFovDegrees(o) == 0.0f);
}

TEST_CASE("A header's field of view sets the pixel footprint over its display window",
          "[layouts][fov]") {
  AovStack s = noisyFlat(30, 20, 1.0f, 0.1f);
  Params p;
  p.radius = 1;
  const float estimated = referenceDenoise(s, p).pixelAngle;
  s.fovDegrees = 40.0f;
  s.fovWidth = 200;  // a 30-pixel crop of a 200-pixel-wide frame
  const float expect = float(2.0 * std::tan(20.0 * 3.14159265358979 / 180.0) / 200.0);
  CHECK(referenceDenoise(s, p).pixelAngle == Approx(expect).epsilon(1e-5));
  CHECK(referenceDenoise(s, p).pixelAngle != Approx(estimated));
  p.fovDegrees = 60.0f;  // --fov wins, and spans the image as given
  const float given = float(2.0 * std::tan(30.0 * 3.14159265358979 / 180.0) / 30.0);
  CHECK(referenceDenoise(s, p).pixelAngle == Approx(given).epsilon(1e-5));
}

TEST_CASE("Samples per pixel from the header: Blender's cycles.<layer>.samples, spp", "[layouts]") {
  OIIO::ImageSpec spec(8, 6, 3, OIIO::TypeDesc::HALF);
  CHECK(io::headerSamples(spec) == 0);
  spec.attribute("cycles.BG.samples", "64");
  spec.attribute("cycles.ViewLayer.samples", "16");
  std::string source;
  CHECK(io::headerSamples(spec, "ViewLayer", &source) == 16);
  CHECK(source == "cycles.ViewLayer.samples");
  CHECK(io::headerSamples(spec, "BG") == 64);
  OIIO::ImageSpec bad(8, 6, 3, OIIO::TypeDesc::HALF);
  bad.attribute("cycles.ViewLayer.samples", "16x");  // not a number: not taken
  CHECK(io::headerSamples(bad) == 0);
  bad.attribute("spp", 4);
  CHECK(io::headerSamples(bad) == 4);
  // A bundled Blender frame records its sample count, and the stack carries it.
  const io::ExrFile f = io::readExr(dataDir() + "/crops/room_1spp_s0.exr");
  CHECK(io::buildStack(f, io::bindRoles(f, "auto", {}, io::Guides::Primary)).samples == 1);
}
