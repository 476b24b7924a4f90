// SPDX-License-Identifier: Apache-2.0
// EXR reading and writing with OpenImageIO.
#include <Imath/half.h>
#include <OpenImageIO/filesystem.h>
#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fhd/denoiser.hpp>
#include <fhd/error.hpp>
#include <fhd/io/exr.hpp>
#include <fstream>
#include <functional>
#include <map>
#include <regex>

namespace fhd::io {
using OIIO::TypeDesc;

std::vector<float> Part::channelAsFloat(int c) const {
  const std::size_t n = std::size_t(spec.width) * spec.height;
  const std::size_t stride = pixelBytes();
  std::size_t off = 0;
  for (int i = 0; i < c; ++i) off += spec.channelformat(i).size();
  const TypeDesc t = spec.channelformat(c);
  std::vector<float> out(n);
  const unsigned char* p = native.data() + off;
  for (std::size_t i = 0; i < n; ++i, p += stride) {
    if (t == TypeDesc::HALF) {
      Imath::half h;
      std::memcpy(&h, p, 2);
      out[i] = float(h);
    } else if (t == TypeDesc::FLOAT) {
      std::memcpy(&out[i], p, 4);
    } else if (t == TypeDesc::UINT) {
      unsigned u;
      std::memcpy(&u, p, 4);
      out[i] = float(u);
    } else {
      out[i] = 0.0f;
    }
  }
  return out;
}

const Layer* ExrFile::findLayer(const std::string& name) const {
  for (const Layer& l : layers)
    if (l.name == name) return &l;
  return nullptr;
}

static std::string lower(std::string s) {
  for (auto& c : s) c = char(std::tolower((unsigned char)c));
  return s;
}

// Groups channels by the name before the last dot. Bare channels other than R,G,B,A become
// layers of their own ("Z"); old pbrt names Px,Py,Pz / Nsx,Nsy,Nsz become layers "P", "Ns".
static void groupLayers(ExrFile& f) {
  const bool multipart = f.parts.size() > 1;
  for (int pi = 0; pi < int(f.parts.size()); ++pi) {
    const auto& spec = f.parts[pi].spec;
    std::map<std::string, int> index;  // layer name -> position in f.layers
    auto add = [&](const std::string& layer, const std::string& suffix, int c) {
      auto it = index.find(layer);
      if (it == index.end()) {
        index[layer] = int(f.layers.size());
        f.layers.push_back(Layer{layer, pi, {}, {}, {}});
        it = index.find(layer);
      }
      Layer& L = f.layers[it->second];
      if (auto same = L.suffix.find(lower(suffix)); same != L.suffix.end())
        L.caseClashes.push_back(spec.channelnames[same->second] + " and " + spec.channelnames[c]);
      L.suffix[lower(suffix)] = c;
      L.channels.push_back(c);
    };
    std::map<std::string, int> bare;
    for (int c = 0; c < spec.nchannels; ++c) bare[spec.channelnames[c]] = c;
    const std::string bareLayer = multipart ? f.parts[pi].name : "";
    for (int c = 0; c < spec.nchannels; ++c) {
      const std::string& ch = spec.channelnames[c];
      auto dot = ch.rfind('.');
      if (dot != std::string::npos) {
        add(ch.substr(0, dot), ch.substr(dot + 1), c);
        continue;
      }
      const std::string lc = lower(ch);
      if (multipart && !bareLayer.empty()) {  // a part is a layer: "normal" with X,Y,Z
        add(bareLayer, ch, c);
        continue;
      }
      if (lc == "r" || lc == "g" || lc == "b" || lc == "a") {
        add(bareLayer, ch, c);
        continue;
      }
      if (ch.size() >= 2) {
        const std::string pre = ch.substr(0, ch.size() - 1);
        const char last = char(std::tolower((unsigned char)ch.back()));
        if ((last == 'x' || last == 'y' || last == 'z') && bare.count(pre + "x") &&
            bare.count(pre + "y") && bare.count(pre + "z")) {
          add(pre, std::string(1, last), c);
          continue;
        }
      }
      add(ch, ch, c);
    }
  }
}

ExrFile makeExrFile(const std::vector<std::string>& channels, int width, int height) {
  ExrFile f;
  f.path = "(memory)";
  Part part;
  part.spec = OIIO::ImageSpec(width, height, int(channels.size()), TypeDesc::FLOAT);
  part.spec.channelnames = channels;
  part.spec.channelformats.assign(channels.size(), TypeDesc::FLOAT);
  part.native.assign(part.pixelBytes() * std::size_t(width) * height, 0);
  f.parts.push_back(std::move(part));
  groupLayers(f);
  return f;
}

namespace {
std::uint64_t g_maxPixels = kDefaultMaxPixels;
}  // namespace
void setMaxPixels(std::uint64_t n) { g_maxPixels = n; }

namespace {
// Walks the headers of an OpenEXR file before OpenEXR does, so that what a header declares
// cannot make it allocate more than the file could hold: every attribute must fit in the
// file, every part's data window must hold at most --max-pixels pixels, and its table of
// chunk offsets (8 bytes a chunk, stored in the file) must fit in the file too. A file that
// is not OpenEXR is left to OpenImageIO to name.
void checkExrHeaders(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return;
  in.seekg(0, std::ios::end);
  const std::int64_t fileSize = std::int64_t(in.tellg());
  in.seekg(0);
  unsigned char head[8];
  if (!in.read(reinterpret_cast<char*>(head), 8) || head[0] != 0x76 || head[1] != 0x2f ||
      head[2] != 0x31 || head[3] != 0x01)
    return;
  // The version field: the version in its low byte, flags above (0x200 tiled, 0x400 long
  // names, 0x800 deep, 0x1000 multi-part).
  const std::uint32_t flags = std::uint32_t(head[4]) | std::uint32_t(head[5]) << 8 |
                              std::uint32_t(head[6]) << 16 | std::uint32_t(head[7]) << 24;
  const bool multipart = (flags & 0x1000) != 0, singleTiled = (flags & 0x200) != 0;
  auto bad = [&](const std::string& why) {
    throw Error(ErrorCode::BadInput, path + ": corrupt OpenEXR header: " + why);
  };
  auto readString = [&](std::string& out) {
    out.clear();
    for (int i = 0; i < 256; ++i) {
      const int c = in.get();
      if (c == EOF) bad("it ends inside an attribute name");
      if (c == 0) return;
      out += char(c);
    }
    bad("an attribute name longer than 255 characters");
  };
  auto le32 = [](const unsigned char* b) {
    return std::int32_t(std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 | std::uint32_t(b[2]) << 16 |
                        std::uint32_t(b[3]) << 24);
  };
  for (int part = 0;; ++part) {
    if (part >= 100000) bad("more than 100000 parts");
    std::int32_t box[4] = {0, 0, -1, -1};
    bool haveBox = false, tiled = singleTiled && !multipart;
    std::int64_t tileX = 0, tileY = 0, chunkCount = -1;
    double bytesPerPixel = 0;
    int linesPerChunk = 1;
    std::string name, type;
    int attributes = 0;
    for (;; ++attributes) {
      readString(name);
      if (name.empty()) break;  // the end of this header
      if (attributes >= 100000) bad("more than 100000 attributes in one header");
      readString(type);
      unsigned char sz[4];
      if (!in.read(reinterpret_cast<char*>(sz), 4)) bad("it ends inside attribute " + name);
      const std::int64_t size = le32(sz);
      const std::int64_t at = std::int64_t(in.tellg());
      for (char& c : name)  // the name goes into a message: printable characters only
        if (c < 32 || c > 126) c = '?';
      if (size < 0 || at + size > fileSize)
        bad("attribute " + name + " declares " + std::to_string(size) + " bytes, more than the " +
            std::to_string(fileSize) + "-byte file holds");
      // OpenEXR reads the value of a type it knows by the type, not by the declared size: the
      // two must agree, or its reading and this walk part ways (and it allocates what the
      // misread bytes say).
      static const std::map<std::string, std::int64_t> fixed = {{"box2i", 16},
                                                                {"box2f", 16},
                                                                {"chromaticities", 32},
                                                                {"compression", 1},
                                                                {"double", 8},
                                                                {"envmap", 1},
                                                                {"deepImageState", 1},
                                                                {"float", 4},
                                                                {"int", 4},
                                                                {"keycode", 28},
                                                                {"lineOrder", 1},
                                                                {"m33f", 36},
                                                                {"m33d", 72},
                                                                {"m44f", 64},
                                                                {"m44d", 128},
                                                                {"rational", 8},
                                                                {"tiledesc", 9},
                                                                {"timecode", 8},
                                                                {"v2i", 8},
                                                                {"v2f", 8},
                                                                {"v2d", 16},
                                                                {"v3i", 12},
                                                                {"v3f", 12},
                                                                {"v3d", 24}};
      if (auto ft = fixed.find(type); ft != fixed.end() && ft->second != size)
        bad("attribute " + name + " of type " + type + " declares " + std::to_string(size) +
            " bytes; the type has " + std::to_string(ft->second));
      const bool structured = type == "chlist" || type == "preview";
      if (structured && size > (1 << 24)) bad("attribute " + name + " is over 16 MiB");
      std::vector<unsigned char> v;
      if (structured || (name == "dataWindow" && size == 16) || (name == "tiles" && size == 9) ||
          (name == "compression" && size == 1) || (name == "chunkCount" && size == 4) ||
          (name == "type" && size <= 64)) {
        v.resize(std::size_t(size));
        in.read(reinterpret_cast<char*>(v.data()), size);
      } else {
        in.seekg(size, std::ios::cur);
      }
      if (!in) bad("it ends inside attribute " + name);
      if (type == "chlist") {  // entries until an empty name, which must end the value
        std::size_t k = 0;
        while (k < v.size() && v[k] != 0) {
          std::size_t e = k;
          while (e < v.size() && v[e] != 0) ++e;
          if (e - k > 255 || e + 17 > v.size())
            bad("attribute " + name + " is a broken channel list");
          k = e + 17;
        }
        if (k + 1 != v.size()) bad("attribute " + name + " is a channel list of the wrong size");
      } else if (type == "preview") {  // width, height, then 4 bytes a pixel
        if (v.size() < 8 ||
            std::uint64_t(std::uint32_t(le32(&v[0]))) * std::uint32_t(le32(&v[4])) * 4 + 8 !=
                v.size())
          bad("attribute " + name + " is a preview of the wrong size");
      }
      if (name == "dataWindow" && size == 16) {
        for (int k = 0; k < 4; ++k) box[k] = le32(&v[4 * k]);
        haveBox = true;
      } else if (name == "tiles" && size == 9) {
        tileX = std::uint32_t(le32(&v[0])), tileY = std::uint32_t(le32(&v[4]));
      } else if (name == "compression" && size == 1) {
        static const int lines[] = {1, 1, 1, 16, 32, 16, 32, 32, 32, 256};
        linesPerChunk = v[0] < 10 ? lines[v[0]] : 1;
      } else if (name == "channels" && type == "chlist") {
        // name\0, pixel type, pLinear + 3 reserved, x and y sampling; a \0 ends the list.
        bytesPerPixel = 0;
        std::size_t k = 0;
        while (k < v.size() && v[k] != 0) {
          while (k < v.size() && v[k] != 0) ++k;  // the name
          if (k + 17 > v.size()) break;
          const std::int32_t t = le32(&v[k + 1]), xs = le32(&v[k + 9]);
          bytesPerPixel += double(t == 1 ? 2 : 4) / double(xs > 0 ? xs : 1);
          k += 17;
        }
      } else if (name == "chunkCount" && size == 4) {
        chunkCount = le32(&v[0]);
      } else if (name == "type" && size <= 64) {
        const std::string t(v.begin(), v.end());
        tiled = t.find("tile") != std::string::npos;
      }
    }
    if (attributes == 0) {
      if (multipart && part > 0) break;  // the empty header that ends a multi-part list
      bad("an empty header");
    }
    if (!haveBox) bad("part " + std::to_string(part) + " has no dataWindow");
    const std::int64_t w = std::int64_t(box[2]) - box[0] + 1, h = std::int64_t(box[3]) - box[1] + 1;
    if (w <= 0 || h <= 0 || double(w) * double(h) > double(g_maxPixels))
      throw Error(ErrorCode::BadInput, path + ": part " + std::to_string(part) + " declares " +
                                           std::to_string(w) + "x" + std::to_string(h) +
                                           " pixels, more than --max-pixels " +
                                           std::to_string(g_maxPixels));
    std::int64_t chunks = chunkCount;
    if (chunks < 0)
      chunks = tiled && tileX > 0 && tileY > 0
                   ? ((w + tileX - 1) / tileX) * ((h + tileY - 1) / tileY)
                   : (h + linesPerChunk - 1) / linesPerChunk;
    // OpenEXR's buffer for one chunk: linesPerChunk whole rows (or one tile), even when the
    // image has fewer rows. A legitimate file's is at most its own pixels' size; beyond that,
    // and beyond 256 MiB, the header only claims an allocation.
    const double chunkBytes =
        (tiled && tileX > 0 ? double(tileX) * double(tileY) : double(w) * double(linesPerChunk)) *
        bytesPerPixel;
    if (chunkBytes > std::max(256.0 * (1 << 20), 2.0 * double(w) * double(h) * bytesPerPixel))
      bad("part " + std::to_string(part) + " declares chunks of " +
          std::to_string(std::int64_t(chunkBytes)) + " bytes for a " + std::to_string(w) + "x" +
          std::to_string(h) + " image");
    if (chunks < 0 || chunks > fileSize / 8)
      bad("part " + std::to_string(part) + " declares " + std::to_string(chunks) +
          " chunks, whose offsets alone need more than the " + std::to_string(fileSize) +
          "-byte file");
    if (!multipart) break;
  }
}
}  // namespace

ExrFile readExr(const std::string& path) {
  if (!OIIO::Filesystem::exists(path)) throw Error(ErrorCode::NoInput, path + ": no such file");
  if (OIIO::Filesystem::is_directory(path))
    throw Error(ErrorCode::NoInput, path + ": is a folder, not an EXR file");
  checkExrHeaders(path);
  auto in = OIIO::ImageInput::open(path);
  if (!in) {
    std::string e = OIIO::geterror();
    throw Error(ErrorCode::NoInput,
                path + ": cannot open as an image" + (e.empty() ? std::string() : " (" + e + ")"));
  }
  if (std::strcmp(in->format_name(), "openexr") != 0)
    throw Error(ErrorCode::NoInput, path + ": is a " + in->format_name() + " file, not OpenEXR");
  ExrFile f;
  f.path = path;
  for (int s = 0; in->seek_subimage(s, 0); ++s) {
    Part part;
    part.spec = in->spec();
    part.name = part.spec.get_string_attribute("oiio:subimagename");
    if (part.spec.channelformats.empty())
      part.spec.channelformats.assign(part.spec.nchannels, part.spec.format);
    if (part.spec.deep)
      throw Error(ErrorCode::BadInput, path + ": part " + std::to_string(s) +
                                           " is a deep image; fhdenoise reads flat EXR images "
                                           "(flatten it first, e.g. oiiotool --flatten)");
    if (part.spec.depth > 1 || part.spec.nchannels < 1)
      throw Error(ErrorCode::BadInput,
                  path + ": part " + std::to_string(s) + " is not a flat 2D image");
    // The declared data window decides what is allocated: bounded before anything is.
    const double pixels = double(part.spec.width) * double(part.spec.height);
    if (part.spec.width <= 0 || part.spec.height <= 0 || pixels > double(g_maxPixels))
      throw Error(ErrorCode::BadInput,
                  path + ": part " + std::to_string(s) + " declares " +
                      std::to_string(part.spec.width) + "x" + std::to_string(part.spec.height) +
                      " pixels, more than --max-pixels " + std::to_string(g_maxPixels));
    part.native.resize(part.pixelBytes() * std::size_t(part.spec.width) * part.spec.height);
    if (!in->read_image(s, 0, 0, part.spec.nchannels, TypeDesc::UNKNOWN, part.native.data())) {
      std::string e = in->geterror();
      throw Error(ErrorCode::BadInput, path + ": cannot read the pixels of part " +
                                           std::to_string(s) + ", the file may be truncated (" +
                                           e.substr(0, 200) + ")");
    }
    f.parts.push_back(std::move(part));
  }
  if (f.parts.empty()) throw Error(ErrorCode::NoInput, path + ": holds no image");
  groupLayers(f);
  return f;
}

namespace {
// The temporary file being written, for removeActiveTemporary(); empty when none.
char g_activeTemporary[4096] = {0};
volatile std::sig_atomic_t g_hasTemporary = 0;

struct ActiveTemporary {
  explicit ActiveTemporary(const std::string& path) {
    std::snprintf(g_activeTemporary, sizeof g_activeTemporary, "%s", path.c_str());
    g_hasTemporary = 1;
  }
  ~ActiveTemporary() { g_hasTemporary = 0; }
};
}  // namespace

void removeActiveTemporary() noexcept {
  if (g_hasTemporary) ::unlink(g_activeTemporary);
}

namespace {
// Temporaries of this program (".<name>.tmp-XXXXXX.<ext>", or the earlier
// ".<name>.tmp-<pid>-<n>.<ext>") in `dir` that a killed run left behind: removed when they
// are this user's regular files and older than a day, so that no run still writes them.
void removeStaleTemporaries(const std::string& dir) {
  static const std::regex stale(R"(^\..+\.tmp-([A-Za-z0-9]{6}|[0-9]+-[0-9]+)\.[A-Za-z0-9]+$)");
  DIR* d = ::opendir(dir.empty() ? "." : dir.c_str());
  if (!d) return;
  const std::time_t dayAgo = std::time(nullptr) - 24 * 3600;
  while (const dirent* e = ::readdir(d)) {
    if (!std::regex_match(e->d_name, stale)) continue;
    const std::string p = (dir.empty() ? std::string(".") : dir) + "/" + e->d_name;
    struct stat st {};
    if (::lstat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && st.st_uid == ::getuid() &&
        st.st_mtime < dayAgo)
      ::unlink(p.c_str());
  }
  ::closedir(d);
}
}  // namespace

std::string createTemporaryFor(const std::string& path) {
  const std::string dir = OIIO::Filesystem::parent_path(path);
  removeStaleTemporaries(dir);
  const std::string ext = OIIO::Filesystem::extension(path).empty()
                              ? std::string(".exr")
                              : OIIO::Filesystem::extension(path).substr(0, 16);
  const std::string base = OIIO::Filesystem::filename(path).substr(0, 64);
  std::string tmpl = (dir.empty() ? std::string() : dir + "/") + "." + base + ".tmp-XXXXXX" + ext;
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  // mkstemps opens with O_CREAT | O_EXCL (so never through a planted link) and mode 0600.
  const int fd = ::mkstemps(buf.data(), int(ext.size()));
  if (fd < 0)
    throw Error(ErrorCode::CannotCreate,
                path + ": cannot create a temporary file beside it (" + std::strerror(errno) + ")");
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::fchmod(fd, 0666 & ~mask);  // the output gets the mode a plain create would give it
  ::close(fd);
  return std::string(buf.data());
}

namespace {
// Writes `outPath` atomically: `write` fills a new temporary file beside it and returns ""
// or what went wrong; the temporary is then renamed over the output, or removed.
void writeAtomically(const std::string& outPath,
                     const std::function<std::string(const std::string& tmp)>& write) {
  const std::string tmp = createTemporaryFor(outPath);
  ActiveTemporary active(tmp);
  std::string why = write(tmp);
  if (why.empty() && !OIIO::Filesystem::rename(tmp, outPath, why) && why.empty())
    why = "cannot rename " + tmp;
  if (!why.empty()) {
    OIIO::Filesystem::remove(tmp);
    throw Error(ErrorCode::CannotCreate, outPath + ": cannot write (" + why + ")");
  }
}
}  // namespace

bool sameFile(const std::string& a, const std::string& b) {
  struct stat sa {
  }, sb{};
  if (::stat(a.c_str(), &sa) != 0 || ::stat(b.c_str(), &sb) != 0) return false;
  return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

void checkWritable(const std::string& path) {
  std::string dir = OIIO::Filesystem::parent_path(path);
  if (dir.empty()) dir = ".";
  if (!OIIO::Filesystem::is_directory(dir))
    throw Error(ErrorCode::CannotCreate, path + ": the folder " + dir + " does not exist");
  if (::access(dir.c_str(), W_OK) != 0)
    throw Error(ErrorCode::CannotCreate, path + ": the folder " + dir + " is not writable");
  if (OIIO::Filesystem::is_directory(path))
    throw Error(ErrorCode::CannotCreate, path + ": is a folder");
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
    throw Error(ErrorCode::CannotCreate,
                path +
                    ": is not a regular file (a device, a FIFO or a socket); it is never "
                    "replaced");
}

void writeExr(const ExrFile& in, const WriteSpec& ws, const std::string& outPath) {
  checkWritable(outPath);
  struct OutPart {
    OIIO::ImageSpec spec;
    std::vector<unsigned char> pixels;
  };
  std::vector<OutPart> parts;
  auto typeOf = [](TypeDesc t) { return t == TypeDesc::HALF ? t : TypeDesc(TypeDesc::FLOAT); };
  const int plainPart = ws.replace.empty() ? 0 : ws.replace[0].part;
  for (int pi = 0; pi < int(in.parts.size()); ++pi) {
    const Part& src = in.parts[pi];
    if (!ws.passthrough && pi != plainPart) continue;
    // Columns of the output part: (source channel or new layer channel), name, format.
    struct Col {
      int srcChannel = -1;
      const std::vector<float>* rgb = nullptr;
      int rgbIndex = 0;
      std::string name;
      TypeDesc type;
    };
    std::vector<Col> cols;
    auto replaced = [&](int c, Col& col) {
      for (const Replace& r : ws.replace)
        for (int k = 0; k < int(r.channels.size()); ++k)
          if (r.part == pi && r.channels[k] == c) {
            col = {-1, r.rgb, k, src.spec.channelnames[c], typeOf(src.spec.channelformat(c))};
            return true;
          }
      return false;
    };
    if (!ws.passthrough) {
      if (!ws.replace.empty()) {
        const Replace& r = ws.replace[0];
        for (int k = 0; k < 3; ++k)
          cols.push_back({-1, r.rgb, k, std::string(1, "RGB"[k]),
                          typeOf(src.spec.channelformat(r.channels[k]))});
      }
      if (ws.alphaFrom >= 0)
        cols.push_back({ws.alphaFrom, nullptr, 0, "A", src.spec.channelformat(ws.alphaFrom)});
    } else {
      for (int c = 0; c < src.spec.nchannels; ++c) {
        Col col;
        if (!replaced(c, col))
          col = {c, nullptr, 0, src.spec.channelnames[c], src.spec.channelformat(c)};
        cols.push_back(col);
      }
    }
    for (const NewLayer& nl : ws.add) {
      if (nl.part != pi && ws.passthrough) continue;
      for (int k = 0; k < 3; ++k) {
        const std::string nm = (nl.name.empty() ? "" : nl.name + ".") + std::string(1, "RGB"[k]);
        // A channel of that name (an earlier run's component) is replaced, not doubled.
        const Col col{-1, nl.rgb, k, nm, nl.type};
        auto same =
            std::find_if(cols.begin(), cols.end(), [&](const Col& x) { return x.name == nm; });
        if (same != cols.end())
          *same = col;
        else
          cols.push_back(col);
      }
    }
    OutPart op;
    op.spec = src.spec;
    op.spec.nchannels = int(cols.size());
    op.spec.channelnames.clear();
    op.spec.channelformats.clear();
    op.spec.alpha_channel = -1;
    op.spec.z_channel = -1;
    for (const Col& k : cols) {
      op.spec.channelnames.push_back(k.name);
      op.spec.channelformats.push_back(k.type);
    }
    op.spec.format = cols.empty() ? TypeDesc::HALF : cols[0].type;
    for (const auto& kv : ws.attributes) op.spec.attribute(kv.first, kv.second);
    const std::size_t n = std::size_t(op.spec.width) * op.spec.height;
    const std::size_t outStride = op.spec.pixel_bytes(true), inStride = src.pixelBytes();
    std::vector<std::size_t> inOff(src.spec.nchannels + 1, 0);
    for (int c = 0; c < src.spec.nchannels; ++c)
      inOff[c + 1] = inOff[c] + src.spec.channelformat(c).size();
    op.pixels.resize(outStride * n);
    std::size_t off = 0;
    for (const Col& k : cols) {
      const std::size_t sz = k.type.size();
      for (std::size_t i = 0; i < n; ++i) {
        unsigned char* dst = op.pixels.data() + i * outStride + off;
        if (k.srcChannel >= 0) {
          std::memcpy(dst, src.native.data() + i * inStride + inOff[k.srcChannel], sz);
        } else {
          const float v = (*k.rgb)[3 * i + k.rgbIndex];
          if (k.type == TypeDesc::HALF) {
            Imath::half h(v);
            std::memcpy(dst, &h, 2);
          } else {
            std::memcpy(dst, &v, 4);
          }
        }
      }
      off += sz;
    }
    parts.push_back(std::move(op));
  }

  writeAtomically(outPath, [&](const std::string& tmp) -> std::string {
    auto out = OIIO::ImageOutput::create(tmp);
    if (!out) return "no EXR writer: " + OIIO::geterror();
    std::vector<OIIO::ImageSpec> specs;
    for (const auto& p : parts) specs.push_back(p.spec);
    const bool multi = specs.size() > 1;
    if (multi && !out->supports("multiimage")) return "the format has no multi-part support";
    if (!(multi ? out->open(tmp, int(specs.size()), specs.data()) : out->open(tmp, specs[0])))
      return out->geterror();
    for (std::size_t i = 0; i < parts.size(); ++i) {
      if (i > 0 && !out->open(tmp, parts[i].spec, OIIO::ImageOutput::AppendSubimage))
        return out->geterror();
      if (!out->write_image(TypeDesc::UNKNOWN, parts[i].pixels.data())) return out->geterror();
    }
    return out->close() ? "" : out->geterror();
  });
}

bool isDisplayFormat(const std::string& path) {
  std::string ext = OIIO::Filesystem::extension(path);
  for (char& c : ext) c = char(std::tolower((unsigned char)c));
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff";
}

namespace {
// The sRGB transfer function (IEC 61966-2-1) of a linear value, clipped to [0, 1].
float toSrgb(float v) {
  if (!(v > 0.0f)) return 0.0f;
  if (v >= 1.0f) return 1.0f;
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}
}  // namespace

void writeDisplay(const std::vector<float>& rgb, const std::vector<float>* alpha, int width,
                  int height, const std::string& outPath) {
  checkWritable(outPath);
  std::string ext = OIIO::Filesystem::extension(outPath);
  for (char& c : ext) c = char(std::tolower((unsigned char)c));
  const bool jpeg = ext == ".jpg" || ext == ".jpeg";
  const int nc = alpha && !jpeg ? 4 : 3;  // JPEG has no alpha
  OIIO::ImageSpec spec(width, height, nc, TypeDesc::UINT8);
  if (nc == 4) spec.alpha_channel = 3;
  spec.attribute("oiio:ColorSpace", "sRGB");
  spec.attribute("Software", "fhdenoise " + fhd::version());
  if (jpeg) spec.attribute("Compression", "jpeg:95");
  const std::size_t n = std::size_t(width) * height;
  std::vector<unsigned char> px(n * nc);
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k)
      px[i * nc + k] = (unsigned char)std::lround(255.0f * toSrgb(rgb[3 * i + k]));
    if (nc == 4) {  // alpha is linear coverage: no transfer function
      const float a = (*alpha)[i];
      px[i * nc + 3] = (unsigned char)std::lround(255.0f * (a > 0.0f ? std::min(a, 1.0f) : 0.0f));
    }
  }
  writeAtomically(outPath, [&](const std::string& tmp) -> std::string {
    auto out = OIIO::ImageOutput::create(tmp);
    if (!out) return "no writer for " + ext + ": " + OIIO::geterror();
    if (!out->open(tmp, spec) || !out->write_image(TypeDesc::UINT8, px.data()) || !out->close())
      return out->geterror();
    return "";
  });
}

}  // namespace fhd::io
