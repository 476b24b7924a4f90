// SPDX-License-Identifier: Apache-2.0
// fhd::Error: the one error type of fhdenoise, with a short closed list of codes.
#pragma once
#include <stdexcept>
#include <string>

namespace fhd {

// Codes follow BSD sysexits.h so that scripts can tell failures apart; main() maps them 1:1.
enum class ErrorCode : int {
  Usage = 64,         // bad option or argument
  BadInput = 65,      // the input data is unusable (no beauty, sizes differ, non-finite, ...)
  NoInput = 66,       // an input file cannot be opened or is not an image
  NoDevice = 69,      // no OpenCL platform or no device matches
  Internal = 70,      // internal or kernel error (a kernel build failure carries its log)
  CannotCreate = 73,  // the output cannot be written
};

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
