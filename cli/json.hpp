// SPDX-License-Identifier: Apache-2.0
// A minimal JSON writer for reports (--json): objects, arrays, strings, numbers.
#pragma once
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

namespace fhd::io {

inline std::string jsonString(const std::string& s) {
  std::string o = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\')
      o += '\\', o += char(c);
    else if (c == '\n')
      o += "\\n";
    else if (c < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else
      o += char(c);
  }
  return o + "\"";
}

inline std::string jsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

}  // namespace fhd::io
