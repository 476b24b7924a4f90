// SPDX-License-Identifier: Apache-2.0
// Frame patterns: beauty.#.exr (oiiotool: four digits), beauty.####.exr (one digit per '#'),
// beauty.@@@@.exr, beauty.%04d.exr; expanded with OpenImageIO's Filesystem sequence utilities.
#pragma once
#include <string>
#include <vector>

namespace fhd::io {

bool isFramePattern(const std::string& path);

struct Frame {
  std::string path;
  int number = -1;  // the frame number, -1 for a file named outright
};

// Expands each pattern (others, and a file that exists under the pattern's very name when
// `frames` is empty, pass through): the frames of `frames` ("1-100", "1-100x2",
// "3,7,10-20") when given, else the frames found on disk. Throws Error(Usage) for a bad
// frame list, Error(NoInput) for a pattern that matches no file.
std::vector<Frame> expandFrames(const std::vector<std::string>& inputs, const std::string& frames);

// The most frames one --frames list may name (a larger sequence is split across runs).
inline constexpr long long kMaxFrames = 1000000;
// --frames LIST: N, A-B, A-BxS (S >= 1), comma-separated, plain integers only; refused
// (Error(Usage), naming the item) before anything is allocated when malformed or longer than
// kMaxFrames.
std::vector<int> parseFrameList(const std::string& spec);

// The output file of each frame: `pattern` with the frames' numbers. Throws Error(Usage).
std::vector<std::string> outputsFor(const std::string& pattern, const std::vector<Frame>& frames);

}  // namespace fhd::io
