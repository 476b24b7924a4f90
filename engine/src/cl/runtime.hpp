// SPDX-License-Identifier: Apache-2.0
// RAII over the Khronos C++ bindings: one context and profiling queue per device, and a
// program cache keyed by (source hash, options). Private to the engine.
#pragma once
#include <CL/opencl.hpp>
#include <fhd/device.hpp>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace fhd::cl_detail {

// The DeviceInfo of a device; `index` is its place in listDevices() (-1: not listed).
DeviceInfo describeDevice(cl_device_id device, int index);

// Finds an OpenCL device by its index in listDevices().
cl::Device deviceAt(int index);

// The source of a kernel file with common.cl prepended: embedded, or from $FHD_KERNEL_DIR.
std::string kernelSource(const std::string& file);
// Every kernel file except common.cl.
std::vector<std::string> kernelFiles();

// Turns a cl::Error into fhd::Error(Internal) that names the failing call.
[[noreturn]] void rethrow(const cl::Error& e, const std::string& what);
const char* clErrorName(cl_int code);

class Runtime {
 public:
  explicit Runtime(const DeviceInfo& info);
  // The caller's context and queue, retained.
  Runtime(cl_context context, cl_command_queue queue);
  // Builds (or returns from the cache) kernels/<file> with `options` appended to
  // -cl-std=CL1.2. Throws Error(Internal) carrying the full build log on failure.
  cl::Program program(const std::string& file, const std::string& options);

  cl::Context& context() { return context_; }
  cl::CommandQueue& queue() { return queue_; }
  const cl::Device& device() const { return device_; }
  const DeviceInfo& info() const { return info_; }
  bool profiling() const { return profiling_; }  // the queue records event times

 private:
  DeviceInfo info_;
  cl::Device device_;
  cl::Context context_;
  cl::CommandQueue queue_;
  bool profiling_ = true;
  std::mutex mutex_;
  std::map<std::string, cl::Program> cache_;
};

}  // namespace fhd::cl_detail
