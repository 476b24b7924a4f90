// SPDX-License-Identifier: Apache-2.0
// OpenCL runtime: device lookup, kernel sources, program build and cache.
#include "cl/runtime.hpp"

#include <cstdlib>
#include <fhd/error.hpp>
#include <fstream>
#include <functional>
#include <sstream>

#include "cl/embedded.hpp"

namespace fhd::cl_detail {

const char* clErrorName(cl_int code) {
  switch (code) {
    case CL_DEVICE_NOT_FOUND:
      return "CL_DEVICE_NOT_FOUND";
    case CL_DEVICE_NOT_AVAILABLE:
      return "CL_DEVICE_NOT_AVAILABLE";
    case CL_COMPILER_NOT_AVAILABLE:
      return "CL_COMPILER_NOT_AVAILABLE";
    case CL_MEM_OBJECT_ALLOCATION_FAILURE:
      return "CL_MEM_OBJECT_ALLOCATION_FAILURE";
    case CL_OUT_OF_RESOURCES:
      return "CL_OUT_OF_RESOURCES";
    case CL_OUT_OF_HOST_MEMORY:
      return "CL_OUT_OF_HOST_MEMORY";
    case CL_BUILD_PROGRAM_FAILURE:
      return "CL_BUILD_PROGRAM_FAILURE";
    case CL_INVALID_VALUE:
      return "CL_INVALID_VALUE";
    case CL_INVALID_BUFFER_SIZE:
      return "CL_INVALID_BUFFER_SIZE";
    case CL_INVALID_BUILD_OPTIONS:
      return "CL_INVALID_BUILD_OPTIONS";
    case CL_INVALID_KERNEL_NAME:
      return "CL_INVALID_KERNEL_NAME";
    case CL_INVALID_KERNEL_ARGS:
      return "CL_INVALID_KERNEL_ARGS";
    case CL_INVALID_ARG_SIZE:
      return "CL_INVALID_ARG_SIZE";
    case CL_INVALID_WORK_GROUP_SIZE:
      return "CL_INVALID_WORK_GROUP_SIZE";
    case CL_INVALID_WORK_ITEM_SIZE:
      return "CL_INVALID_WORK_ITEM_SIZE";
    case CL_INVALID_GLOBAL_WORK_SIZE:
      return "CL_INVALID_GLOBAL_WORK_SIZE";
    case -1001:
      return "CL_PLATFORM_NOT_FOUND_KHR";
    default:
      return "CL error";
  }
}

void rethrow(const cl::Error& e, const std::string& what) {
  std::ostringstream m;
  m << what << ": " << e.what() << " failed with " << clErrorName(e.err()) << " (" << e.err()
    << ")";
  const bool memory = e.err() == CL_MEM_OBJECT_ALLOCATION_FAILURE ||
                      e.err() == CL_OUT_OF_RESOURCES || e.err() == CL_OUT_OF_HOST_MEMORY;
  throw Error(memory ? ErrorCode::OutOfMemory : ErrorCode::Internal, m.str());
}

cl::Device deviceAt(int index) {
  std::vector<cl::Platform> platforms;
  cl::Platform::get(&platforms);
  int i = 0;
  for (auto& pl : platforms) {
    std::vector<cl::Device> devs;
    try {
      pl.getDevices(CL_DEVICE_TYPE_ALL, &devs);
    } catch (const cl::Error&) {
      continue;
    }
    for (auto& d : devs)
      if (i++ == index) return d;
  }
  throw Error(ErrorCode::UnsupportedDevice, "OpenCL device " + std::to_string(index) + " is gone");
}

std::vector<std::string> kernelFiles() {
  std::vector<std::string> out;
  for (const auto& k : embeddedKernels())
    if (std::string(k.file) != "common.cl") out.push_back(k.file);
  return out;
}

static std::string readKernelFile(const std::string& file) {
  if (const char* dir = std::getenv("FHD_KERNEL_DIR"); dir && *dir) {
    std::string path = std::string(dir) + "/" + file;
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(ErrorCode::Internal, "cannot read kernel " + path + " (FHD_KERNEL_DIR)");
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  }
  for (const auto& k : embeddedKernels())
    if (file == k.file) return k.source;
  throw Error(ErrorCode::Internal, "no kernel file " + file + " is embedded");
}

std::string kernelSource(const std::string& file) {
  // #line keeps compiler messages pointing at the right file and line.
  return "#line 1 \"common.cl\"\n" + readKernelFile("common.cl") + "\n#line 1 \"" + file + "\"\n" +
         readKernelFile(file);
}

Runtime::Runtime(const DeviceInfo& info) : info_(info) {
  try {
    device_ = deviceAt(info.index);
    context_ = cl::Context(device_);
    queue_ = cl::CommandQueue(context_, device_, CL_QUEUE_PROFILING_ENABLE);
  } catch (const cl::Error& e) {
    rethrow(e, "creating an OpenCL context on " + info.name);
  }
}

Runtime::Runtime(cl_context context, cl_command_queue queue) {
  if (!context || !queue)
    throw Error(ErrorCode::InvalidArgument, "Denoiser: a null cl_context or cl_command_queue");
  try {
    context_ = cl::Context(context, true);  // retained
    queue_ = cl::CommandQueue(queue, true);
    device_ = queue_.getInfo<CL_QUEUE_DEVICE>();
    profiling_ = (queue_.getInfo<CL_QUEUE_PROPERTIES>() & CL_QUEUE_PROFILING_ENABLE) != 0;
    info_ = describeDevice(device_.get(), -1);
  } catch (const cl::Error& e) {
    rethrow(e, "adopting the caller's OpenCL context and queue");
  }
}

cl::Program Runtime::program(const std::string& file, const std::string& options) {
  const std::string source = kernelSource(file);
  const std::string opts = "-cl-std=CL1.2" + options;
  const std::string key =
      file + "|" + std::to_string(std::hash<std::string>{}(source)) + "|" + opts;
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto it = cache_.find(key); it != cache_.end()) return it->second;
  cl::Program prog;
  try {
    prog = cl::Program(context_, source);
    prog.build(std::vector<cl::Device>{device_}, opts.c_str());
  } catch (const cl::BuildError& e) {
    std::string log;
    for (const auto& kv : e.getBuildLog()) log += kv.second;
    throw Error(ErrorCode::KernelBuild, "kernel build failed: " + file + " on " + info_.name, log);
  } catch (const cl::Error& e) {
    std::string log;
    try {
      log = prog.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device_);
    } catch (const cl::Error&) {
    }
    if (e.err() == CL_BUILD_PROGRAM_FAILURE || !log.empty())
      throw Error(ErrorCode::KernelBuild, "kernel build failed: " + file + " on " + info_.name,
                  log);
    rethrow(e, "building " + file);
  }
  cache_.emplace(key, prog);
  return prog;
}

}  // namespace fhd::cl_detail
