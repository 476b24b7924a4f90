// SPDX-License-Identifier: Apache-2.0
// OpenCL devices as fhdenoise shows and selects them.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace fhd {

struct DeviceInfo {
  int index = -1;  // position in listDevices(), stable for one machine
  std::string platform;
  std::string platformVersion;  // "OpenCL 3.0 PoCL 3.1+debian ..."
  std::string name;
  std::string vendor;
  std::string version;  // the device's OpenCL version string
  bool gpu = false;
  bool cpu = false;
  unsigned computeUnits = 0;
  std::uint64_t globalMemory = 0;  // bytes
  std::uint64_t maxAlloc = 0;      // bytes, largest single buffer
  std::uint64_t localMemory = 0;   // bytes of local memory per work-group
};

// Every device of every platform. Throws Error(NoDevice) when there is no OpenCL platform.
std::vector<DeviceInfo> listDevices();

// spec: an index, "cpu", "gpu", or a case-insensitive substring of the device name. Empty:
// $FHD_DEVICE if set, else the first GPU, else the first CPU. Throws Error(NoDevice).
DeviceInfo selectDevice(const std::string& spec);

// Points POCL_CACHE_DIR at a private per-user cache folder ($XDG_CACHE_HOME or
// $HOME/.cache, then fhdenoise/pocl, mode 0700, owned by this user and writable by no one
// else) when it is unset, so that repeated runs reuse PoCL's compiled kernels; without HOME,
// or when that folder fails those checks, at a fresh private folder under $TMPDIR (mkdtemp,
// 0700) that is removed at exit. A process-wide setting:
// the library never calls it; the command line does, before its first OpenCL call. A
// POCL_CACHE_DIR the user set that is not a writable (or creatable) folder is
// Error(CannotCreate), said before a kernel build fails for it.
void prepareOpenCLEnvironment();

}  // namespace fhd
