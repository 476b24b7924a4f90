// SPDX-License-Identifier: Apache-2.0
// The engine pass on the device: upload, demodulate, descriptors, filter, recombine, download.
#include <fhd/version.h>

#include <chrono>
#include <cmath>
#include <fhd/denoiser.hpp>
#include <fhd/error.hpp>
#include <sstream>

#include "cl/runtime.hpp"
#include "prepare.hpp"

namespace fhd {

std::string version() { return FHD_VERSION_STRING; }

template <>
const std::vector<std::pair<std::string, Similarity>>& enumNames() {
  static const std::vector<std::pair<std::string, Similarity>> t = {
      {"full", Similarity::Full}, {"geometry", Similarity::Geometry}};
  return t;
}
template <>
const std::vector<std::pair<std::string, DescriptorVariant>>& enumNames() {
  static const std::vector<std::pair<std::string, DescriptorVariant>> t = {
      {"mass", DescriptorVariant::Mass}, {"literal", DescriptorVariant::Literal}};
  return t;
}
template <>
const std::vector<std::pair<std::string, Weights>>& enumNames() {
  static const std::vector<std::pair<std::string, Weights>> t = {{"binary", Weights::Binary},
                                                                 {"smooth", Weights::Smooth}};
  return t;
}
template <>
const std::vector<std::pair<std::string, Outliers>>& enumNames() {
  static const std::vector<std::pair<std::string, Outliers>> t = {
      {"none", Outliers::None}, {"reject", Outliers::Reject}, {"clamp", Outliers::Clamp}};
  return t;
}
template <>
const std::vector<std::pair<std::string, OutlierBound>>& enumNames() {
  static const std::vector<std::pair<std::string, OutlierBound>> t = {
      {"auto", OutlierBound::Auto},
      {"interval", OutlierBound::Interval},
      {"loo", OutlierBound::LeaveOneOut},
      {"near", OutlierBound::Near}};
  return t;
}
template <>
const std::vector<std::pair<std::string, ColorFilter>>& enumNames() {
  static const std::vector<std::pair<std::string, ColorFilter>> t = {
      {"descriptor", ColorFilter::Descriptor},
      {"none", ColorFilter::None},
      {"pixel", ColorFilter::Pixel}};
  return t;
}
template <>
const std::vector<std::pair<std::string, DescriptorSource>>& enumNames() {
  static const std::vector<std::pair<std::string, DescriptorSource>> t = {
      {"component", DescriptorSource::PerComponent}, {"shared", DescriptorSource::Shared}};
  return t;
}
template <>
const std::vector<std::pair<std::string, Vertex>>& enumNames() {
  static const std::vector<std::pair<std::string, Vertex>> t = {
      {"auto", Vertex::Auto}, {"position", Vertex::Position}, {"depth", Vertex::Depth}};
  return t;
}

template <>
const std::vector<std::pair<std::string, Indirect>>& enumNames() {
  static const std::vector<std::pair<std::string, Indirect>> t = {{"auto", Indirect::Auto},
                                                                  {"coarse", Indirect::Coarse},
                                                                  {"fine", Indirect::Fine},
                                                                  {"summed", Indirect::Summed}};
  return t;
}

template <>
const std::vector<std::pair<std::string, Escaped>>& enumNames() {
  static const std::vector<std::pair<std::string, Escaped>> t = {
      {"split", Escaped::Split},
      {"split-giving", Escaped::SplitGiving},
      {"ignore", Escaped::Ignore}};
  return t;
}

template <>
const std::vector<std::pair<std::string, KernelSet>>& enumNames() {
  static const std::vector<std::pair<std::string, KernelSet>> t = {{"auto", KernelSet::Auto},
                                                                   {"fast", KernelSet::Fast},
                                                                   {"tiled", KernelSet::Tiled},
                                                                   {"naive", KernelSet::Naive}};
  return t;
}

std::string Params::describe() const {
  std::ostringstream s;
  s << "radius=" << radius << " kappa=" << kappa << " eps_rel=" << epsRel << " eps_abs=" << epsAbs
    << " tau_d=" << tauD << " tau_n=" << tauN << " tau_h=" << tauH << " cover_ratio=" << coverRatio
    << " dark_run=" << darkRun << " restore_sigma=" << restoreSigma
    << " restore_margin=" << restoreMargin << " restore_glossy=" << restoreGlossy
    << " seen_albedo=" << seenAlbedo << " seen_loose=" << seenLoose << " seen_guide=" << seenGuide
    << " tau_x=" << tauX << " tau_p=" << tauP << " kind_stats=" << kindStats << " k_out=" << kOut
    << " k_out_escaped=" << kOutEscaped << " similarity=" << nameOf(similarity)
    << " descriptor=" << nameOf(descriptor) << " weights=" << nameOf(weights)
    << " outliers=" << nameOf(outliers) << " outlier_bound=" << nameOf(outlierBound)
    << " color_filter=" << nameOf(colorFilter) << " descriptor_source=" << nameOf(descriptorSource)
    << " vertex=" << nameOf(vertex) << " escaped=" << nameOf(escaped)
    << " coarse_scale=" << coarseScale << " indirect=" << nameOf(indirect) << " starved=" << starved
    << " coarse_direct=" << coarseDirect << " leave_out_direct=" << leaveOutDirect
    << " glossy_share=" << glossyShare << " refine_radius=" << refineRadius
    << " refine_indirect_radius=" << refineIndirectRadius << " orient_sigma=" << orientSigma
    << " orient_across=" << orientAcross;
  if (samples > 0) s << " spp=" << samples;
  if (colorFilter == ColorFilter::Pixel)
    s << " pixel_sigma=" << pixelSigma << " emission_sigma=" << emissionSigma
      << " emission_sigma_light=" << emissionSigmaLight << " emission_edge=" << emissionEdge
      << " lone_light_sigma=" << loneLightSigma << " emission_unlit=" << emissionUnlit
      << " edge_sigma=" << edgeSigma << " edge_sigma_indirect=" << edgeSigmaIndirect;
  if (fovDegrees > 0) s << " fov=" << fovDegrees;
  if (scheduleScale != 1.0f)
    s << " schedule_scale=" << scheduleScale << (scheduleGeometry ? "" : " (tau_d only)");
  return s.str();
}

void validateParams(const Params& p) {
  auto bad = [](const std::string& what) { throw Error(ErrorCode::InvalidArgument, what); };
  if (p.radius < 0 || p.radius > 64) bad("Params::radius must be in 0..64");
  auto nonneg = [&](float v, const char* name) {
    if (!(v >= 0.0f) || !std::isfinite(v)) bad(std::string(name) + " must be finite and >= 0");
  };
  nonneg(p.kappa, "Params::kappa");
  nonneg(p.epsRel, "Params::epsRel");
  nonneg(p.epsAbs, "Params::epsAbs");
  nonneg(p.tauD, "Params::tauD");
  nonneg(p.tauN, "Params::tauN");
  nonneg(p.tauH, "Params::tauH");
  nonneg(p.coverRatio, "Params::coverRatio");
  if (p.darkRun < 0 || p.darkRun > 2) bad("Params::darkRun must be in 0..2");
  if (p.kindStats < 0 || p.kindStats > 1) bad("Params::kindStats must be 0 or 1");
  nonneg(p.restoreSigma, "Params::restoreSigma");
  if (!std::isfinite(p.restoreMargin)) bad("Params::restoreMargin must be finite");
  if (!std::isfinite(p.restoreGlossy)) bad("Params::restoreGlossy must be finite");
  if (!std::isfinite(p.glossyShare)) bad("Params::glossyShare must be finite");
  nonneg(p.seenAlbedo, "Params::seenAlbedo");
  nonneg(p.seenLoose, "Params::seenLoose");
  nonneg(p.seenGuide, "Params::seenGuide");
  nonneg(p.tauX, "Params::tauX");
  nonneg(p.tauP, "Params::tauP");
  nonneg(p.kOut, "Params::kOut");
  if (!std::isfinite(p.kOutEscaped)) bad("Params::kOutEscaped must be finite (negative: off)");
  nonneg(p.fovDegrees, "Params::fovDegrees");
  if (p.fovDegrees >= 180.0f) bad("Params::fovDegrees must be below 180 degrees");
  if (p.tileRows < 0) bad("Params::tileRows must be >= 0");
  if (p.coarseScale < 1 || p.coarseScale > 16) bad("Params::coarseScale must be in 1..16");
  if (p.samples < 0 || p.samples > (1 << 24)) bad("Params::samples must be in 0..16777216");
  if (!(p.starved >= 0.0f) || !std::isfinite(p.starved))
    bad("Params::starved must be finite and >= 0");
  if (p.coarseDirect < 0 || p.coarseDirect > 1) bad("Params::coarseDirect must be 0 or 1");
  if (p.leaveOutDirect < 1 || p.leaveOutDirect > 2) bad("Params::leaveOutDirect must be 1 or 2");
  if (p.refineRadius < 0 || p.refineRadius > 16) bad("Params::refineRadius must be in 0..16");
  if (!(p.orientSigma >= 0.0f) || !std::isfinite(p.orientSigma))
    bad("Params::orientSigma must be finite and >= 0");
  if (!(p.orientAcross > 0.0f) || !std::isfinite(p.orientAcross))
    bad("Params::orientAcross must be finite and > 0");
  if (p.refineIndirectRadius < 0 || p.refineIndirectRadius > 16)
    bad("Params::refineIndirectRadius must be in 0..16");
  if (!(p.pixelSigma > 0.0f) || !std::isfinite(p.pixelSigma))
    bad("Params::pixelSigma must be finite and > 0");
  if (!(p.emissionSigma >= 0.0f) || !std::isfinite(p.emissionSigma))
    bad("Params::emissionSigma must be finite and >= 0");
  nonneg(p.edgeSigma, "Params::edgeSigma");
  nonneg(p.edgeSigmaIndirect, "Params::edgeSigmaIndirect");
  if (!(p.emissionSigmaLight >= 0.0f) || !std::isfinite(p.emissionSigmaLight))
    bad("Params::emissionSigmaLight must be finite and >= 0");
  if (p.emissionEdge < 0 || p.emissionEdge > 2) bad("Params::emissionEdge must be in 0..2");
  if (!(p.loneLightSigma >= 0.0f) || !std::isfinite(p.loneLightSigma))
    bad("Params::loneLightSigma must be finite and >= 0");
  if (!(p.emissionUnlit >= 0.0f && p.emissionUnlit <= 1.0f))
    bad("Params::emissionUnlit must be in 0..1");
  if (!(p.scheduleScale > 0.0f) || !std::isfinite(p.scheduleScale))
    bad("the schedule scale must be > 0");
}

namespace {
using detail::F4;

// Rounds n up to a multiple of m: PoCL has no non-uniform work-groups.
std::size_t roundUp(std::size_t n, std::size_t m) { return (n + m - 1) / m * m; }

// A kernel of program p with its arguments, in order.
template <class... A>
cl::Kernel kernel(const cl::Program& p, const char* name, const A&... args) {
  cl::Kernel k(p, name);
  cl_uint i = 0;
  (k.setArg(i++, args), ...);
  return k;
}
constexpr std::size_t kGroup = 64;   // row-shaped work-groups, one fixed size
constexpr std::size_t kGroup8 = 16;  // fast kernels: 16 work-items of 8 pixels each
constexpr int kFastMaxRadius = 24;   // fast kernels: the largest window their tap masks fit
constexpr std::size_t kTile = 16;    // tiled kernels: work-groups of 16 x 16 pixels

// Local memory of the tiled filter: 7 floats of guides per pixel of the tile and its apron.
std::uint64_t tiledLocalBytes(int radius) {
  const std::uint64_t span = kTile + 2 * std::uint64_t(radius);
  return 7 * sizeof(float) * span * span;
}

// The padded structure-of-arrays layout of the fast kernels (kernels/fast.cl).
struct Layout {
  int W = 0, H = 0, M = 0, PW = 0, PH = 0;
  std::size_t PN = 0;
  Layout(int w, int h, int radius) : W(w), H(h), M(std::max(radius, 2)) {
    // 8 floats of slack: the zero-window test of filter8 reads whole float8s past x + M.
    PW = int(roundUp(roundUp(std::size_t(W), 8) + 2 * M + 8, 8));
    PH = H + 2 * M;
    PN = std::size_t(PW) * PH;
  }
};

// The fast kernels' slots per descriptor plane in D (kernels/fast.cl DESC_SLOTS).
constexpr std::size_t kDescSlots = 12;

// Device bytes of the fast pass on a W x h band: float4 planes in and out, and the padded
// arrays (8 geometry, 2 for the second pass's tap bits, 3 per plane, and per descriptor
// plane its luminance and kDescSlots).
std::uint64_t fastBytes(int W, int h, int radius, std::size_t np, std::size_t nd) {
  const Layout L(W, h, radius);
  return std::uint64_t(16) * (5 + 2 * np) * W * h +
         std::uint64_t(4) * (10 + 3 * np + (1 + kDescSlots) * nd) * L.PN;
}

// The padded arrays' margin radius: the first pass's, or the second pass's where that is
// wider (--radius 1 or 2 beside --refine-radius 3), so that no tap of either reads outside.
int padRadius(const Params& P, const detail::Prepared& prep) {
  return detail::refinePass(P, prep) ? std::max(P.radius, detail::refineParams(P, prep).radius)
                                     : P.radius;
}

}  // namespace

struct Denoiser::Impl {
  cl_detail::Runtime rt;
  Params params;
  bool committed = false;
  // Host planes of the last whole-frame pass, prepared and downloaded, for the next one.
  detail::Prepared scratch;
  std::vector<F4> filt, resid, out;
  ProgressFn progress;
  explicit Impl(const DeviceInfo& d) : rt(d) {}
  Impl(cl_context c, cl_command_queue q) : rt(c, q) {}

