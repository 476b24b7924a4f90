// SPDX-License-Identifier: Apache-2.0
// Frame pattern expansion through OIIO::Filesystem.
#include "sequence.hpp"

#include <fhd/error.hpp>

#include <OpenImageIO/filesystem.h>
#include <regex>

namespace fhd::io {

bool isFramePattern(const std::string& path) {
  static const std::regex printf_style("%0?[0-9]*d");
  return path.find('#') != std::string::npos || path.find('@') != std::string::npos ||
         std::regex_search(path, printf_style);
}

std::vector<std::string> expandFrames(const std::vector<std::string>& inputs,
                                      const std::string& frames) {
  std::vector<std::string> out;
  for (const std::string& in : inputs) {
    if (!isFramePattern(in)) {
      out.push_back(in);
      continue;
    }
    std::string pattern, spec;
    if (!OIIO::Filesystem::parse_pattern(in.c_str(), 0, pattern, spec))
      throw Error(ErrorCode::Usage, in + ": not a frame pattern OpenImageIO understands");
    if (!frames.empty()) spec = frames;
    std::vector<int> numbers;
    std::vector<std::string> files;
    if (!spec.empty()) {
      if (!OIIO::Filesystem::enumerate_sequence(spec, numbers) || numbers.empty())
        throw Error(ErrorCode::Usage, "--frames " + spec + ": expected a list like 1-100, 1-100x2 or 3,7,10-20");
      OIIO::Filesystem::enumerate_file_sequence(pattern, numbers, files);
    } else {
      OIIO::Filesystem::scan_for_matching_filenames(pattern, numbers, files);
      if (files.empty()) throw Error(ErrorCode::NoInput, in + ": no file matches the pattern");
    }
    out.insert(out.end(), files.begin(), files.end());
  }
  return out;
}

}  // namespace fhd::io
