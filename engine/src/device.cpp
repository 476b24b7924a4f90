// SPDX-License-Identifier: Apache-2.0
// Device listing and selection: --device, $FHD_DEVICE, default GPU-then-CPU.
#include <ftw.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CL/opencl.hpp>
#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <fhd/device.hpp>
#include <fhd/error.hpp>
#include <string>
#include <vector>

#include "cl/runtime.hpp"

namespace fhd {

namespace {
void mkdirs(const std::string& path) {
  for (std::size_t i = 1; i <= path.size(); ++i)
    if (i == path.size() || path[i] == '/') ::mkdir(path.substr(0, i).c_str(), 0700);
}
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}
const char* kNoPlatform =
    "no OpenCL platform found: install pocl-opencl-icd (the CPU device) or a GPU vendor's "
    "OpenCL driver, and check that /etc/OpenCL/vendors lists it";
}  // namespace

void prepareOpenCLEnvironment() {
  const char* cur = std::getenv("POCL_CACHE_DIR");
  if (cur && *cur) {
    // The user's choice: it must be a folder PoCL can write (or create), else every kernel
    // build would fail with a message that does not say why.
    struct stat st {};
    const std::string dir = cur;
    const std::string why =
        ::stat(cur, &st) == 0
            ? (!S_ISDIR(st.st_mode) ? "is not a folder"
                                    : (::access(cur, W_OK | X_OK) != 0 ? "is not writable" : ""))
            : [&] {
                const std::size_t slash = dir.find_last_of('/');
                const std::string parent = slash == std::string::npos ? "."
                                           : slash == 0               ? "/"
                                                                      : dir.substr(0, slash);
                return ::access(parent.c_str(), W_OK | X_OK) != 0
                           ? std::string("does not exist and cannot be created")
                           : std::string();
              }();
    if (!why.empty())
      throw Error(ErrorCode::CannotCreate,
                  "POCL_CACHE_DIR=" + dir + " " + why +
                      ": PoCL keeps its compiled kernels there; point it at a writable folder, "
                      "or unset it");
    return;
  }
  std::string base;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x)
    base = x;
  else if (const char* h = std::getenv("HOME"); h && *h)
    base = std::string(h) + "/.cache";
  if (!base.empty()) {
    const std::string dir = base + "/fhdenoise/pocl";
    mkdirs(dir);
    ::chmod(dir.c_str(), 0700);
    // PoCL loads the compiled kernels it finds there: only a folder of this user's that no
    // one else can write is used.
    struct stat st {};
    if (::lstat(dir.c_str(), &st) == 0 && S_ISDIR(st.st_mode) && st.st_uid == ::getuid() &&
        (st.st_mode & 022) == 0) {
      ::setenv("POCL_CACHE_DIR", dir.c_str(), 0);
      return;
    }
  }
  // No usable private folder (no HOME, or one that cannot hold it): a fresh folder of this
  // process's own, created exclusively (mode 0700) under $TMPDIR, removed at exit. Kernels
  // are then built afresh each run, but PoCL neither fails for want of a cache nor falls
  // back to a shared one.
  const char* t = std::getenv("TMPDIR");
  static std::string temp = std::string(t && *t ? t : "/tmp") + "/fhdenoise-pocl-XXXXXX";
  std::vector<char> buf(temp.begin(), temp.end());
  buf.push_back('\0');
  if (!::mkdtemp(buf.data())) return;
  temp = buf.data();
  ::setenv("POCL_CACHE_DIR", temp.c_str(), 1);
  std::atexit([] {
    ::nftw(
        temp.c_str(),
        [](const char* path, const struct stat*, int, struct FTW*) { return ::remove(path); }, 16,
        FTW_DEPTH | FTW_PHYS);
  });
}

namespace cl_detail {
DeviceInfo describeDevice(cl_device_id id, int index) {
  const cl::Device d(id, true);
  const cl::Platform pl(d.getInfo<CL_DEVICE_PLATFORM>(), true);
  DeviceInfo info;
  info.index = index;
  info.platform = pl.getInfo<CL_PLATFORM_NAME>();
  info.platformVersion = pl.getInfo<CL_PLATFORM_VERSION>();
  info.name = d.getInfo<CL_DEVICE_NAME>();
  info.vendor = d.getInfo<CL_DEVICE_VENDOR>();
  info.version = d.getInfo<CL_DEVICE_VERSION>();
  const cl_device_type t = d.getInfo<CL_DEVICE_TYPE>();
  info.gpu = (t & CL_DEVICE_TYPE_GPU) != 0;
  info.cpu = (t & CL_DEVICE_TYPE_CPU) != 0;
  info.computeUnits = d.getInfo<CL_DEVICE_MAX_COMPUTE_UNITS>();
  info.globalMemory = d.getInfo<CL_DEVICE_GLOBAL_MEM_SIZE>();
  info.maxAlloc = d.getInfo<CL_DEVICE_MAX_MEM_ALLOC_SIZE>();
  info.localMemory = d.getInfo<CL_DEVICE_LOCAL_MEM_SIZE>();
  return info;
}
}  // namespace cl_detail

std::vector<DeviceInfo> listDevices() {
  std::vector<cl::Platform> platforms;
  try {
    cl::Platform::get(&platforms);
  } catch (const cl::Error&) {
    throw Error(ErrorCode::UnsupportedDevice, kNoPlatform);
  }
  if (platforms.empty()) throw Error(ErrorCode::UnsupportedDevice, kNoPlatform);
  std::vector<DeviceInfo> out;
  for (auto& pl : platforms) {
    std::vector<cl::Device> devs;
    try {
      pl.getDevices(CL_DEVICE_TYPE_ALL, &devs);
    } catch (const cl::Error&) {
      continue;  // a platform without devices
    }
    for (auto& d : devs) {
      DeviceInfo info = cl_detail::describeDevice(d.get(), int(out.size()));
      out.push_back(info);
    }
  }
  if (out.empty()) throw Error(ErrorCode::UnsupportedDevice, kNoPlatform);
  return out;
}

DeviceInfo selectDevice(const std::string& specIn) {
  std::string spec = specIn;
  std::string from = "device";
  if (spec.empty())
    if (const char* e = std::getenv("FHD_DEVICE"); e && *e) spec = e, from = "FHD_DEVICE";
  const auto devs = listDevices();
  if (spec.empty()) {
    for (const auto& d : devs)
      if (d.gpu) return d;
    for (const auto& d : devs)
      if (d.cpu) return d;
    return devs.front();
  }
  const std::string s = lower(spec);
  if (std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); })) {
    // Digits alone are an index; one beyond any machine's device count is no device.
    const std::size_t i = s.size() <= 9 ? std::size_t(std::stoul(s)) : devs.size();
    if (i < devs.size()) return devs[i];
    throw Error(ErrorCode::UnsupportedDevice, from + " " + spec +
                                                  ": no such device index (there are " +
                                                  std::to_string(devs.size()) + ")");
  }
  for (const auto& d : devs)
    if ((s == "gpu" && d.gpu) || (s == "cpu" && d.cpu)) return d;
  if (s != "gpu" && s != "cpu")
    for (const auto& d : devs)
      if (lower(d.name).find(s) != std::string::npos) return d;
  throw Error(ErrorCode::UnsupportedDevice, from + " " + spec + ": no OpenCL device matches");
}

}  // namespace fhd
