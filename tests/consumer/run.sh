#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs the build under test into a temporary prefix, builds the consumer against it with
# find_package(fhdenoise), and again with add_subdirectory() of the source tree; runs both.
# Usage: run.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1 build=$2
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
cmake --install "$build" --prefix "$d/prefix" > /dev/null
for f in include/fhd/denoiser.hpp include/fhd/version.h include/fhd/io/exr.hpp \
         lib/cmake/fhdenoise/fhdenoiseConfig.cmake lib/cmake/fhdenoise/fhdenoiseConfigVersion.cmake \
         lib/pkgconfig/fhdenoise.pc; do
  [ -e "$d/prefix/$f" ] || { echo "FAIL: $f not installed"; exit 1; }
done
if grep -rqs "$src" "$d/prefix/lib" "$d/prefix/include"; then
  echo "FAIL: an installed file names the source tree $src"; exit 1
fi
cmake -S "$src/tests/consumer" -B "$d/pkg" -DMODE=package -DCMAKE_PREFIX_PATH="$d/prefix" > /dev/null
cmake --build "$d/pkg" -j2 > /dev/null
"$d/pkg/denoise_flat"
"$d/pkg/read_and_denoise" "$src/data/crops/room_1spp_s0.exr" "$d/out.exr"
[ -s "$d/out.exr" ] || { echo "FAIL: read_and_denoise wrote nothing"; exit 1; }
# pkg-config finds the engine too.
# pkg-config finds the engine too, wherever the prefix is: a program links with its flags alone.
pc=$(find "$d/prefix" -name fhdenoise.pc | head -n 1)
flags=$(PKG_CONFIG_PATH=$(dirname "$pc") pkg-config --cflags --libs fhdenoise)
g++ -std=c++17 "$src/tests/consumer/denoise_flat.cpp" -o "$d/flat_pc" $flags \
  || { echo "FAIL: pkg-config's flags ($flags) do not build a program"; exit 1; }
"$d/flat_pc"
# The C++ example of docs/api.md builds and runs as written.
awk '/^## C\+\+: denoise an image/ {f=1} f && /^```cpp/ {c=1; next} c && /^```/ {exit} c' \
  "$src/docs/api.md" > "$d/api_example.cpp"
grep -q 'int main' "$d/api_example.cpp" || { echo "FAIL: no C++ example found in docs/api.md"; exit 1; }
g++ -std=c++17 "$d/api_example.cpp" -o "$d/api_example" $flags
grep -q "filtered in" <<<"$(FHD_DEVICE=cpu "$d/api_example")" || { echo "FAIL: docs/api.md's example"; exit 1; }
cmake -S "$src/tests/consumer" -B "$d/sub" -DMODE=subdirectory -DFHD_SOURCE="$src" > /dev/null
cmake --build "$d/sub" -j2 --target denoise_flat > /dev/null
"$d/sub/denoise_flat"
echo "ok: an installed fhdenoise (find_package, pkg-config) and add_subdirectory() both link and run"