  // Reports progress; a callback that says stop cancels once the queued commands are done
  // (the host memory they read stays alive until then).
  void report(double fraction) {
    if (!progress || progress(fraction)) return;
    rt.queue().finish();
    throw Error(ErrorCode::Cancelled, "cancelled by the progress callback");
  }

  // Device buffers, kept from one execute() to the next while the shape is the same (a
  // frame sequence allocates once). The fast set uses the last four as well.
  struct Buffers {
    std::size_t n = 0, np = 0, nd = 0, rows = 0, pn = 0;
    cl::Buffer beauty, planes, geo0, geo1, res, out, filt, intv, desc, nearb, rowSums, tol;
    cl::Buffer G, V, L, D, T;  // T: the taps' geometric tests for the second pass (maskRadius)
    // The oriented estimate's directions and weights (detail::orientation) and its result.
    cl::Buffer O, A;
    std::size_t on = 0;
    std::uint64_t bytes = 0;
  };
  // One set for the full-resolution pass, one for the coarse level's.
  Buffers bufs[2];
  // The coarse level's own: the coarse pass's result, which coarse_merge reads, and the
  // grid's guides.
  struct CoarseBuffers {
    std::size_t m = 0, np = 0;  // coarse pixels, planes
    cl::Buffer cplanes, dgeo0, dgeo1;
  } coarse;
  Buffers* cur = &bufs[0];

