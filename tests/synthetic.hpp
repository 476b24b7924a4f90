// SPDX-License-Identifier: Apache-2.0
// Synthetic AOV stacks with known answers, built in memory with a fixed seed.
#pragma once
#include <cmath>
#include <fhd/aov.hpp>
#include <random>

namespace fhd::test {

// A plane facing the camera: beauty = f(x, y), normal (0,0,1), depth z(x, y).
template <class F, class Z>
AovStack planeStack(int w, int h, F beauty, Z depth, bool withNormal = true) {
  AovStack s;
  s.width = w;
  s.height = h;
  s.fovDegrees = 40.0f;
  Plane& b = s.set(Role::Beauty, 3);
  Plane& n = s.set(Role::Normal, 3);
  Plane& d = s.set(Role::Depth, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i = std::size_t(y) * w + x;
      for (int c = 0; c < 3; ++c) b.data[3 * i + c] = beauty(x, y, c);
      n.data[3 * i + 2] = 1.0f;
      d.data[i] = depth(x, y);
    }
  if (!withNormal) s.planes.erase(Role::Normal);
  return s;
}

// A wall facing the camera with a Position pass (40 x 30, 40 degrees: a footprint of 0.036 at
// depth 2): for x >= 20 a ledge `ledge` in front of it, lit `right` where the wall is lit
// `left`, and the pixel (10, 15) lifted off the wall by `lift` and lit `spot`.
inline AovStack ledgeStack(float ledge, float left, float right, float lift = 0.0f,
                           float spot = 1.0f) {
  auto depth = [=](int x, int y) {
    return 2.0f - (x >= 20 ? ledge : 0.0f) - (x == 10 && y == 15 ? lift : 0.0f);
  };
  AovStack s = planeStack(
      40, 30, [=](int x, int y, int) { return x == 10 && y == 15 ? spot
                                              : x >= 20          ? right
                                                                 : left; },
      depth);
  Plane& pos = s.set(Role::Position, 3);
  const float step = 2.0f * std::tan(20.0f * 3.14159265f / 180.0f) / 40.0f;
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) {
      float* v = &pos.data[3 * (std::size_t(y) * 40 + x)];
      const float z = depth(x, y);
      v[0] = (float(x) - 20.0f) * step * z, v[1] = (float(y) - 15.0f) * step * z, v[2] = z;
    }
  return s;
}

// Gaussian noise around `mean` (clamped at 0), the same for every call with this seed.
inline AovStack noisyFlat(int w, int h, float mean, float sigma, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(mean, sigma);
  std::vector<float> v(std::size_t(w) * h);
  for (auto& x : v) x = std::max(0.0f, g(rng));
  return planeStack(
      w, h, [&](int x, int y, int) { return v[std::size_t(y) * w + x]; },
      [](int, int) { return 2.0f; });
}

// A flat noisy field (mean 1, deviation 0.1) with one firefly of 200 at (32, 32).
inline AovStack fireflyStack() {
  AovStack s = noisyFlat(64, 64, 1.0f, 0.1f);
  auto& b = s.planes[Role::Beauty].data;
  for (int c = 0; c < 3; ++c) b[3 * (32 * 64 + 32) + c] = 200.0f;
  return s;
}

// A light seen directly beside a lit surface, one flat plane to the guides: for x < 15 a
// light (emission 10, no diffuse light, zero denoising normal), to its right a surface
// (diffuse light 1, no emission) with one pixel, (30, 15), whose sample hit the light.
inline AovStack lightSilhouetteStack() {
  auto light = [](int x, int y) { return x < 15 || (x == 30 && y == 15); };
  AovStack s = planeStack(
      40, 30, [&](int x, int y, int) { return light(x, y) ? 10.0f : 1.0f; },
      [](int, int) { return 2.0f; });
  Plane& e = s.set(Role::Emission, 3);
  Plane& d = s.set(Role::DiffuseLight, 3);
  Plane& n = s.set(Role::DenoisingNormal, 3);
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) {
      const std::size_t i = 3 * (std::size_t(y) * 40 + x);
      for (int c = 0; c < 3; ++c) (light(x, y) ? e : d).data[i + c] = light(x, y) ? 10.0f : 1.0f;
      if (!light(x, y)) n.data[i + 2] = 1.0f;
    }
  return s;
}

