// SPDX-License-Identifier: Apache-2.0
// Frame pattern expansion through OIIO::Filesystem.
#include <OpenImageIO/filesystem.h>

#include <fhd/error.hpp>
#include <fhd/io/sequence.hpp>
#include <regex>
#include <sstream>

namespace fhd::io {

bool isFramePattern(const std::string& path) {
  static const std::regex printf_style("%0?[0-9]*d");
  return path.find('#') != std::string::npos || path.find('@') != std::string::npos ||
         std::regex_search(path, printf_style);
}

// oiiotool reads '#' as four digits and '@' as one; a run like '####' is read the way
// compositors write it, one digit per character (beauty.####.exr is beauty.1001.exr).
static std::string normalizeHashes(const std::string& p) {
  std::string out;
  for (std::size_t i = 0; i < p.size();) {
    std::size_t j = i;
    while (j < p.size() && p[j] == '#') ++j;
    if (j - i >= 2) {
      out.append(j - i, '@');
      i = j;
    } else {
      out += p[i++];
    }
  }
  return out;
}

static bool parsePattern(const std::string& in, std::string& pattern, std::string& spec) {
  return OIIO::Filesystem::parse_pattern(normalizeHashes(in).c_str(), 0, pattern, spec);
}

std::vector<int> parseFrameList(const std::string& spec) {
  // Items N, A-B or A-BxS (S >= 1; B may be below A to count down), comma-separated, every
  // number a plain integer; the count is known before anything is allocated.
  static const std::regex item(R"(^(-?[0-9]{1,10})(?:-(-?[0-9]{1,10})(?:x([0-9]{1,10}))?)?$)");
  auto bad = [&](const std::string& why) {
    throw Error(
        ErrorCode::InvalidArgument,
        "--frames " + spec + ": " + why + " (expected a list like 1-100, 1-100x2 or 3,7,10-20)");
  };
  struct Range {
    long long a, b, step;
  };
  std::vector<Range> ranges;
  long long count = 0;
  std::stringstream ss(spec);
  std::string part;
  while (std::getline(ss, part, ',')) {
    std::smatch m;
    if (!std::regex_match(part, m, item))
      bad("'" + part + "' is not a frame, range or stepped range");
    const long long a = std::stoll(m[1]), b = m[2].matched ? std::stoll(m[2]) : a;
    const long long step = m[3].matched ? std::stoll(m[3]) : 1;
    const long long lim = 2147483647;
    if (a < -lim || a > lim || b < -lim || b > lim || step > lim)
      bad("'" + part + "' is out of the range of frame numbers");
    if (step < 1) bad("a step must be at least 1");
    count += (b >= a ? b - a : a - b) / step + 1;
    if (count > kMaxFrames)
      bad("more than " + std::to_string(kMaxFrames) + " frames; split the sequence");
    ranges.push_back({a, b, step});
  }
  if (ranges.empty()) bad("no frames");
  std::vector<int> out;
  out.reserve(std::size_t(count));
  for (const Range& r : ranges)
    for (long long f = r.a; r.b >= r.a ? f <= r.b : f >= r.b; f += r.b >= r.a ? r.step : -r.step)
      out.push_back(int(f));
  return out;
}

std::vector<Frame> expandFrames(const std::vector<std::string>& inputs, const std::string& frames) {
  std::vector<Frame> out;
  for (const std::string& in : inputs) {
    // A file that exists under that very name is that file, '#' or '@' in it or not
    // (unless --frames asks for a sequence).
    if (!isFramePattern(in) || (frames.empty() && OIIO::Filesystem::is_regular(in))) {
      out.push_back({in, -1});
      continue;
    }
    std::string pattern, spec;
    if (!parsePattern(in, pattern, spec))
      throw Error(ErrorCode::InvalidArgument, in + ": not a frame pattern OpenImageIO understands");
    if (!frames.empty()) spec = frames;
    std::vector<int> numbers;
    std::vector<std::string> files;
    if (!spec.empty()) {
      numbers = parseFrameList(spec);
      OIIO::Filesystem::enumerate_file_sequence(pattern, numbers, files);
    } else {
      OIIO::Filesystem::scan_for_matching_filenames(pattern, numbers, files);
      if (files.empty()) throw Error(ErrorCode::NoInput, in + ": no file matches the pattern");
    }
    for (std::size_t i = 0; i < files.size(); ++i) out.push_back({files[i], numbers[i]});
  }
  return out;
}

std::vector<std::string> outputsFor(const std::string& outPattern,
                                    const std::vector<Frame>& frames) {
  std::string pattern, spec;
  if (!isFramePattern(outPattern) || !parsePattern(outPattern, pattern, spec))
    throw Error(
        ErrorCode::InvalidArgument,
        "-o " + outPattern + ": several frames need an output pattern such as out.####.exr");
  std::vector<int> numbers;
  for (const Frame& f : frames) {
    if (f.number < 0)
      throw Error(ErrorCode::InvalidArgument,
                  f.path + ": a frame sequence takes an input pattern, not a list");
    numbers.push_back(f.number);
  }
  std::vector<std::string> outs;
  OIIO::Filesystem::enumerate_file_sequence(pattern, numbers, outs);
  return outs;
}

}  // namespace fhd::io