  cl::Buffer make(std::size_t bytes) {
    cur->bytes += bytes;
    return cl::Buffer(rt.context(), CL_MEM_READ_WRITE, std::max<std::size_t>(bytes, 16));
  }

  Buffers& naiveBuffers(std::size_t n, std::size_t np, std::size_t nd, std::size_t rows,
                        std::size_t tolFloats) {
    Buffers& buf = *cur;
    if (buf.n == n && buf.np == np && buf.nd == nd && buf.rows == rows && buf.pn == 0) return buf;
    const std::size_t f4 = sizeof(detail::F4);
    buf = Buffers{};
    buf.beauty = make(n * f4), buf.planes = make(n * np * f4);
    buf.geo0 = make(n * f4), buf.geo1 = make(n * f4);
    buf.res = make(n * f4), buf.out = make(n * f4), buf.filt = make(n * np * f4);
    buf.intv = make(n * nd * f4), buf.desc = make(n * nd * 2 * f4);
    buf.nearb = make(n * nd * sizeof(float));
    buf.rowSums = make(rows * 2 * sizeof(float));
    buf.tol = make(tolFloats * sizeof(float));
    buf.n = n, buf.np = np, buf.nd = nd, buf.rows = rows;
    return buf;
  }

  Buffers& fastBuffers(std::size_t n, std::size_t np, std::size_t nd, std::size_t pn,
                       std::size_t tolFloats) {
    Buffers& buf = *cur;
    if (buf.n == n && buf.np == np && buf.nd == nd && buf.pn == pn) return buf;
    const std::size_t f4 = sizeof(detail::F4), f = sizeof(float);
    buf = Buffers{};
    buf.beauty = make(n * f4), buf.planes = make(n * np * f4);
    buf.geo0 = make(n * f4), buf.geo1 = make(n * f4);
    // filt: 8 pixels of slack, read past the last row by fast.cl edge_blend8.
    buf.res = make(n * f4), buf.out = make(n * f4), buf.filt = make((n * np + 8) * f4);
    buf.tol = make(tolFloats * f);
    buf.G = make(8 * pn * f), buf.V = make(3 * np * pn * f), buf.L = make(nd * pn * f);
    buf.D = make(kDescSlots * nd * pn * f);
    buf.T = make(2 * pn * sizeof(cl_uint));  // written only where maskRadius is not 0
    // The descriptor margin is never read through an accepted tap (the geometry margin
    // rejects it), but it is read: keep it defined.
    rt.queue().enqueueFillBuffer(buf.D, 0.0f, 0, kDescSlots * nd * pn * f);
    buf.n = n, buf.np = np, buf.nd = nd, buf.pn = pn;
    return buf;
  }

