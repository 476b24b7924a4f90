// SPDX-License-Identifier: Apache-2.0
// Frame patterns as oiiotool writes them (beauty.####.exr, beauty.@.exr, beauty.%04d.exr),
// expanded with OpenImageIO's Filesystem sequence utilities.
#pragma once
#include <string>
#include <vector>

namespace fhd::io {

bool isFramePattern(const std::string& path);

// Expands each pattern (others pass through): the frames of `frames` ("1-100", "1-100x2",
// "3,7,10-20") when given, else the frames found on disk. Throws Error(Usage) for a bad
// frame list, Error(NoInput) for a pattern that matches no file.
std::vector<std::string> expandFrames(const std::vector<std::string>& inputs,
                                      const std::string& frames);

}  // namespace fhd::io
