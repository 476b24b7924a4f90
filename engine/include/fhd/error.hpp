// SPDX-License-Identifier: Apache-2.0
// fhd::Error: the one error type of fhdenoise, with a short closed list of categories. The
// library throws it and nothing else (std::bad_alloc aside); the command line maps each
// category to an exit code (docs/cli.md).
#pragma once
#include <stdexcept>
#include <string>

namespace fhd {

enum class ErrorCode : int {
  InvalidArgument,    // a parameter or argument out of range; the message names the field
  BadInput,           // the input data is unusable (no beauty, sizes differ, non-finite, ...)
  NoInput,            // an input file cannot be opened or is not an image (fhdenoise::io)
  UnsupportedDevice,  // no OpenCL platform, no device matches, or it cannot run what is asked
  OutOfMemory,        // the device (or host) has too little memory for the frame
  Cancelled,          // the progress callback asked to stop
  KernelBuild,        // an OpenCL kernel failed to build; detail() holds the build log
  CannotCreate,       // an output cannot be written (fhdenoise::io)
  Internal,           // anything else: a bug, or an OpenCL call failing unexpectedly
};

// "invalid argument", "out of memory", ...: for messages.
const char* errorCodeName(ErrorCode code);

class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message, std::string detail = {})
      : std::runtime_error(message), code_(code), detail_(std::move(detail)) {}
  ErrorCode code() const noexcept { return code_; }
  // Extra text such as an OpenCL build log; empty when there is none.
  const std::string& detail() const noexcept { return detail_; }

 private:
  ErrorCode code_;
  std::string detail_;
};

}  // namespace fhd