  using Events = std::vector<std::pair<std::string, cl::Event>>;
  void upload(const detail::Prepared& prep, const std::string& defs, const std::vector<float>& tol,
              Buffers& B, Events& events);
  // `refine`: the second pass over the diffuse light, run after the coarse merge.
  // `fast`: the fast kernels ran, whose pixel filter (fast.cl pixel8) has run already and
  // whose edge blend is fast.cl's; else stages.cl's run here.
  void download(const detail::Prepared& prep, const Params& P, const std::string& defs, Buffers& B,
                std::vector<F4>& filt, std::vector<F4>& resid, std::vector<F4>& out, Events& events,
                const std::function<void()>& refine, bool fast);
  // `means`: the whole frame's plane means when `prep` is a band (else measured on the device);
  // `means2`: the whole frame's plane means for the second pass (detail::refineMeans).
  void runNaive(const detail::Prepared& prep, const Params& P, const std::string& defs, bool tiled,
                const std::vector<float>* means, const std::vector<float>& means2,
                std::vector<F4>& filt, std::vector<F4>& resid, std::vector<F4>& out,
                Events& events);
  void runFast(const detail::Prepared& prep, const Params& P, const std::string& defs,
               const std::vector<float>& means, const std::vector<float>& means2,
               std::vector<F4>& filt, std::vector<F4>& resid, std::vector<F4>& out, Events& events);
  void coarseLevel(detail::Prepared& prep, KernelSet set, Events& events,
                   std::map<std::string, double>& host);
  // Device memory a pass may use: --device-memory, else 3/4 of the device, at most 4 GiB.
  std::uint64_t memoryBudget() const {
    const std::uint64_t mb = 1024 * 1024;
    return params.deviceMemoryMB > 0
               ? params.deviceMemoryMB * mb
               : std::min<std::uint64_t>(rt.info().globalMemory / 4 * 3, 4096 * mb);
  }
};

Denoiser::Denoiser(const DeviceInfo& device) : impl_(std::make_unique<Impl>(device)) {}
Denoiser::Denoiser(cl_context context, cl_command_queue queue)
    : impl_(std::make_unique<Impl>(context, queue)) {}
void Denoiser::setProgress(ProgressFn progress) { impl_->progress = std::move(progress); }
Denoiser::~Denoiser() = default;
void Denoiser::setParams(const Params& params) {
  impl_->params = params;
  impl_->committed = false;
}
const Params& Denoiser::params() const { return impl_->params; }
const DeviceInfo& Denoiser::device() const { return impl_->rt.info(); }

void Denoiser::commit() {
  validateParams(impl_->params);
  // Build the stage-independent kernels now; the filter's, whose defines depend on the
  // stack's planes, are built on the first execute() and cached for the rest of the process.
  impl_->rt.program("combine.cl", "");
  impl_->committed = true;
}

KernelSet chooseKernels(const Params& P, const DeviceInfo& device) {
  // The fast kernels keep a mask per tap in private memory: 86 KB at radius 24, beyond
  // which the stack of a CPU work-item runs out.
  if (P.kernels == KernelSet::Fast && P.radius > kFastMaxRadius)
    throw Error(ErrorCode::InvalidArgument, "Params::kernels fast takes Params::radius up to " +
                                                std::to_string(kFastMaxRadius) +
                                                "; Params::kernels naive (or auto) takes any");
  const bool tiledFits = tiledLocalBytes(P.radius) <= device.localMemory;
  if (P.kernels == KernelSet::Tiled && !tiledFits)
    throw Error(ErrorCode::InvalidArgument,
                "Params::kernels tiled at Params::radius " + std::to_string(P.radius) + " needs " +
                    std::to_string(tiledLocalBytes(P.radius)) + " bytes of local memory; " +
                    device.name + " has " + std::to_string(device.localMemory));
  if (P.kernels != KernelSet::Auto) return P.kernels;
  if (device.gpu) return tiledFits ? KernelSet::Tiled : KernelSet::Naive;
  return P.radius > kFastMaxRadius ? KernelSet::Naive : KernelSet::Fast;
}

namespace {
cl::Event* stageEvent(std::vector<std::pair<std::string, cl::Event>>& events, const char* stage) {
  events.emplace_back(stage, cl::Event());
  return &events.back().second;
}
}  // namespace

// Both kernel sets: the inputs and tolerances up, then demodulation and the residual.
void Denoiser::Impl::upload(const detail::Prepared& prep, const std::string& defs,
                            const std::vector<float>& tol, Buffers& B, Events& events) {
  auto& q = rt.queue();
  const cl::Program pc = rt.program("combine.cl", defs);
  auto ev = [&](const char* stage) { return stageEvent(events, stage); };
  const std::size_t n = std::size_t(prep.width) * prep.height, f4 = sizeof(F4);
  const std::size_t np = prep.plan.entries.size();
  q.enqueueWriteBuffer(B.beauty, CL_FALSE, 0, n * f4, prep.beauty.data(), nullptr, ev("upload"));
  q.enqueueWriteBuffer(B.planes, CL_FALSE, 0, n * np * f4, prep.planes.data(), nullptr,
                       ev("upload"));
  q.enqueueWriteBuffer(B.geo0, CL_FALSE, 0, n * f4, prep.geo0.data(), nullptr, ev("upload"));
  q.enqueueWriteBuffer(B.geo1, CL_FALSE, 0, n * f4, prep.geo1.data(), nullptr, ev("upload"));
  q.enqueueWriteBuffer(B.tol, CL_FALSE, 0, tol.size() * sizeof(float), tol.data(), nullptr,
                       ev("upload"));
  if (!prep.orient.empty()) {  // the oriented estimate's (filter reads O, writes A)
    if (B.on != n) {
      // 8 pixels of slack: fast.cl filter8 reads 8 at a time.
      B.O = cl::Buffer(rt.context(), CL_MEM_READ_WRITE, (n + 8) * f4);
      B.A = cl::Buffer(rt.context(), CL_MEM_READ_WRITE, (n + 8) * f4);
      B.bytes += 2 * (n + 8) * f4, B.on = n;
    }
    q.enqueueWriteBuffer(B.O, CL_FALSE, 0, n * f4, prep.orient.data(), nullptr, ev("upload"));
  }
  const cl::NDRange g1(roundUp(n, kGroup)), l1(kGroup);
  if (prep.plan.demodulateBeauty) {
    cl::Kernel k = kernel(pc, "demodulate", B.planes, cl_int(n));
    q.enqueueNDRangeKernel(k, cl::NullRange, g1, l1, nullptr, ev("demodulate"));
  }
  cl::Kernel k = kernel(pc, "residual", B.beauty, B.planes, B.res, cl_int(n));
  q.enqueueNDRangeKernel(k, cl::NullRange, g1, l1, nullptr, ev("demodulate"));
}

// Every kernel set: the pixel filter and the coarse level into the filtered planes, their
// recombination, and the results down.
void Denoiser::Impl::download(const detail::Prepared& prep, const Params& P,
                              const std::string& defs, Buffers& B, std::vector<F4>& filt,
                              std::vector<F4>& resid, std::vector<F4>& out, Events& events,
                              const std::function<void()>& refine, bool fast) {
  auto& q = rt.queue();
  auto ev = [&](const char* stage) { return stageEvent(events, stage); };
  const std::size_t n = std::size_t(prep.width) * prep.height, f4 = sizeof(F4);
  const cl::Program pc = rt.program("combine.cl", defs);
  const std::size_t np = prep.plan.entries.size();
  // The merge and the edge blend: in the fast kernels 8 pixels of a row per work-item (the
  // program fast.cl), else one (stages.cl).
  const char* stagesFile = fast ? "fast.cl" : "stages.cl";
  const std::size_t items = fast ? (std::size_t(prep.width) + 7) / 8 : std::size_t(prep.width);
  const std::size_t group = fast ? kGroup8 : kGroup;
  if (detail::pixelFilter(P) && !fast) {
    // The colour planes, copied through by the filter, from their unfiltered values.
    const cl::Program ps = rt.program("stages.cl", defs);
    cl::Kernel kp = kernel(ps, "pixel_filter", B.planes, B.geo0, B.geo1, B.filt, cl_int(prep.width),
                           cl_int(prep.height), B.tol);
    q.enqueueNDRangeKernel(kp, cl::NullRange,
                           cl::NDRange(roundUp(std::size_t(prep.width), kGroup), prep.height),
                           cl::NDRange(kGroup, 1), nullptr, ev("pixel filter"));
  }
  if (prep.coarse) {  // the coarse level's result (on the device since coarseLevel), merged
    const detail::Coarse& co = *prep.coarse;
    const CoarseBuffers& C = coarse;
    const cl::Program ps = rt.program(stagesFile, defs);
    cl::Kernel km =
        kernel(ps, fast ? "merge8" : "coarse_merge", B.filt, C.cplanes, C.dgeo0, C.dgeo1, B.geo0,
               B.geo1, cl_int(prep.width), cl_int(prep.height), cl_int(prep.rowOffset),
               cl_int(co.width), cl_int(co.height), cl_int(co.factor), B.tol);
    q.enqueueNDRangeKernel(km, cl::NullRange,
                           cl::NDRange(roundUp(items, group), std::size_t(prep.height)),
                           cl::NDRange(group, 1), nullptr, ev("merge"));
  }
  if (refine) refine();
  if (const int oc = detail::orientPlane(P, prep); oc >= 0) {  // after the second pass
    cl::Kernel kb = kernel(pc, "orient_blend", B.filt, B.A, cl_int(oc), cl_int(n));
    q.enqueueNDRangeKernel(kb, cl::NullRange, cl::NDRange(roundUp(n, kGroup)), cl::NDRange(kGroup),
                           nullptr, ev("orient"));
  }
  // The edge blend, last, from the filtered planes into the input planes' buffer (they are
  // not read again), which then holds the result.
  const bool blend = detail::edgeBlend(P, prep);
  const cl::Buffer& result = blend ? B.planes : B.filt;
  if (blend) {
    const cl::Program ps = rt.program(stagesFile, defs);
    cl::Kernel ke = kernel(ps, fast ? "edge_blend8" : "edge_blend", B.filt, B.planes,
                           cl_int(prep.width), cl_int(prep.height), B.tol);
    q.enqueueNDRangeKernel(ke, cl::NullRange,
                           cl::NDRange(roundUp(items, group), std::size_t(prep.height), np),
                           cl::NDRange(group, 1, 1), nullptr, ev("edge blend"));
  }
  cl::Kernel k = kernel(pc, "combine", result, B.res, B.out, cl_int(n));
  q.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(roundUp(n, kGroup)), cl::NDRange(kGroup),
                         nullptr, ev("combine"));
  filt.resize(n * np), resid.resize(n), out.resize(n);
  q.enqueueReadBuffer(result, CL_FALSE, 0, n * np * f4, filt.data(), nullptr, ev("download"));
  q.enqueueReadBuffer(B.res, CL_FALSE, 0, n * f4, resid.data(), nullptr, ev("download"));
  q.enqueueReadBuffer(B.out, CL_FALSE, 0, n * f4, out.data(), nullptr, ev("download"));
  q.finish();
}

