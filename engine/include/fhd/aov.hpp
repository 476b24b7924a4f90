// SPDX-License-Identifier: Apache-2.0
// fhd::AovStack: an in-memory AOV stack, named float planes by role. No files here.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace fhd {

// What a plane means to the filter. Light components come as (light, colour) pairs whose
// product is that component's contribution to the beauty; emission is added as it is.
enum class Role {
  Beauty,
  Albedo,
  Normal,
  Depth,
  Position,
  DiffuseLight,
  DiffuseIndirect,  // when given apart (Blender's DiffInd), DiffuseLight is the direct light
  DiffuseColor,
  GlossyLight,
  GlossyColor,
  TransmissionLight,
  TransmissionColor,
  Emission,
  // The normal at the first non-specular vertex of the path (Blender's Denoising Normal).
  // Only its zero-ness is read: zero on a surface pixel means the path left the scene after
  // mirror or glass bounces (a mirror showing the sky or a lamp), and such pixels are
  // averaged only with each other (Params::escaped).
  DenoisingNormal,
};
inline constexpr std::array<Role, 14> kAllRoles = {Role::Beauty,
                                                   Role::Albedo,
                                                   Role::Normal,
                                                   Role::Depth,
                                                   Role::Position,
                                                   Role::DiffuseLight,
                                                   Role::DiffuseIndirect,
                                                   Role::DiffuseColor,
                                                   Role::GlossyLight,
                                                   Role::GlossyColor,
                                                   Role::TransmissionLight,
                                                   Role::TransmissionColor,
                                                   Role::Emission,
                                                   Role::DenoisingNormal};

// "beauty", "diffuse_light", ...: the names used by --map and in reports.
const char* roleName(Role role);
std::optional<Role> roleFromName(const std::string& name);
// 1 for depth, 3 for everything else.
int roleChannels(Role role);

// One plane: width*height pixels of `channels` interleaved floats.
struct Plane {
  int channels = 0;
  std::vector<float> data;
};

// The pixel types an ImageView reads.
enum class PixelType { Float32, Float16 };

// One plane over the caller's memory, read in place (no copy): channel c of pixel (x, y) is
// the value of `type` at data + y * rowStride + x * pixelStride + c * (size of type). The
// first roleChannels(role) channels of each pixel are read (an RGBA buffer serves as RGB).
// The memory must stay valid while a call that reads the view runs.
struct ImageView {
  const void* data = nullptr;
  PixelType type = PixelType::Float32;
  int channels = 3;                // channels per pixel in the buffer (at least the role's)
  std::ptrdiff_t pixelStride = 0;  // bytes from one pixel to the next; 0: channels * size
  std::ptrdiff_t rowStride = 0;    // bytes from one row to the next; 0: width * pixelStride
};

struct AovStack;

// An AOV stack over caller memory: what Denoiser::execute() reads. AovStack::view() gives
// one over an AovStack's planes.
struct StackView {
  int width = 0;
  int height = 0;
  std::map<Role, ImageView> planes;
  float fovDegrees = 0.0f;  // as AovStack's
  int fovWidth = 0;
  int samples = 0;

  bool has(Role r) const { return planes.count(r) != 0; }
  std::size_t pixels() const { return std::size_t(width) * std::size_t(height); }
};

struct AovStack {
  int width = 0;
  int height = 0;
  std::map<Role, Plane> planes;
  // Horizontal field of view in degrees when the file states it; 0 when unknown.
  float fovDegrees = 0.0f;
  int fovWidth = 0;  // pixels the field of view spans (the display window); 0: width
  int samples = 0;   // samples per pixel when the file states it; 0 when unknown

  bool has(Role r) const { return planes.count(r) != 0; }
  const Plane& at(Role r) const;
  Plane& set(Role r, int channels);  // allocates a zeroed plane of this image's size
  std::size_t pixels() const { return std::size_t(width) * std::size_t(height); }
  StackView view() const;  // views over these planes (valid while they are)
};

}  // namespace fhd