// A light's straight edge at 1 spp, jagged as its samples fell: as lightSilhouetteStack
// without the lone sample, the light for x < 15 and on column 15 in the rows y % 3 == 0, of
// emission 10 + ripple on odd rows. `transposed`: the same along a row, 30 x 40 (the light
// for y < 15, row 15 where x % 3 == 0).
inline AovStack straightLightStack(bool transposed = false, float ripple = 0.0f) {
  const int w = transposed ? 30 : 40, h = transposed ? 40 : 30;
  auto light = [=](int x, int y) {
    if (transposed) std::swap(x, y);
    return x < 15 || (x == 15 && y % 3 == 0);
  };
  auto value = [=](int x, int y) { return 10.0f + ripple * float((transposed ? x : y) % 2); };
  AovStack s = planeStack(
      w, h, [&](int x, int y, int) { return light(x, y) ? value(x, y) : 1.0f; },
      [](int, int) { return 2.0f; });
  Plane& e = s.set(Role::Emission, 3);
  Plane& d = s.set(Role::DiffuseLight, 3);
  Plane& n = s.set(Role::DenoisingNormal, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i = 3 * (std::size_t(y) * w + x);
      for (int c = 0; c < 3; ++c)
        (light(x, y) ? e : d).data[i + c] = light(x, y) ? value(x, y) : 1.0f;
      if (!light(x, y)) n.data[i + 2] = 1.0f;
    }
  return s;
}

// A mirror, one flat plane to the guides, reflecting a dark frame (x < 20: value 1, a
// surface) beside the sky (x >= 20: value 30, zero denoising normal: escaped), at 1 spp. On
// the frame's jagged edge the samples of (19, 10) and (19, 20) escaped: the settled pixels.
inline AovStack jaggedEdgeStack() {
  auto sky = [](int x, int y) { return x >= 20 || (x == 19 && (y == 10 || y == 20)); };
  AovStack s = planeStack(
      40, 30, [&](int x, int y, int) { return sky(x, y) ? 30.0f : 1.0f; },
      [](int, int) { return 2.0f; });
  Plane& n = s.set(Role::DenoisingNormal, 3);
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x)
      if (!sky(x, y)) n.data[3 * (std::size_t(y) * 40 + x) + 2] = 1.0f;
  return s;
}

// The same mirror at `samples` spp, reflecting a frame one pixel wide (x = 20: value 0, 90%
// of its samples hit it) across a window whose pixels half escape (value 10, half hit): the
// Denoising Normal's length is the share of the pixel's samples that hit.
inline AovStack hitFractionStack(int samples) {
  AovStack s = planeStack(
      40, 30, [](int x, int, int) { return x == 20 ? 0.0f : 10.0f; },
      [](int, int) { return 2.0f; });
  s.samples = samples;
  Plane& n = s.set(Role::DenoisingNormal, 3);
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) n.data[3 * (std::size_t(y) * 40 + x) + 2] = x == 20 ? 0.9f : 0.5f;
  return s;
}

// A mirror at `samples` spp reflecting two thin dark bars across a bright window, all on the
// glossy light (the beauty is the glossy light). The window's pixels half escape (h
// `windowH`, 0.8 by default; glossy 10). The bar at x = 20 covers its pixels alike all down
// its column (h 0.9, glossy 0.1): an edge's coherent share. At x = 30 which samples hit is a
// coin toss (h 0.9 on even rows, 0.96 on odd ones, glossy 0.1).
inline AovStack coverEdgeStack(int samples, float windowH = 0.8f) {
  auto bar = [](int x) { return x == 20 || x == 30; };
  AovStack s = planeStack(
      40, 30, [&](int x, int, int) { return bar(x) ? 0.1f : 10.0f; },
      [](int, int) { return 2.0f; });
  s.samples = samples;
  s.set(Role::GlossyLight, 3).data = s.at(Role::Beauty).data;
  Plane& n = s.set(Role::DenoisingNormal, 3);
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x)
      n.data[3 * (std::size_t(y) * 40 + x) + 2] = x == 20   ? 0.9f
                                                  : x == 30 ? (y % 2 ? 0.96f : 0.9f)
                                                            : windowH;
  return s;
}