// The first correct kernels: float4 planes, one work-item per pixel. With `tiled`, the
// filter is tiled.cl's (the guides of each 16 x 16 tile in local memory), on the same data.
void Denoiser::Impl::runNaive(const detail::Prepared& prep, const Params& P,
                              const std::string& defs, bool tiled, const std::vector<float>* means,
                              const std::vector<float>& means2, std::vector<F4>& filt,
                              std::vector<F4>& resid, std::vector<F4>& out, Events& events) {
  const int W = prep.width, H = prep.height;
  const std::size_t n = std::size_t(W) * H;
  const std::size_t np = prep.plan.entries.size();
  const bool shared = P.descriptorSource == DescriptorSource::Shared;
  const bool photometric = P.similarity == Similarity::Full && P.radius > 0;
  const bool refine = detail::refinePass(P, prep);
  const std::size_t nd = shared ? 1 : np;  // the first pass's descriptor planes
  // The descriptor buffers: per plane when a second pass may describe its planes.
  const std::size_t ndBuf = refine ? np : nd;
  auto& q = rt.queue();
  cl::Program pd = rt.program("descriptor.cl", defs);
  cl::Program pf = rt.program(tiled ? "tiled.cl" : "filter.cl", defs);
  const std::size_t f4 = sizeof(F4);
  const std::vector<float> tol = detail::toleranceBlock(P, prep);
  auto& B = naiveBuffers(n, np, ndBuf, nd * H, tol.size());
  auto ev = [&](const char* stage) { return stageEvent(events, stage); };
  upload(prep, defs, tol, B, events);
  const cl::NDRange g2(roundUp(W, kGroup), H), l2(kGroup, 1);
  if (photometric) {
    // Frame-mean luminance of every described plane, for eps_abs: one launch, one read.
    const cl::Buffer& src = shared ? B.beauty : B.planes;
    std::vector<float> sums;
    if (!means) {
      cl::Kernel rows = kernel(pd, "row_sums", src, B.rowSums, cl_int(W), cl_int(H));
      q.enqueueNDRangeKernel(rows, cl::NullRange, cl::NDRange(roundUp(H, kGroup), nd),
                             cl::NDRange(kGroup, 1), nullptr, ev("descriptor"));
      sums.resize(nd * H * 2);
      q.enqueueReadBuffer(B.rowSums, CL_TRUE, 0, sums.size() * sizeof(float), sums.data(), nullptr,
                          ev("descriptor"));
    }
    for (std::size_t c = 0; c < nd; ++c) {
      double s = 0, cnt = 0;
      if (!means)
        for (int y = 0; y < H; ++y) s += sums[2 * (c * H + y)], cnt += sums[2 * (c * H + y) + 1];
      const float frameMean = means ? (*means)[c] : cnt > 0 ? float(s / cnt) : 0.0f;
      const float epsAbs = std::max(P.epsAbs * frameMean, 1e-8f);
      cl::Kernel kd =
          kernel(pd, "descriptor", src, cl_int(c * n), B.intv, B.desc, B.nearb, cl_int(c * n),
                 cl_int(W), cl_int(H), cl_float(epsAbs), B.tol, B.geo0,
                 cl_int(detail::kindStats(P, prep, c)), cl_int(detail::leaveOut(P, prep, c) == 2));
      q.enqueueNDRangeKernel(kd, cl::NullRange, g2, l2, nullptr, ev("descriptor"));
    }
  }
  // The filter of either pass: planes, descriptors and guides into the filtered planes.
  auto filter = [&](const cl::Program& program, const char* stage) {
    cl::Kernel k = kernel(program, tiled ? "filter_tiled" : "filter", B.planes, B.intv, B.desc,
                          B.nearb, B.geo0, B.geo1, B.filt, cl_int(W), cl_int(H), B.tol);
    if (&program == &pf && detail::orientPlane(P, prep) >= 0) k.setArg(10, B.O), k.setArg(11, B.A);
    if (tiled)
      q.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(roundUp(W, kTile), roundUp(H, kTile)),
                             cl::NDRange(kTile, kTile), nullptr, ev(stage));
    else
      q.enqueueNDRangeKernel(k, cl::NullRange, g2, l2, nullptr, ev(stage));
  };
  if (P.radius > 0) {
    filter(pf, "filter");
  } else {
    q.enqueueCopyBuffer(B.planes, B.filt, 0, 0, n * np * f4, nullptr, ev("filter"));
  }
  // The second pass: the first pass's result becomes the planes it filters (the input
  // planes are not read again), described and filtered by the level-2 programs.
  auto second = [&] {
    const Params P2 = detail::refineParams(P, prep);
    const detail::Prepared s2 = detail::shapeOf(prep, 2);
    const std::string defs2 = detail::kernelDefines(P2, s2);
    cl::Program pd2 = rt.program("descriptor.cl", defs2);
    cl::Program pf2 = rt.program(tiled ? "tiled.cl" : "filter.cl", defs2);
    q.enqueueCopyBuffer(B.filt, B.planes, 0, 0, n * np * f4, nullptr, ev("second pass"));
    for (std::size_t c = 0; c < np && P2.similarity == Similarity::Full; ++c) {
      if (!detail::planeActive(P2, s2, c)) continue;
      const float epsAbs = std::max(P2.epsAbs * means2[c], 1e-8f);
      cl::Kernel kd =
          kernel(pd2, "descriptor", B.planes, cl_int(c * n), B.intv, B.desc, B.nearb, cl_int(c * n),
                 cl_int(W), cl_int(H), cl_float(epsAbs), B.tol, B.geo0,
                 cl_int(detail::kindStats(P2, s2, c)), cl_int(detail::leaveOut(P2, s2, c) == 2));
      q.enqueueNDRangeKernel(kd, cl::NullRange, g2, l2, nullptr, ev("second pass"));
    }
    filter(pf2, "second pass");
  };
  download(prep, P, defs, B, filt, resid, out, events,
           refine ? std::function<void()>(second) : std::function<void()>(), false);
}

