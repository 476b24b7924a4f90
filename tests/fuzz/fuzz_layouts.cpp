// SPDX-License-Identifier: Apache-2.0
// libFuzzer harness for role binding: the input's lines are channel names (the first line,
// when it holds '=', a --map ROLE=LAYER), put in a small in-memory file; every layout preset
// binds it and builds its stacks. Only fhd::Error may come out.
#include <cstdint>
#include <fhd/error.hpp>
#include <fhd/io/layouts.hpp>
#include <sstream>
#include <string>

using namespace fhd::io;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  std::string line;
  std::map<std::string, std::string> maps;
  std::vector<std::string> names;
  bool first = true;
  while (std::getline(in, line) && names.size() < 64) {
    if (first && line.find('=') != std::string::npos) {
      maps[line.substr(0, line.find('='))] = line.substr(line.find('=') + 1);
    } else if (!line.empty()) {
      names.push_back(line);
    }
    first = false;
  }
  if (names.empty()) return 0;
  // Build the file as readExr() would: one part, 3x2 float pixels, the layers grouped.
  ExrFile f = makeExrFile(names, 3, 2);
  for (const std::string& layout : layoutNames()) {
    try {
      for (const std::string& vl : viewLayers(f, layout)) {
        const Binding b = bindRoles(f, layout, maps, Guides::Primary, vl);
        (void)buildStack(f, b);
      }
    } catch (const fhd::Error&) {
    }
  }
  return 0;
}
