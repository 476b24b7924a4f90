// SPDX-License-Identifier: Apache-2.0
// EXR files through OpenImageIO: read every part natively (for bit-exact pass-through),
// group channels into layers, and write results atomically (temporary file, then rename).
#pragma once
#include <OpenImageIO/imageio.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace fhd::io {

struct Part {
  std::string name;                   // oiio:subimagename, may be empty
  OIIO::ImageSpec spec;               // with per-channel formats
  std::vector<unsigned char> native;  // pixels in their own formats, channel-interleaved
  std::size_t pixelBytes() const { return spec.pixel_bytes(true); }
  // Channel `c` of every pixel as float.
  std::vector<float> channelAsFloat(int c) const;
};

// A layer: channels sharing the name before the last dot, within one part.
struct Layer {
  std::string name;  // "ViewLayer.DiffDir", "" for bare R,G,B,A
  int part = 0;
  std::map<std::string, int> suffix;  // lower-case suffix ("r", "x", "z", "t") -> channel
  std::vector<int> channels;          // in file order
  // Channel names that differ only in case ("Combined.R" and "Combined.r"): such a layer is
  // refused when a role reads it.
  std::vector<std::string> caseClashes;
};

struct ExrFile {
  std::string path;
  std::vector<Part> parts;
  std::vector<Layer> layers;
  const Layer* findLayer(const std::string& name) const;
};

// Throws Error(NoInput) when the file cannot be opened or is no image, Error(BadInput) when
// its pixels cannot be read (a truncated file).
ExrFile readExr(const std::string& path);

// A one-part file in memory with these channels (float, zero), grouped into layers as
// readExr() groups them: for tests and fuzzing of the role binding.
ExrFile makeExrFile(const std::vector<std::string>& channels, int width, int height);

// The largest data window readExr() reads, in pixels per part (--max-pixels): a header that
// declares more is refused (Error(BadInput)) before any allocation. Default 2^28 (16384^2).
inline constexpr std::uint64_t kDefaultMaxPixels = std::uint64_t(1) << 28;
void setMaxPixels(std::uint64_t pixels);

// A result written over existing channels: their names, part and place are kept; half
// stays half, float stays float (an integer channel becomes float: results are not integers).
struct Replace {
  int part = 0;
  std::vector<int> channels;                // R, G, B of that part
  const std::vector<float>* rgb = nullptr;  // width*height*3
};

// A layer to add to the output: name (without suffix), RGB floats, half or float.
struct NewLayer {
  std::string name;                         // "" writes bare R,G,B
  const std::vector<float>* rgb = nullptr;  // width*height*3
  OIIO::TypeDesc type = OIIO::TypeDesc::HALF;
  int part = 0;
};

struct WriteSpec {
  std::vector<Replace> replace;  // the denoised beauties
  std::vector<NewLayer> add;     // extra layers (components)
  // false: a plain file of one part, replace[0] as bare R,G,B (its type kept), the channel
  // alphaFrom of that part as A (bit for bit), then `add`; nothing else.
  bool passthrough = true;
  int alphaFrom = -1;
  std::map<std::string, std::string> attributes;  // added to every part's header
};

// Writes `out` with the input's parts, compression and header attributes. Atomic: a
// temporary file in the target folder, renamed at the end. Throws Error(CannotCreate).
void writeExr(const ExrFile& in, const WriteSpec& ws, const std::string& out);

// PNG, JPEG or TIFF (by the extension): formats for a display, not for linear layers.
bool isDisplayFormat(const std::string& path);

// Writes a beauty alone for display: 8-bit, sRGB-encoded (values clipped to [0, 1]), with
// its alpha when given (not in JPEG). Atomic like writeExr(). Throws Error(CannotCreate).
void writeDisplay(const std::vector<float>& rgb, const std::vector<float>* alpha, int width,
                  int height, const std::string& out);

// Removes the temporary file a writeExr() in progress is writing, if any. Async-signal-safe:
// for SIGINT/SIGTERM handlers, so that an interrupted run leaves no partial file.
void removeActiveTemporary() noexcept;

// A new, empty temporary file beside `path`, created exclusively (O_EXCL, never through a
// link, mode 0666 less the umask) under an unpredictable name that keeps the extension
// (OpenImageIO picks the format by it) and stays short: ".<up to 64 characters of the
// name>.tmp-XXXXXX<extension>". Temporaries of this program older than a day in that folder
// (a killed run's) are removed first. Throws Error(CannotCreate).
std::string createTemporaryFor(const std::string& path);

// Rejects outputs we cannot create before any work is done: the folder must exist and be
// writable, and an existing output must be a regular file (a device or a FIFO is never
// replaced). Throws Error(CannotCreate).
void checkWritable(const std::string& path);

// Whether two paths name the same existing file (the same device and inode: through links,
// "..", "./" alike).
bool sameFile(const std::string& a, const std::string& b);

}  // namespace fhd::io