// The optimised kernels (kernels/fast.cl) on one band; `means` are the whole frame's.
void Denoiser::Impl::runFast(const detail::Prepared& prep, const Params& P, const std::string& defs,
                             const std::vector<float>& means, const std::vector<float>& means2,
                             std::vector<F4>& filt, std::vector<F4>& resid, std::vector<F4>& out,
                             Events& events) {
  const int W = prep.width, H = prep.height;
  const std::size_t n = std::size_t(W) * H;
  const std::size_t np = prep.plan.entries.size();
  const bool shared = P.descriptorSource == DescriptorSource::Shared;
  const bool photometric = P.similarity == Similarity::Full && P.radius > 0;
  // Descriptor slots: only the planes whose descriptors the filter reads.
  const std::vector<int> slot = detail::descriptorSlots(P, prep);
  std::size_t nd = 0;
  for (int s : slot) nd = std::max<std::size_t>(nd, std::size_t(s + 1));
  const bool refine = detail::refinePass(P, prep);
  const Params P2 = detail::refineParams(P, prep);
  const detail::Prepared s2 = detail::shapeOf(prep, 2);
  const std::vector<int> slot2 = detail::descriptorSlots(P2, s2);
  if (refine)
    for (int s : slot2) nd = std::max<std::size_t>(nd, std::size_t(s + 1));
  const Layout L(W, H, padRadius(P, prep));
  auto& q = rt.queue();
  cl::Program pk = rt.program("fast.cl", defs);
  const std::size_t f4 = sizeof(F4);
  const std::vector<float> tol = detail::toleranceBlock(P, prep);
  auto& B = fastBuffers(n, np, nd, L.PN, tol.size());
  auto ev = [&](const char* stage) { return stageEvent(events, stage); };
  upload(prep, defs, tol, B, events);
  const cl::NDRange g8(roundUp((std::size_t(W) + 7) / 8, kGroup8), H), l8(kGroup8, 1);
  if (P.radius > 0) {
    cl::Kernel k =
        kernel(pk, "pack8", B.planes, B.beauty, B.geo0, B.geo1, B.G, B.V, B.L, cl_int(L.W),
               cl_int(L.H), cl_int(L.M), cl_int(L.PW), cl_int(L.PH), cl_ulong(L.PN));
    q.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(roundUp(L.PW / 8, kGroup8), L.PH),
                           cl::NDRange(kGroup8, 1), nullptr, ev("pack"));
  }
  if (photometric) {
    for (std::size_t k = 0; k < nd; ++k) {
      // means[] is per plane (or the beauty's alone when shared); slot k's first plane.
      std::size_t c = 0;
      while (!shared && slot[c] != int(k)) ++c;
      cl::Kernel kd =
          kernel(pk, "descriptor8", B.L, B.D, cl_int(k), cl_int(L.W), cl_int(L.H), cl_int(L.M),
                 cl_int(L.PW), cl_ulong(L.PN), cl_float(std::max(P.epsAbs * means[c], 1e-8f)),
                 B.tol, B.G, cl_int(detail::kindStats(P, prep, c)),
                 cl_int(!shared && detail::leaveOut(P, prep, c) == 2));
      q.enqueueNDRangeKernel(kd, cl::NullRange, g8, l8, nullptr, ev("descriptor"));
    }
  }
  if (P.radius > 0) {
    cl::Kernel k = kernel(pk, "filter8", B.G, B.V, B.D, B.filt, B.T, cl_int(L.W), cl_int(L.H),
                          cl_int(L.M), cl_int(L.PW), cl_ulong(L.PN), B.tol);
    if (detail::orientPlane(P, prep) >= 0) k.setArg(11, B.O), k.setArg(12, B.A);
    q.enqueueNDRangeKernel(k, cl::NullRange, g8, l8, nullptr, ev("filter"));
    if (detail::pixelFilter(P) && prep.level == 0) {  // the planes filter8 leaves alone
      cl::Kernel kx = kernel(pk, "pixel8", B.G, B.V, B.filt, B.T, cl_int(L.W), cl_int(L.H),
                             cl_int(L.M), cl_int(L.PW), cl_ulong(L.PN), B.tol);
      q.enqueueNDRangeKernel(kx, cl::NullRange, g8, l8, nullptr, ev("pixel filter"));
    }
  } else {
    q.enqueueCopyBuffer(B.planes, B.filt, 0, 0, n * np * f4, nullptr, ev("filter"));
  }
  // The second pass: the first pass's result packed into the same padded arrays (their
  // margin covers both passes' radii, padRadius), described and filtered by the level-2
  // programs back into the result.
  auto second = [&] {
    cl::Program pk2 = rt.program("fast.cl", detail::secondDefines(P, prep));
    cl::Kernel kp =
        kernel(pk2, "pack8", B.filt, B.beauty, B.geo0, B.geo1, B.G, B.V, B.L, cl_int(L.W),
               cl_int(L.H), cl_int(L.M), cl_int(L.PW), cl_int(L.PH), cl_ulong(L.PN));
    q.enqueueNDRangeKernel(kp, cl::NullRange, cl::NDRange(roundUp(L.PW / 8, kGroup8), L.PH),
                           cl::NDRange(kGroup8, 1), nullptr, ev("second pass"));
    for (std::size_t c = 0; c < np; ++c) {
      if (slot2[c] < 0) continue;
      cl::Kernel kd = kernel(
          pk2, "descriptor8", B.L, B.D, cl_int(slot2[c]), cl_int(L.W), cl_int(L.H), cl_int(L.M),
          cl_int(L.PW), cl_ulong(L.PN), cl_float(std::max(P2.epsAbs * means2[c], 1e-8f)), B.tol,
          B.G, cl_int(detail::kindStats(P2, s2, c)), cl_int(detail::leaveOut(P2, s2, c) == 2));
      q.enqueueNDRangeKernel(kd, cl::NullRange, g8, l8, nullptr, ev("second pass"));
    }
    cl::Kernel kf = kernel(pk2, "filter8", B.G, B.V, B.D, B.filt, B.T, cl_int(L.W), cl_int(L.H),
                           cl_int(L.M), cl_int(L.PW), cl_ulong(L.PN), B.tol);
    q.enqueueNDRangeKernel(kf, cl::NullRange, g8, l8, nullptr, ev("second pass"));
  };
  download(prep, P, defs, B, filt, resid, out, events,
           refine ? std::function<void()>(second) : std::function<void()>(), true);
}

namespace {
// Times one host step of the pass into `ms` (added up over bands and calls).
template <class F>
auto hostStep(std::map<std::string, double>& ms, const char* step, F&& f) {
  const auto t = std::chrono::steady_clock::now();
  struct Add {
    std::map<std::string, double>& ms;
    const char* step;
    std::chrono::steady_clock::time_point t;
    ~Add() {
      ms[step] +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
    }
  } add{ms, step, t};
  return f();
}
}  // namespace

