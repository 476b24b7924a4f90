// SPDX-License-Identifier: Apache-2.0
// Role names and AovStack helpers.
#include <cstring>
#include <fhd/aov.hpp>
#include <fhd/error.hpp>

namespace fhd {

const char* roleName(Role role) {
  switch (role) {
    case Role::Beauty:
      return "beauty";
    case Role::Albedo:
      return "albedo";
    case Role::Normal:
      return "normal";
    case Role::Depth:
      return "depth";
    case Role::Position:
      return "position";
    case Role::DiffuseLight:
      return "diffuse_light";
    case Role::DiffuseIndirect:
      return "diffuse_indirect";
    case Role::DiffuseColor:
      return "diffuse_color";
    case Role::GlossyLight:
      return "glossy_light";
    case Role::GlossyColor:
      return "glossy_color";
    case Role::TransmissionLight:
      return "transmission_light";
    case Role::TransmissionColor:
      return "transmission_color";
    case Role::Emission:
      return "emission";
    case Role::DenoisingNormal:
      return "denoising_normal";
  }
  return "?";
}

std::optional<Role> roleFromName(const std::string& name) {
  for (Role r : kAllRoles)
    if (name == roleName(r)) return r;
  return std::nullopt;
}

int roleChannels(Role role) { return role == Role::Depth ? 1 : 3; }

const Plane& AovStack::at(Role r) const {
  auto it = planes.find(r);
  if (it == planes.end())
    throw Error(ErrorCode::BadInput, std::string("the AOV stack has no ") + roleName(r) + " plane");
  return it->second;
}

Plane& AovStack::set(Role r, int channels) {
  Plane& p = planes[r];
  p.channels = channels;
  p.data.assign(pixels() * std::size_t(channels), 0.0f);
  return p;
}

StackView AovStack::view() const {
  StackView v;
  v.width = width, v.height = height;
  v.fovDegrees = fovDegrees, v.fovWidth = fovWidth, v.samples = samples;
  for (const auto& [role, plane] : planes) {
    if (plane.channels < 1 || plane.data.size() != pixels() * std::size_t(plane.channels))
      throw Error(ErrorCode::BadInput,
                  std::string("the ") + roleName(role) + " plane has the wrong size");
    ImageView iv;
    iv.data = plane.data.data();
    iv.channels = plane.channels;
    v.planes[role] = iv;
  }
  return v;
}

namespace detail {
// IEEE 754 binary16 to float, subnormals, infinities and NaN included.
float halfToFloat(std::uint16_t h) {
  const std::uint32_t sign = std::uint32_t(h & 0x8000u) << 16;
  std::uint32_t exp = (h >> 10) & 0x1fu, man = h & 0x3ffu, bits;
  if (exp == 0x1f) {
    bits = sign | 0x7f800000u | (man << 13);
  } else if (exp != 0) {
    bits = sign | ((exp + 112u) << 23) | (man << 13);
  } else if (man == 0) {
    bits = sign;
  } else {  // subnormal: normalise
    exp = 113;
    while (!(man & 0x400u)) man <<= 1, --exp;
    bits = sign | (exp << 23) | ((man & 0x3ffu) << 13);
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}
}  // namespace detail

const char* errorCodeName(ErrorCode code) {
  switch (code) {
    case ErrorCode::InvalidArgument:
      return "invalid argument";
    case ErrorCode::BadInput:
      return "bad input";
    case ErrorCode::NoInput:
      return "cannot open input";
    case ErrorCode::UnsupportedDevice:
      return "unsupported device";
    case ErrorCode::OutOfMemory:
      return "out of memory";
    case ErrorCode::Cancelled:
      return "cancelled";
    case ErrorCode::KernelBuild:
      return "kernel build failed";
    case ErrorCode::CannotCreate:
      return "cannot create output";
    case ErrorCode::Internal:
      return "internal error";
  }
  return "error";
}

}  // namespace fhd