// A mirror at 1 spp whose every path escaped (zero denoising normal), all on the glossy light
// (the beauty is the glossy light): 1 everywhere but a bright line one pixel wide at x = 20,
// 30 (a window's edge seen in it). With `surface` the same values on a plain surface.
inline AovStack escapedLineStack(bool surface = false) {
  AovStack s = planeStack(
      40, 30, [](int x, int, int) { return x == 20 ? 30.0f : 1.0f; },
      [](int, int) { return 2.0f; });
  s.set(Role::GlossyLight, 3).data = s.at(Role::Beauty).data;
  Plane& n = s.set(Role::DenoisingNormal, 3);
  if (surface)
    for (std::size_t i = 0; i < n.data.size(); i += 3) n.data[i + 2] = 1.0f;
  return s;
}

// A mirror at 1 spp, all on the glossy light (the beauty is the glossy light), reflecting a
// window frame's bar two pixels wide (x = 20, 21: the paths hit it, glossy 0.05) across the
// sky (the paths escaped: zero denoising normal, glossy 30). Beside it, at x = 26 and 27, a
// sunlit glazing bar the paths hit (glossy 30): samples of the bar's kind as bright as the
// sky, beyond the bar's 5x5.
inline AovStack mirroredBarStack() {
  auto bar = [](int x) { return x == 20 || x == 21; };
  auto glazing = [](int x, int) { return x == 26 || x == 27; };
  AovStack s = planeStack(
      40, 30, [&](int x, int, int) { return bar(x) ? 0.05f : 30.0f; },
      [](int, int) { return 2.0f; });
  s.set(Role::GlossyLight, 3).data = s.at(Role::Beauty).data;
  Plane& n = s.set(Role::DenoisingNormal, 3);
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x)
      if (bar(x) || glazing(x, y)) n.data[3 * (std::size_t(y) * 40 + x) + 2] = 1.0f;
  return s;
}

// A flat wall at `samples` spp lit directly (DiffuseLight, colour 0.5): 1 everywhere but on
// every `period`-th pixel along a diagonal pattern, where a rare bright sample gives `peak`
// (a small lamp's light, sampled rarely). Its light and colour in other roles on request (a
// rough plate's glossy light: GlossyLight, GlossyColor).
inline AovStack rareLampStack(int samples, int period, float peak, int w = 96, int h = 64,
                              Role lightRole = Role::DiffuseLight,
                              Role colourRole = Role::DiffuseColor) {
  auto light = [=](int x, int y) { return (x * 7 + y * 13) % period == 0 ? peak : 1.0f; };
  AovStack s = planeStack(
      w, h, [&](int x, int y, int) { return 0.5f * light(x, y); }, [](int, int) { return 2.0f; });
  s.samples = samples;
  Plane& d = s.set(lightRole, 3);
  Plane& a = s.set(colourRole, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        d.data[3 * (std::size_t(y) * w + x) + c] = light(x, y);
        a.data[3 * (std::size_t(y) * w + x) + c] = 0.5f;
      }
  return s;
}

// A glossy wall at `samples` spp, 64 x 48 at depth 2: glossy light `light(x, y)`, colour 0.5;
// the left half faces the camera, the right half faces up (its normal (0, 1, 0)), so the
// geometric tests tell them apart.
template <class L>
AovStack glossyWall(int samples, L light) {
  const int w = 64, h = 48;
  AovStack s = planeStack(
      w, h, [&](int x, int y, int) { return 0.5f * light(x, y); }, [](int, int) { return 2.0f; });
  s.samples = samples;
  Plane& l = s.set(Role::GlossyLight, 3);
  Plane& a = s.set(Role::GlossyColor, 3);
  Plane& n = s.planes.at(Role::Normal);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i = 3 * (std::size_t(y) * w + x);
      for (int c = 0; c < 3; ++c) l.data[i + c] = light(x, y), a.data[i + c] = 0.5f;
      if (x >= w / 2) n.data[i + 1] = 1.0f, n.data[i + 2] = 0.0f;
    }
  return s;
}