// The coarse level (docs/algorithm.md): the light planes box-averaged by coarseScale on the
// host (detail::downsample, as the reference), the pass of `set` on that grid, its result
// kept in prep.coarse and on the device for the full-resolution pass to merge. Its events go
// into `events` under one stage.
void Denoiser::Impl::coarseLevel(detail::Prepared& prep, KernelSet set, Events& events,
                                 std::map<std::string, double>& host) {
  const Params& P = params;
  const int F = P.coarseScale;
  detail::Prepared low = hostStep(host, "coarse grid", [&] { return detail::downsample(prep, F); });
  const int w = low.width, h = low.height;
  const std::size_t m = std::size_t(w) * h, f4 = sizeof(F4);
  const std::size_t np = prep.plan.entries.size();
  auto& q = rt.queue();
  CoarseBuffers& B = coarse;
  if (B.m != m || B.np != np) {  // kept while the shape is the same
    auto buffer = [&](std::size_t bytes) {
      return cl::Buffer(rt.context(), CL_MEM_READ_WRITE, std::max<std::size_t>(bytes, 16));
    };
    B.cplanes = buffer(m * np * f4), B.dgeo0 = buffer(m * f4), B.dgeo1 = buffer(m * f4);
    B.m = m, B.np = np;
  }
  Events ev;
  auto e = [&] { return stageEvent(ev, "coarse: upload"); };
  // The grid's guides, for every band's merge (blocking: nothing of `low` is read by a
  // command still queued if the pass below throws).
  q.enqueueWriteBuffer(B.dgeo0, CL_TRUE, 0, m * f4, low.geo0.data(), nullptr, e());
  q.enqueueWriteBuffer(B.dgeo1, CL_TRUE, 0, m * f4, low.geo1.data(), nullptr, e());

  // The pass on the coarse grid, with its own buffers (a sequence keeps both levels').
  const Params lowP = detail::coarseParams(P);
  const std::string lowDefs = detail::kernelDefines(lowP, low);
  auto co = std::make_shared<detail::Coarse>();
  std::vector<F4> lr, lo;
  Events inner;
  cur = &bufs[1];
  try {
    if (set == KernelSet::Fast)
      runFast(low, lowP, lowDefs, detail::frameMeans(low, lowP), {}, co->filt, lr, lo, inner);
    else
      runNaive(low, lowP, lowDefs, set == KernelSet::Tiled, nullptr, {}, co->filt, lr, lo, inner);
  } catch (...) {
    cur = &bufs[0];
    throw;
  }
  cur = &bufs[0];
  // A large frame (as execute keeps its prepared planes) does not keep its coarse pass's
  // buffers for the next: the full-resolution pass needs the room.
  if (detail::preparedBytes(prep) > detail::kKeepBytes) bufs[1] = Buffers{};
  // The result goes back up once, for every band's coarse_merge.
  q.enqueueWriteBuffer(B.cplanes, CL_FALSE, 0, m * np * f4, co->filt.data(), nullptr, e());
  q.finish();  // co's planes are read by the write above until then
  for (auto& [stage, event] : inner) ev.emplace_back("coarse: " + stage, event);
  co->width = w, co->height = h, co->factor = F;
  co->geo0.swap(low.geo0), co->geo1.swap(low.geo1);
  prep.coarse = co;
  events.insert(events.end(), ev.begin(), ev.end());
}

