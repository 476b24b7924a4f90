// SPDX-License-Identifier: Apache-2.0
// The engine pass on the device: upload, demodulate, descriptors, filter, recombine, download.
#include <chrono>
#include <cmath>
#include <fhd/denoiser.hpp>
#include <fhd/error.hpp>
#include <sstream>

#include "cl/runtime.hpp"
#include "prepare.hpp"

namespace fhd {

std::string version() { return FHD_VERSION; }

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
const std::vector<std::pair<std::string, ColorFilter>>& enumNames() {
  static const std::vector<std::pair<std::string, ColorFilter>> t = {
      {"descriptor", ColorFilter::Descriptor}, {"none", ColorFilter::None}};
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

std::string Params::describe() const {
  std::ostringstream s;
  s << "radius=" << radius << " kappa=" << kappa << " eps_rel=" << epsRel << " eps_abs=" << epsAbs
    << " tau_d=" << tauD << " tau_n=" << tauN << " tau_x=" << tauX << " k_out=" << kOut
    << " similarity=" << nameOf(similarity) << " descriptor=" << nameOf(descriptor)
    << " weights=" << nameOf(weights) << " outliers=" << nameOf(outliers)
    << " color_filter=" << nameOf(colorFilter) << " descriptor_source=" << nameOf(descriptorSource)
    << " vertex=" << nameOf(vertex);
  if (fovDegrees > 0) s << " fov=" << fovDegrees;
  if (scheduleScale != 1.0f)
    s << " schedule_scale=" << scheduleScale << (scheduleGeometry ? "" : " (tau_d only)");
  return s.str();
}

void validateParams(const Params& p) {
  auto bad = [](const std::string& what) { throw Error(ErrorCode::Usage, what); };
  if (p.radius < 0 || p.radius > 64) bad("--radius must be in 0..64");
  auto nonneg = [&](float v, const char* name) {
    if (!(v >= 0.0f) || !std::isfinite(v)) bad(std::string(name) + " must be finite and >= 0");
  };
  nonneg(p.kappa, "--kappa");
  nonneg(p.epsRel, "--eps-rel");
  nonneg(p.epsAbs, "--eps-abs");
  nonneg(p.tauD, "--tau-d");
  nonneg(p.tauN, "--tau-n");
  nonneg(p.tauX, "--tau-x");
  nonneg(p.kOut, "--k-out");
  nonneg(p.fovDegrees, "--fov");
  if (p.fovDegrees >= 180.0f) bad("--fov must be below 180 degrees");
  if (!(p.scheduleScale > 0.0f) || !std::isfinite(p.scheduleScale))
    bad("the schedule scale must be > 0");
}

namespace {
using detail::F4;

// Rounds n up to a multiple of m: PoCL has no non-uniform work-groups.
std::size_t roundUp(std::size_t n, std::size_t m) { return (n + m - 1) / m * m; }
constexpr std::size_t kGroup = 64;  // row-shaped work-groups, one fixed size

}  // namespace

struct Denoiser::Impl {
  cl_detail::Runtime rt;
  Params params;
  bool committed = false;
  explicit Impl(const DeviceInfo& d) : rt(d) {}

  // Device buffers, kept from one execute() to the next while the stack's shape is the same
  // (a frame sequence allocates once).
  struct Buffers {
    std::size_t n = 0, np = 0, nd = 0, rows = 0;
    cl::Buffer beauty, planes, geo0, geo1, res, out, filt, intv, desc, rowSums, tol;
  } buf;

  Buffers& buffers(std::size_t n, std::size_t np, std::size_t nd, std::size_t rows,
                   std::size_t tolFloats) {
    if (buf.n == n && buf.np == np && buf.nd == nd && buf.rows == rows) return buf;
    auto make = [&](std::size_t bytes) {
      return cl::Buffer(rt.context(), CL_MEM_READ_WRITE, std::max<std::size_t>(bytes, 16));
    };
    const std::size_t f4 = sizeof(detail::F4);
    buf = Buffers{};
    buf.beauty = make(n * f4), buf.planes = make(n * np * f4);
    buf.geo0 = make(n * f4), buf.geo1 = make(n * f4);
    buf.res = make(n * f4), buf.out = make(n * f4), buf.filt = make(n * np * f4);
    buf.intv = make(n * nd * f4), buf.desc = make(n * nd * 2 * f4);
    buf.rowSums = make(rows * 2 * sizeof(float));
    buf.tol = make(tolFloats * sizeof(float));
    buf.n = n, buf.np = np, buf.nd = nd, buf.rows = rows;
    return buf;
  }
};

Denoiser::Denoiser(const DeviceInfo& device) : impl_(std::make_unique<Impl>(device)) {}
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

Result Denoiser::execute(const AovStack& stack) {
  if (!impl_->committed) throw Error(ErrorCode::Internal, "Denoiser::execute before commit");
  const auto t0 = std::chrono::steady_clock::now();
  const Params& P = impl_->params;
  detail::Prepared prep = detail::prepare(stack, P);
  const int W = prep.width, H = prep.height;
  const std::size_t n = std::size_t(W) * H;
  const std::size_t np = prep.plan.entries.size();
  const bool shared = P.descriptorSource == DescriptorSource::Shared;
  const bool photometric = P.similarity == Similarity::Full && P.radius > 0;
  const std::size_t nd = shared ? 1 : np;  // descriptor planes
  const std::string defs = detail::kernelDefines(P, prep);
  auto& rt = impl_->rt;
  auto& q = rt.queue();
  Result res;
  std::vector<std::pair<std::string, cl::Event>> events;
  try {
    const auto b0 = std::chrono::steady_clock::now();
    cl::Program pc = rt.program("combine.cl", defs);
    cl::Program pd = rt.program("descriptor.cl", defs);
    cl::Program pf = rt.program("filter.cl", defs);
    res.buildMs =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - b0).count();
    const std::size_t f4 = sizeof(F4);
    const std::vector<float> tol = detail::toleranceBlock(P);
    auto& B = impl_->buffers(n, np, nd, nd * H, tol.size());
    cl::Buffer &bBeauty = B.beauty, &bPlanes = B.planes, &bGeo0 = B.geo0, &bGeo1 = B.geo1;
    cl::Buffer &bRes = B.res, &bOut = B.out, &bFilt = B.filt, &bIntv = B.intv, &bDesc = B.desc;
    cl::Buffer &bRows = B.rowSums, &bTol = B.tol;

    auto ev = [&](const char* stage) -> cl::Event* {
      events.emplace_back(stage, cl::Event());
      return &events.back().second;
    };
    q.enqueueWriteBuffer(bBeauty, CL_FALSE, 0, n * f4, prep.beauty.data(), nullptr, ev("upload"));
    q.enqueueWriteBuffer(bPlanes, CL_FALSE, 0, n * np * f4, prep.planes.data(), nullptr,
                         ev("upload"));
    q.enqueueWriteBuffer(bGeo0, CL_FALSE, 0, n * f4, prep.geo0.data(), nullptr, ev("upload"));
    q.enqueueWriteBuffer(bGeo1, CL_FALSE, 0, n * f4, prep.geo1.data(), nullptr, ev("upload"));
    q.enqueueWriteBuffer(bTol, CL_FALSE, 0, tol.size() * sizeof(float), tol.data(), nullptr,
                         ev("upload"));
    const cl::NDRange g1(roundUp(n, kGroup)), l1(kGroup);
    const cl::NDRange g2(roundUp(W, kGroup), H), l2(kGroup, 1);
    if (prep.plan.demodulateBeauty) {
      cl::Kernel k(pc, "demodulate");
      k.setArg(0, bPlanes);
      k.setArg(1, cl_int(n));
      q.enqueueNDRangeKernel(k, cl::NullRange, g1, l1, nullptr, ev("demodulate"));
    }
    {
      cl::Kernel k(pc, "residual");
      k.setArg(0, bBeauty);
      k.setArg(1, bPlanes);
      k.setArg(2, bRes);
      k.setArg(3, cl_int(n));
      q.enqueueNDRangeKernel(k, cl::NullRange, g1, l1, nullptr, ev("demodulate"));
    }
    if (photometric) {
      // Frame-mean luminance of every described plane, for eps_abs: one launch, one read.
      const cl::Buffer& src = shared ? bBeauty : bPlanes;
      cl::Kernel rows(pd, "row_sums"), kd(pd, "descriptor");
      rows.setArg(0, src);
      rows.setArg(1, bRows);
      rows.setArg(2, cl_int(W));
      rows.setArg(3, cl_int(H));
      q.enqueueNDRangeKernel(rows, cl::NullRange, cl::NDRange(roundUp(H, kGroup), nd),
                             cl::NDRange(kGroup, 1), nullptr, ev("descriptor"));
      std::vector<float> sums(nd * H * 2);
      q.enqueueReadBuffer(bRows, CL_TRUE, 0, sums.size() * sizeof(float), sums.data(), nullptr,
                          ev("descriptor"));
      for (std::size_t c = 0; c < nd; ++c) {
        double s = 0, cnt = 0;
        for (int y = 0; y < H; ++y) s += sums[2 * (c * H + y)], cnt += sums[2 * (c * H + y) + 1];
        const float frameMean = cnt > 0 ? float(s / cnt) : 0.0f;
        const float epsAbs = std::max(P.epsAbs * frameMean, 1e-8f);
        const cl_int off = cl_int(c * n);
        kd.setArg(0, src);
        kd.setArg(1, off);
        kd.setArg(2, bIntv);
        kd.setArg(3, bDesc);
        kd.setArg(4, cl_int(c * n));
        kd.setArg(5, cl_int(W));
        kd.setArg(6, cl_int(H));
        kd.setArg(7, cl_float(epsAbs));
        kd.setArg(8, bTol);
        q.enqueueNDRangeKernel(kd, cl::NullRange, g2, l2, nullptr, ev("descriptor"));
      }
    }
    if (P.radius > 0) {
      cl::Kernel k(pf, "filter");
      k.setArg(0, bPlanes);
      k.setArg(1, bIntv);
      k.setArg(2, bDesc);
      k.setArg(3, bGeo0);
      k.setArg(4, bGeo1);
      k.setArg(5, bFilt);
      k.setArg(6, cl_int(W));
      k.setArg(7, cl_int(H));
      k.setArg(8, bTol);
      q.enqueueNDRangeKernel(k, cl::NullRange, g2, l2, nullptr, ev("filter"));
    } else {
      q.enqueueCopyBuffer(bPlanes, bFilt, 0, 0, n * np * f4, nullptr, ev("filter"));
    }
    {
      cl::Kernel k(pc, "combine");
      k.setArg(0, bFilt);
      k.setArg(1, bRes);
      k.setArg(2, bOut);
      k.setArg(3, cl_int(n));
      q.enqueueNDRangeKernel(k, cl::NullRange, g1, l1, nullptr, ev("combine"));
    }
    std::vector<F4> filt(n * np), resid(n), out(n);
    q.enqueueReadBuffer(bFilt, CL_FALSE, 0, n * np * f4, filt.data(), nullptr, ev("download"));
    q.enqueueReadBuffer(bRes, CL_FALSE, 0, n * f4, resid.data(), nullptr, ev("download"));
    q.enqueueReadBuffer(bOut, CL_FALSE, 0, n * f4, out.data(), nullptr, ev("download"));
    q.finish();
    detail::fillResult(res, prep, filt, resid, out);
    for (auto& [stage, e] : events) {
      const double ns = double(e.getProfilingInfo<CL_PROFILING_COMMAND_END>() -
                               e.getProfilingInfo<CL_PROFILING_COMMAND_START>());
      res.stageMs[stage] += ns * 1e-6;
    }
  } catch (const cl::Error& e) {
    if (e.err() == CL_MEM_OBJECT_ALLOCATION_FAILURE || e.err() == CL_OUT_OF_RESOURCES ||
        e.err() == CL_INVALID_BUFFER_SIZE)
      throw Error(ErrorCode::Internal, "the device " + rt.info().name +
                                           " has too little memory for a " + std::to_string(W) +
                                           "x" + std::to_string(H) + " stack (" +
                                           cl_detail::clErrorName(e.err()) + ")");
    cl_detail::rethrow(e, "running the filter on " + rt.info().name);
  }
  res.totalMs =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() -
      res.buildMs;
  return res;
}

}  // namespace fhd