// A mirror at `samples` spp (no diffuse colour, glossy colour 0.9) showing a checker of albedo
// 0.2 and 0.8 in blocks of 4 x 4 pixels, lit by 2, all on the glossy light (the beauty is the
// glossy contribution); every path hits (unit Denoising Normal). The glossy light is
// albedo x 2 times a multiplicative noise of deviation `noise` (seed 11). The Denoising Albedo
// is 0.9 x the checker's albedo, or with `rough` 0.9 x 0.5 or 0.9 on a coin toss per pixel
// (a rough plate, whose albedo seen is noise, not the light's texture). `dark` is the checker's
// darker albedo (0.75: a faint wallpaper).
inline AovStack mirrorCheckerStack(int samples, float noise, bool rough = false, int w = 96,
                                   int h = 80, float dark = 0.2f) {
  std::mt19937 rng(11);
  std::normal_distribution<float> g(1.0f, noise);
  std::bernoulli_distribution coin(0.5);
  auto albedo = [dark](int x, int y) { return (x / 4 + y / 4) % 2 ? dark : 0.8f; };
  std::vector<float> light(std::size_t(w) * h), seen(light.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i = std::size_t(y) * w + x;
      light[i] = albedo(x, y) * 2.0f * (noise > 0.0f ? std::max(g(rng), 0.0f) : 1.0f);
      seen[i] = 0.9f * (rough ? (coin(rng) ? 0.5f : 1.0f) : albedo(x, y));
    }
  AovStack s = planeStack(
      w, h, [&](int x, int y, int) { return 0.9f * light[std::size_t(y) * w + x]; },
      [](int, int) { return 2.0f; });
  s.samples = samples;
  Plane& l = s.set(Role::GlossyLight, 3);
  Plane& c = s.set(Role::GlossyColor, 3);
  Plane& a = s.set(Role::Albedo, 3);
  Plane& n = s.set(Role::DenoisingNormal, 3);
  for (std::size_t i = 0; i < light.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      l.data[3 * i + k] = light[i];
      c.data[3 * i + k] = 0.9f;
      a.data[3 * i + k] = seen[i];
    }
    n.data[3 * i + 2] = 1.0f;
  }
  return s;
}

// Sun through blinds at 1 spp: a wall facing the camera (DiffuseLight, colour 0.5) crossed by
// stripes of light `period` pixels apart (half of each lit), their normal at `angle` radians
// from the x axis. A lit pixel's one sample sees the sun with probability `hit` (value
// 0.8 to 1.2 over hit, so its mean is 1), a dark one never (seed 5).
struct StripeWall {
  AovStack stack;
  float angle, period;
  bool lit(int x, int y) const {
    const float u = float(x) * std::cos(angle) + float(y) * std::sin(angle);
    return std::fmod(std::fmod(u, period) + period, period) < 0.5f * period;
  }
};
inline StripeWall stripeWall(int w, int h, float angle, float period, float hit = 0.5f,
                             float depthStep = 0.0f) {
  StripeWall sw{AovStack{}, angle, period};
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> light(std::size_t(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      light[std::size_t(y) * w + x] =
          sw.lit(x, y) && u(rng) < hit ? (0.8f + 0.4f * u(rng)) / hit : 0.0f;
  sw.stack = planeStack(
      w, h, [&](int x, int y, int) { return 0.5f * light[std::size_t(y) * w + x]; },
      [&](int x, int) { return x >= w / 2 ? 2.0f + depthStep : 2.0f; });
  Plane& d = sw.stack.set(Role::DiffuseLight, 3);
  Plane& a = sw.stack.set(Role::DiffuseColor, 3);
  for (std::size_t i = 0; i < light.size(); ++i)
    for (int c = 0; c < 3; ++c) d.data[3 * i + c] = light[i], a.data[3 * i + c] = 0.5f;
  return sw;
}

}  // namespace fhd::test