Result Denoiser::execute(const StackView& stack) {
  if (!impl_->committed) throw Error(ErrorCode::Internal, "Denoiser::execute before commit");
  const auto t0 = std::chrono::steady_clock::now();
  const Params& P = impl_->params;
  Result res;
  auto& host = res.hostMs;
  detail::Prepared prep =
      hostStep(host, "prepare", [&] { return detail::prepare(stack, P, &impl_->scratch); });
  prep.orient = hostStep(host, "orientation",
                         [&] { return detail::orientation(P, prep, &impl_->scratch.orient); });
  const int W = prep.width, H = prep.height;
  const std::size_t np = prep.plan.entries.size();
  std::size_t nd = 0;  // descriptor slots of the fast kernels
  for (int s : detail::descriptorSlots(P, prep)) nd = std::max<std::size_t>(nd, std::size_t(s + 1));
  const std::string defs = detail::kernelDefines(P, prep);
  auto& rt = impl_->rt;
  Impl::Events events;
  std::vector<F4> filt, resid, out;  // the downloaded planes of a whole-frame pass
  filt.swap(impl_->filt), resid.swap(impl_->resid), out.swap(impl_->out);
  int bandRows = H;
  // Commands already queued read host memory of this call (the prepared planes, the coarse
  // result): on any error they finish before that memory goes.
  auto drain = [&rt] {
    try {
      rt.queue().finish();
    } catch (...) {
    }
  };
  try {
    const auto b0 = std::chrono::steady_clock::now();
    rt.program("combine.cl", defs);
    const KernelSet set = chooseKernels(P, rt.info());
    res.kernels = set;
    const char* filterFile = set == KernelSet::Fast    ? "fast.cl"
                             : set == KernelSet::Tiled ? "tiled.cl"
                                                       : "filter.cl";
    rt.program(filterFile, defs);
    if (set != KernelSet::Fast) rt.program("descriptor.cl", defs);
    const bool coarse = detail::coarseLevel(P, prep);
    if (coarse || detail::pixelFilter(P)) rt.program("stages.cl", defs);
    if (coarse) {  // the coarse level's programs too
      detail::Prepared shape;
      shape.plan = prep.plan, shape.level = 1, shape.kindTol = prep.kindTol;
      shape.hasNormal = prep.hasNormal, shape.hasVertex = prep.hasVertex;
      const std::string low = detail::kernelDefines(detail::coarseParams(P), shape);
      rt.program("combine.cl", low);
      rt.program(filterFile, low);
      if (set != KernelSet::Fast) rt.program("descriptor.cl", low);
    }
    const bool refine = detail::refinePass(P, prep);
    const Params P2 = detail::refineParams(P, prep);
    const detail::Prepared s2 = detail::shapeOf(prep, 2);
    std::vector<float> means2;  // the second pass's eps_abs: the input planes' frame means
    if (refine) {
      const std::string defs2 =
          set == KernelSet::Fast ? detail::secondDefines(P, prep) : detail::kernelDefines(P2, s2);
      rt.program(filterFile, defs2);
      if (set != KernelSet::Fast) rt.program("descriptor.cl", defs2);
      for (int s : detail::descriptorSlots(P2, s2))
        nd = std::max<std::size_t>(nd, std::size_t(s + 1));
    }
    res.buildMs =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - b0).count();
    if (refine)
      means2 = hostStep(host, "frame means", [&] {
        return detail::frameMeans(prep, P2, detail::descriptorSlots(P2, s2));
      });
    impl_->report(0.05);
    if (coarse) {
      impl_->coarseLevel(prep, set, events, host);
      impl_->report(0.3);
    }
    {
      // One band planner for every kernel set: horizontal bands within the memory budget and
      // the device's largest single allocation, each with an apron of radius + 2 rows (the
      // filter's window and the descriptor's 5x5 around it), so no band sees a seam.
      const bool fastSet = set == KernelSet::Fast;
      const std::size_t ndNaive =
          P.descriptorSource == DescriptorSource::Shared && !refine ? 1 : np;
      struct Need {
        std::uint64_t total, largest;
      };
      // The oriented estimate's directions and result: two float4 per pixel of a band.
      const std::uint64_t orientPx = detail::orientPlane(P, prep) >= 0 ? 32 : 0;
      auto need = [&](int rows) -> Need {
        const std::uint64_t px = std::uint64_t(W) * rows;
        if (fastSet) {
          const Layout L(W, rows, padRadius(P, prep));
          return {fastBytes(W, rows, padRadius(P, prep), np, nd) + orientPx * (px + 8),
                  std::max({std::uint64_t(16) * np * px, std::uint64_t(4) * kDescSlots * nd * L.PN,
                            std::uint64_t(12) * np * L.PN})};
        }
        return {std::uint64_t(16) * px * (5 + 2 * np + 3 * ndNaive) + 4 * ndNaive * px +
                    8 * ndNaive * rows + orientPx * (px + 8),
                std::max(std::uint64_t(16) * np * px, std::uint64_t(32) * ndNaive * px)};
      };
      const std::uint64_t mb = 1024 * 1024;
      const std::uint64_t budget = impl_->memoryBudget();
      const std::uint64_t maxAlloc =
          rt.info().maxAlloc > 0 ? rt.info().maxAlloc : ~std::uint64_t(0);
      // The second pass reads the first's result within its own radius (+ 2 rows for its
      // descriptors, when it has photometric tests), and the edge blend that result's 3x3.
      const int apron = (P.radius > 0 ? P.radius + 2 : 0) +
                        (refine ? P2.radius + (P2.similarity == Similarity::Full ? 2 : 0) : 0) +
                        (detail::edgeBlend(P, prep) ? 1 : 0);
      auto fits = [&](int rows) {
        const Need n = need(std::min(H, rows + 2 * apron));
        return n.total <= budget && n.largest <= maxAlloc;
      };
      if (P.tileRows > 0) {
        bandRows = std::min(H, P.tileRows);
      } else {
        while (bandRows > 1 && !fits(bandRows)) bandRows = (bandRows + 1) / 2;
      }
      if (!fits(bandRows) && P.tileRows == 0) {
        const Need n = need(std::min(H, 1 + 2 * apron));
        const std::string what = "one band of " + std::to_string(W) + "-pixel rows needs " +
                                 std::to_string((n.total + mb - 1) / mb) +
                                 " MiB of device memory, its largest buffer " +
                                 std::to_string((n.largest + mb - 1) / mb) + " MiB";
        if (P.deviceMemoryMB > 0 && n.total > budget)
          throw Error(ErrorCode::InvalidArgument, "Params::deviceMemoryMB " +
                                                      std::to_string(P.deviceMemoryMB) +
                                                      " is too small: " + what);
        throw Error(ErrorCode::OutOfMemory, "the device " + rt.info().name + " is too small: " +
                                                what + " (it allocates at most " +
                                                std::to_string(maxAlloc / mb) + " MiB at once)");
      }
      const bool tiledSet = set == KernelSet::Tiled;
      if (bandRows >= H) {
        if (fastSet)
          impl_->runFast(prep, P, defs,
                         hostStep(host, "frame means", [&] { return detail::frameMeans(prep, P); }),
                         means2, filt, resid, out, events);
        else
          impl_->runNaive(prep, P, defs, tiledSet, nullptr, means2, filt, resid, out, events);
      } else {
        // Each band's interior rows go straight into the result: no whole-frame host copy.
        // The eps_abs floor takes the whole frame's means, so bands change nothing.
        const std::vector<float> means =
            hostStep(host, "frame means", [&] { return detail::frameMeans(prep, P); });
        detail::beginResult(res, prep);
        std::vector<F4> bf, br, bo;
        res.tiles = 0;
        for (int y0 = 0; y0 < H; y0 += bandRows) {
          const int y1 = std::min(H, y0 + bandRows);
          const int a0 = std::max(0, y0 - apron), a1 = std::min(H, y1 + apron);
          if (fastSet)
            impl_->runFast(detail::rowsOf(prep, a0, a1), P, defs, means, means2, bf, br, bo,
                           events);
          else
            impl_->runNaive(detail::rowsOf(prep, a0, a1), P, defs, tiledSet, &means, means2, bf, br,
                            bo, events);
          detail::putRows(res, prep, y0, y1 - y0, bf.data(), br.data(), bo.data(),
                          std::size_t(W) * (a1 - a0), std::size_t(W) * (y0 - a0));
          ++res.tiles;
          res.deviceBytes = std::max(res.deviceBytes, impl_->bufs[0].bytes);
          impl_->report(0.3 + 0.65 * double(y1) / H);
        }
      }
    }
    res.deviceBytes = std::max(res.deviceBytes, impl_->bufs[0].bytes + impl_->bufs[1].bytes);
    // The input's restored planes by cells, for restoreLight once the result is built.
    const std::vector<double> restoreIn =
        hostStep(host, "restore", [&] { return detail::restoreInput(P, prep); });
    // The input's glossy light by cells, for restoreGlossy, which reads the guides too.
    const std::vector<double> glossyIn =
        hostStep(host, "glossy restore", [&] { return detail::glossyInput(P, prep); });
    const bool keepGuides = !glossyIn.empty();
    // And the emission's lit pixels, for shareUnlitEmission.
    const std::vector<std::uint8_t> lit =
        hostStep(host, "emission share", [&] { return detail::emissionLit(P, prep); });
    // The prepared planes are no longer needed (the guides, until restoreGlossy). A frame
    // filtered whole keeps their storage for the next one, up to 1 GiB; a larger or banded
    // frame frees it before its result is built (at 8K the planes are gigabytes).
    const bool keep = res.tiles <= 1 && detail::preparedBytes(prep) <= detail::kKeepBytes;
    auto releaseGuides = [&] {
      if (keep) {
        impl_->scratch.geo0.swap(prep.geo0), impl_->scratch.geo1.swap(prep.geo1);
      } else {
        std::vector<F4>().swap(prep.geo0), std::vector<F4>().swap(prep.geo1);
      }
    };
    if (keep) {
      impl_->scratch.beauty.swap(prep.beauty), impl_->scratch.planes.swap(prep.planes);
      impl_->scratch.orient.swap(prep.orient);
    } else {
      detail::Prepared& sc = impl_->scratch;
      std::vector<F4>().swap(sc.beauty), std::vector<F4>().swap(sc.planes);
      std::vector<F4>().swap(sc.geo0), std::vector<F4>().swap(sc.geo1);
      std::vector<F4>().swap(sc.orient), std::vector<F4>().swap(prep.orient);
      std::vector<F4>().swap(prep.beauty), std::vector<F4>().swap(prep.planes);
    }
    if (!keepGuides) releaseGuides();
    if (res.tiles <= 1)
      hostStep(host, "result", [&] { detail::fillResult(res, prep, filt, resid, out); });
    hostStep(host, "emission share", [&] { detail::shareUnlitEmission(res, prep, P, lit); });
    hostStep(host, "lone lights", [&] { detail::spreadLoneLights(res, prep, P); });
    hostStep(host, "restore", [&] { detail::restoreLight(res, prep, P, restoreIn); });
    if (keepGuides) {
      hostStep(host, "glossy restore", [&] { detail::restoreGlossy(res, prep, P, glossyIn); });
      releaseGuides();
    }
    if (res.tiles <= 1 &&
        sizeof(F4) * (filt.size() + resid.size() + out.size()) <= detail::kKeepBytes)
      impl_->filt.swap(filt), impl_->resid.swap(resid), impl_->out.swap(out);
    if (rt.profiling())
      for (auto& [stage, e] : events) {
        const double ns = double(e.getProfilingInfo<CL_PROFILING_COMMAND_END>() -
                                 e.getProfilingInfo<CL_PROFILING_COMMAND_START>());
        res.stageMs[stage] += ns * 1e-6;
      }
  } catch (const cl::Error& e) {
    drain();
    if (e.err() == CL_MEM_OBJECT_ALLOCATION_FAILURE || e.err() == CL_OUT_OF_RESOURCES ||
        e.err() == CL_INVALID_BUFFER_SIZE)
      throw Error(ErrorCode::OutOfMemory,
                  "the device " + rt.info().name + " has too little memory for a " +
                      std::to_string(W) + "x" + std::to_string(H) + " stack (" +
                      cl_detail::clErrorName(e.err()) +
                      "); lower Params::deviceMemoryMB to filter it in bands");
    cl_detail::rethrow(e, "running the filter on " + rt.info().name);
  } catch (...) {
    drain();
    throw;
  }
  res.totalMs =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() -
      res.buildMs;
  if (impl_->progress) impl_->progress(1.0);  // done: nothing left to cancel
  return res;
}

}  // namespace fhd
