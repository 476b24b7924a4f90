// SPDX-License-Identifier: Apache-2.0
// Writes the inputs of the command-line tests into a folder: good and deliberately bad files.
#include <OpenImageIO/deepdata.h>
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>

#include "helpers.hpp"

using namespace fhd::test;

int main(int argc, char** argv) {
  if (argc != 2) return 64;
  const std::string d = argv[1];
  std::filesystem::create_directories(d);
  std::filesystem::create_directories(d + "/no-vendors");
  const auto plain =
      concat({layer("", "R,G,B,A"), layer("albedo", "R,G,B"), layer("N", "X,Y,Z"), {"Z"}});
  writeTestExr(d + "/good.exr", plain, 24, 16);
  writeTestExr(d + "/no_beauty.exr", concat({layer("albedo", "R,G,B"), layer("N", "X,Y,Z")}), 8, 8);
  writeTestExr(d + "/nonfinite.exr", plain, 24, 16, OIIO::TypeDesc::FLOAT, [](int c, int x, int y) {
    if (c == 0 && y == 3 && (x == 4 || x == 9)) return std::nanf("");
    if (c == 1 && y == 7 && x == 2) return INFINITY;
    return pattern(c, x, y);
  });
  // Channels that differ only in case: which one a role reads would be a guess.
  writeTestExr(d + "/case_clash.exr",
               concat({layer("", "R,G,B"), layer("albedo", "R,G,B"), {"albedo.r"}}), 8, 8);
  // Normals that are zero on half the image and NaN on a few pixels.
  writeTestExr(d + "/bad_normals.exr", plain, 24, 16, OIIO::TypeDesc::FLOAT,
               [](int c, int x, int y) {
                 if (c >= 7 && c <= 9 && x < 12) return 0.0f;
                 if (c == 8 && y == 5 && x == 20) return std::nanf("");
                 return pattern(c, x, y);
               });
  // A beauty of unsigned integers (100 everywhere): written back as float, never as bits.
  {
    OIIO::ImageSpec spec(12, 8, 3, OIIO::TypeDesc::UINT);
    spec.channelnames = {"R", "G", "B"};
    std::vector<unsigned> px(12 * 8 * 3, 100u);
    auto out = OIIO::ImageOutput::create(d + "/uint_beauty.exr");
    if (!out || !out->open(d + "/uint_beauty.exr", spec) ||
        !out->write_image(OIIO::TypeDesc::UINT, px.data()) || !out->close()) {
      std::cerr << "uint_beauty.exr: " << OIIO::geterror() << "\n";
      return 1;
    }
  }
  {  // a deep image: one sample in every pixel
    OIIO::ImageSpec spec(4, 3, 4, OIIO::TypeDesc::FLOAT);
    spec.channelnames = {"R", "G", "B", "A"};
    spec.deep = true;
    OIIO::DeepData dd(spec);
    for (int p = 0; p < 12; ++p) dd.set_samples(p, 1);
    auto out = OIIO::ImageOutput::create(d + "/deep.exr");
    if (!out || !out->open(d + "/deep.exr", spec) || !out->write_deep_image(dd) || !out->close()) {
      std::cerr << "deep.exr: " << OIIO::geterror() << "\n";
      return 1;
    }
  }
  std::ofstream(d + "/not_exr.exr") << "this is not an EXR file\n";
  {  // the first half of a real file
    std::ifstream in(FHD_SOURCE_DIR "/data/crops/room_1spp_s0.exr", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(d + "/truncated.exr", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  {  // two parts of different sizes
    const std::string path = d + "/part_sizes.exr";
    OIIO::ImageSpec a(16, 12, 3, OIIO::TypeDesc::HALF), b(8, 6, 3, OIIO::TypeDesc::HALF);
    b.full_width = 16, b.full_height = 12;  // EXR parts share the display window
    a.attribute("oiio:subimagename", "rgba");
    b.attribute("oiio:subimagename", "albedo");
    OIIO::ImageSpec specs[2] = {a, b};
    auto out = OIIO::ImageOutput::create(path);
    if (!out->open(path, 2, specs)) {
      std::cerr << path << ": " << out->geterror() << "\n";
      return 1;
    }
    std::vector<float> px(16 * 12 * 3, 0.5f);
    out->write_image(OIIO::TypeDesc::FLOAT, px.data());
    out->open(path, b, OIIO::ImageOutput::AppendSubimage);
    out->write_image(OIIO::TypeDesc::FLOAT, px.data());
    out->close();
  }
  std::cout << "wrote the test inputs to " << d << "\n";
  return 0;
}
