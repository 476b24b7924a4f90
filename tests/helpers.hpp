// SPDX-License-Identifier: Apache-2.0
// Test helpers: small EXR files with chosen channel names, the test device, data paths.
#pragma once
#include <OpenImageIO/imageio.h>

#include <fhd/aov.hpp>
#include <fhd/device.hpp>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace fhd::test {

inline std::string dataDir() { return FHD_SOURCE_DIR "/data"; }
inline std::string tmpDir() { return FHD_BINARY_DIR "/test-tmp"; }

// The PoCL CPU device when there is one (tests must not need a GPU), else the default.
inline DeviceInfo testDevice() {
  for (const auto& d : listDevices())
    if (d.cpu) return d;
  return selectDevice("");
}

// Value of channel c at pixel (x, y): a deterministic pattern, positive.
inline float pattern(int c, int x, int y) { return 0.1f + 0.01f * ((x * 7 + y * 13 + c * 5) % 50); }

// Writes a one-part EXR with these channel names, every channel of `type`.
inline void writeTestExr(const std::string& path, const std::vector<std::string>& names, int w,
                         int h, OIIO::TypeDesc type = OIIO::TypeDesc::HALF,
                         std::function<float(int, int, int)> value = pattern) {
  OIIO::ImageSpec spec(w, h, int(names.size()), type);
  spec.channelnames = names;
  spec.alpha_channel = -1;
  spec.z_channel = -1;
  spec.attribute("compression", "zip");
  std::vector<float> px(std::size_t(w) * h * names.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < int(names.size()); ++c)
        px[(std::size_t(y) * w + x) * names.size() + c] = value(c, x, y);
  auto out = OIIO::ImageOutput::create(path);
  out->open(path, spec);
  out->write_image(OIIO::TypeDesc::FLOAT, px.data());
  out->close();
}

// "L" with suffixes "R,G,B" -> L.R, L.G, L.B (bare when L is empty).
inline std::vector<std::string> layer(const std::string& l, const std::string& suffixes) {
  std::vector<std::string> out;
  std::string s;
  for (char c : suffixes + ",") {
    if (c == ',') {
      out.push_back(l.empty() ? s : l + "." + s);
      s.clear();
    } else {
      s += c;
    }
  }
  return out;
}

inline std::vector<std::string> concat(std::initializer_list<std::vector<std::string>> parts) {
  std::vector<std::string> out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

}  // namespace fhd::test
