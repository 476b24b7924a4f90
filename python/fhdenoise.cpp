// SPDX-License-Identifier: Apache-2.0
// The Python module: fhdenoise.devices(), fhdenoise.Denoiser(...).denoise(numpy arrays) and
// fhdenoise.denoise_file(path, out, ...). Arrays are read in place (float32 or float16, any
// strides); errors become Python exceptions with the library's message.
#include <fhd/version.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <fhd/denoiser.hpp>
#include <fhd/error.hpp>
#include <fhd/io/file.hpp>
#include <map>
#include <string>

namespace py = pybind11;
using namespace fhd;

namespace {

// Python keyword -> how it sets Params. Names follow the command line's options.
template <class E>
E enumArg(const std::string& key, const py::handle& v) {
  const std::string s = py::cast<std::string>(v);
  if (auto e = parseName<E>(s)) return *e;
  std::string names;
  for (const auto& kv : enumNames<E>()) names += (names.empty() ? "" : ", ") + kv.first;
  throw Error(ErrorCode::InvalidArgument, key + "=" + s + ": one of " + names);
}

const std::vector<std::string>& paramNames() {
  static const std::vector<std::string> n = {"radius",
                                             "tau_d",
                                             "tau_n",
                                             "tau_x",
                                             "tau_p",
                                             "kind_stats",
                                             "tau_h",
                                             "cover_ratio",
                                             "dark_run",
                                             "restore_sigma",
                                             "restore_margin",
                                             "restore_glossy",
                                             "seen_albedo",
                                             "seen_loose",
                                             "seen_guide",
                                             "emission_sigma_light",
                                             "emission_edge",
                                             "lone_light_sigma",
                                             "emission_unlit",
                                             "edge_sigma",
                                             "edge_sigma_indirect",
                                             "kappa",
                                             "eps_rel",
                                             "eps_abs",
                                             "k_out",
                                             "k_out_escaped",
                                             "similarity",
                                             "descriptor",
                                             "weights",
                                             "outliers",
                                             "outlier_bound",
                                             "color_filter",
                                             "pixel_sigma",
                                             "emission_sigma",
                                             "spp",
                                             "coarse_scale",
                                             "indirect",
                                             "starved",
                                             "coarse_direct",
                                             "leave_out_direct",
                                             "glossy_share",
                                             "refine_radius",
                                             "refine_indirect_radius",
                                             "orient_sigma",
                                             "orient_across",
                                             "descriptor_source",
                                             "vertex",
                                             "escaped",
                                             "fov",
                                             "kernels",
                                             "tile_rows",
                                             "device_memory"};
  return n;
}

// Sets one parameter; false when `key` is not one.
bool setParam(Params& p, const std::string& key, const py::handle& v) {
  if (key == "radius")
    p.radius = py::cast<int>(v);
  else if (key == "tau_d")
    p.tauD = py::cast<float>(v);
  else if (key == "tau_n")
    p.tauN = py::cast<float>(v);
  else if (key == "tau_x")
    p.tauX = py::cast<float>(v);
  else if (key == "tau_p")
    p.tauP = py::cast<float>(v);
  else if (key == "kind_stats")
    p.kindStats = py::cast<int>(v);
  else if (key == "tau_h")
    p.tauH = py::cast<float>(v);
  else if (key == "cover_ratio")
    p.coverRatio = py::cast<float>(v);
  else if (key == "dark_run")
    p.darkRun = py::cast<int>(v);
  else if (key == "restore_sigma")
    p.restoreSigma = py::cast<float>(v);
  else if (key == "restore_margin")
    p.restoreMargin = py::cast<float>(v);
  else if (key == "restore_glossy")
    p.restoreGlossy = py::cast<float>(v);
  else if (key == "seen_albedo")
    p.seenAlbedo = py::cast<float>(v);
  else if (key == "seen_loose")
    p.seenLoose = py::cast<float>(v);
  else if (key == "seen_guide")
    p.seenGuide = py::cast<float>(v);
  else if (key == "emission_sigma_light")
    p.emissionSigmaLight = py::cast<float>(v);
  else if (key == "emission_edge")
    p.emissionEdge = py::cast<int>(v);
  else if (key == "lone_light_sigma")
    p.loneLightSigma = py::cast<float>(v);
  else if (key == "emission_unlit")
    p.emissionUnlit = py::cast<float>(v);
  else if (key == "edge_sigma")
    p.edgeSigma = py::cast<float>(v);
  else if (key == "edge_sigma_indirect")
    p.edgeSigmaIndirect = py::cast<float>(v);
  else if (key == "kappa")
    p.kappa = py::cast<float>(v);
  else if (key == "eps_rel")
    p.epsRel = py::cast<float>(v);
  else if (key == "eps_abs")
    p.epsAbs = py::cast<float>(v);
  else if (key == "k_out")
    p.kOut = py::cast<float>(v);
  else if (key == "k_out_escaped")
    p.kOutEscaped = py::cast<float>(v);
  else if (key == "similarity")
    p.similarity = enumArg<Similarity>(key, v);
  else if (key == "descriptor")
    p.descriptor = enumArg<DescriptorVariant>(key, v);
  else if (key == "weights")
    p.weights = enumArg<Weights>(key, v);
  else if (key == "outliers")
    p.outliers = enumArg<Outliers>(key, v);
  else if (key == "outlier_bound")
    p.outlierBound = enumArg<OutlierBound>(key, v);
  else if (key == "color_filter")
    p.colorFilter = enumArg<ColorFilter>(key, v);
  else if (key == "pixel_sigma")
    p.pixelSigma = py::cast<float>(v);
  else if (key == "emission_sigma")
    p.emissionSigma = py::cast<float>(v);
  else if (key == "spp")
    p.samples = py::cast<int>(v);
  else if (key == "coarse_scale")
    p.coarseScale = py::cast<int>(v);
  else if (key == "indirect")
    p.indirect = enumArg<Indirect>(key, v);
  else if (key == "starved")
    p.starved = py::cast<float>(v);
  else if (key == "coarse_direct")
    p.coarseDirect = py::cast<int>(v);
  else if (key == "leave_out_direct")
    p.leaveOutDirect = py::cast<int>(v);
  else if (key == "glossy_share")
    p.glossyShare = py::cast<float>(v);
  else if (key == "refine_radius")
    p.refineRadius = py::cast<int>(v);
  else if (key == "refine_indirect_radius")
    p.refineIndirectRadius = py::cast<int>(v);
  else if (key == "orient_sigma")
    p.orientSigma = py::cast<float>(v);
  else if (key == "orient_across")
    p.orientAcross = py::cast<float>(v);
  else if (key == "descriptor_source")
    p.descriptorSource = enumArg<DescriptorSource>(key, v);
  else if (key == "vertex")
    p.vertex = enumArg<Vertex>(key, v);
  else if (key == "escaped")
    p.escaped = enumArg<Escaped>(key, v);
  else if (key == "fov")
    p.fovDegrees = py::cast<float>(v);
  else if (key == "kernels")
    p.kernels = enumArg<KernelSet>(key, v);
  else if (key == "tile_rows")
    p.tileRows = py::cast<int>(v);
  else if (key == "device_memory")
    p.deviceMemoryMB = py::cast<std::uint64_t>(v);
  else
    return false;
  return true;
}

[[noreturn]] void unknownKeyword(const std::string& key, const std::vector<std::string>& extra) {
  std::string names;
  for (const auto& n : paramNames()) names += (names.empty() ? "" : ", ") + n;
  for (const auto& n : extra) names += ", " + n;
  throw py::type_error("unexpected keyword argument '" + key + "' (known: " + names + ")");
}

// The Python spelling of a Params field in a library message (Params::tauD -> tau_d).
std::string pythonNames(const std::string& m) { return io::withOptionNames(m, "", '_'); }

// An array as a plane view: (H, W, C) or (H, W) for one channel, float32 or float16, read in
// place; any other dtype is converted to float32 first (kept alive in `keep`).
ImageView viewOf(const std::string& role, py::handle obj, int& h, int& w,
                 std::vector<py::array>& keep) {
  py::array a = py::reinterpret_borrow<py::array>(py::array::ensure(obj));
  if (!a) throw py::type_error(role + ": expected a numpy array");
  const bool f16 = a.dtype().is(py::dtype("float16"));
  if (!f16 && !a.dtype().is(py::dtype::of<float>()))
    a = py::array_t<float, py::array::forcecast>::ensure(a);
  keep.push_back(a);
  if (a.ndim() != 2 && a.ndim() != 3)
    throw py::value_error(role + ": expected an (H, W, C) or (H, W) array, got " +
                          std::to_string(a.ndim()) + " dimensions");
  const int channels = a.ndim() == 3 ? int(a.shape(2)) : 1;
  const std::ptrdiff_t item = a.itemsize();
  if (a.ndim() == 3 && channels > 1 && a.strides(2) != item)
    throw py::value_error(role +
                          ": the channels of a pixel must be adjacent (numpy's last "
                          "axis contiguous); use numpy.ascontiguousarray");
  if (h == 0 && w == 0) h = int(a.shape(0)), w = int(a.shape(1));
  if (a.shape(0) != h || a.shape(1) != w)
    throw py::value_error(role + ": " + std::to_string(a.shape(0)) + "x" +
                          std::to_string(a.shape(1)) + " pixels, but the beauty is " +
                          std::to_string(h) + "x" + std::to_string(w));
  const int need = role == "depth" ? 1 : 3;
  if (channels < need)
    throw py::value_error(role + ": needs " + std::to_string(need) + " channel(s), the array has " +
                          std::to_string(channels));
  ImageView v;
  v.data = a.data();
  v.type = f16 ? PixelType::Float16 : PixelType::Float32;
  v.channels = channels;
  v.pixelStride = a.strides(1);
  v.rowStride = a.strides(0);
  return v;
}

py::array_t<float> toArray(const Plane& p, int h, int w) {
  py::array_t<float> out({h, w, p.channels});
  std::copy(p.data.begin(), p.data.end(), out.mutable_data());
  return out;
}

struct PyDenoiser {
  std::unique_ptr<Denoiser> dn;
  Params params;
};

}  // namespace

PYBIND11_MODULE(fhdenoise, m) {
  m.doc() =
      "fhdenoise: the path-space similarity denoiser (Fourier histogram descriptors) for\n"
      "path-traced renders, on OpenCL devices (PoCL on the CPU, or a GPU).\n\n"
      "    import fhdenoise\n"
      "    dn = fhdenoise.Denoiser()                   # first GPU, else the CPU\n"
      "    out = dn.denoise(beauty, albedo=albedo, normal=normal)   # (H, W, 3) float32\n\n"
      "    fhdenoise.denoise_file('render.exr', 'render_denoised.exr')  # as the command line\n\n"
      "Parameters are keywords named as the command line's options (radius, tau_d, ...).\n"
      "Errors raise ValueError (bad argument or input), FileNotFoundError, OSError, MemoryError\n"
      "or fhdenoise.Error (device, kernel build, cancelled), with the library's message.";
  m.attr("__version__") = FHD_VERSION_STRING;

  static py::exception<Error> pyError(m, "Error", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      const std::string msg =
          pythonNames(e.what()) + (e.detail().empty() ? std::string() : "\n" + e.detail());
      switch (e.code()) {
        case ErrorCode::InvalidArgument:
        case ErrorCode::BadInput:
          PyErr_SetString(PyExc_ValueError, msg.c_str());
          return;
        case ErrorCode::NoInput:
          PyErr_SetString(PyExc_FileNotFoundError, msg.c_str());
          return;
        case ErrorCode::CannotCreate:
          PyErr_SetString(PyExc_OSError, msg.c_str());
          return;
        case ErrorCode::OutOfMemory:
          PyErr_SetString(PyExc_MemoryError, msg.c_str());
          return;
        default:
          pyError((std::string(errorCodeName(e.code())) + ": " + msg).c_str());
          return;
      }
    }
  });

  m.def(
      "devices",
      [] {
        py::list out;
        for (const DeviceInfo& d : listDevices()) {
          py::dict x;
          x["index"] = d.index;
          x["name"] = d.name;
          x["platform"] = d.platform;
          x["type"] = d.gpu ? "gpu" : d.cpu ? "cpu" : "other";
          x["compute_units"] = d.computeUnits;
          x["global_memory"] = d.globalMemory;
          out.append(x);
        }
        return out;
      },
      "Every OpenCL device: a list of dicts (index, name, platform, type, compute_units,\n"
      "global_memory). Raises fhdenoise.Error when there is no OpenCL platform.");

  py::class_<PyDenoiser>(m, "Denoiser", R"(A denoiser on one OpenCL device, its kernels built once.

Denoiser(device=None, **params)

device: None (the first GPU, else the first CPU, or $FHD_DEVICE), an index from
    fhdenoise.devices(), "cpu", "gpu" or part of a device name.
params: radius=10, tau_d=2, tau_n=0.4, tau_x=3, tau_p=0.5, kind_stats=1, tau_h=0.15, cover_ratio=32, dark_run=2, restore_sigma=32,
    restore_margin=0, restore_glossy=0.2, seen_albedo=0.7, seen_loose=1.2, seen_guide=3, kappa=0.5, eps_rel=0.01, eps_abs=1e-4, k_out=8, k_out_escaped=0, similarity="full"|"geometry", descriptor, weights, outliers,
    outlier_bound="auto"|"interval"|"loo"|"near", color_filter,
    pixel_sigma=0.6, emission_sigma=0.4, emission_sigma_light=0, emission_edge=2,
    lone_light_sigma=1, emission_unlit=0.5,
    edge_sigma=0.4, edge_sigma_indirect=0.8, spp=0 (samples per pixel; 0: 1), coarse_scale=4, indirect, starved=16,
    coarse_direct=0, leave_out_direct=2, glossy_share=0.5,
    refine_radius=3, refine_indirect_radius=1, orient_sigma=10, orient_across=1,
    descriptor_source, vertex,
    escaped="split"|"split-giving"|"ignore", fov=0, kernels="auto", tile_rows=0,
    device_memory=0 (MiB):
    the command line's options of the same names (docs/cli.md).)")
      .def(py::init([](py::object device, py::kwargs kw) {
             auto d = std::make_unique<PyDenoiser>();
             for (auto [k, v] : kw)
               if (!setParam(d->params, py::cast<std::string>(k), v))
                 unknownKeyword(py::cast<std::string>(k), {});
             validateParams(d->params);
             const std::string spec = device.is_none() ? "" : py::str(device).cast<std::string>();
             d->dn = std::make_unique<Denoiser>(selectDevice(spec));
             d->dn->setParams(d->params);
             d->dn->commit();
             return d;
           }),
           py::arg("device") = py::none())
      .def_property_readonly(
          "device", [](const PyDenoiser& d) { return d.dn->device().name; },
          "The OpenCL device's name.")
      .def_property_readonly(
          "params", [](const PyDenoiser& d) { return d.params.describe(); },
          "Every parameter, as the output header records them.")
      .def(
          "denoise",
          [](PyDenoiser& d, py::handle beauty, py::object albedo, py::object normal,
             py::object position, py::object depth, py::object components, py::object progress,
             int spp) {
            std::vector<py::array> keep;
            StackView s;
            int h = 0, w = 0;
            s.planes[Role::Beauty] = viewOf("beauty", beauty, h, w, keep);
            auto opt = [&](Role r, const py::object& o) {
              if (!o.is_none()) s.planes[r] = viewOf(roleName(r), o, h, w, keep);
            };
            opt(Role::Albedo, albedo);
            opt(Role::Normal, normal);
            opt(Role::Position, position);
            opt(Role::Depth, depth);
            if (!components.is_none())
              for (auto [k, v] : py::cast<py::dict>(components)) {
                const std::string name = py::cast<std::string>(k);
                const auto role = roleFromName(name);
                if (!role || *role == Role::Beauty)
                  throw py::value_error("components: unknown role '" + name +
                                        "' (diffuse_light, diffuse_indirect, diffuse_color, "
                                        "glossy_light, glossy_color, transmission_light, "
                                        "transmission_color, emission)");
                s.planes[*role] = viewOf(name, v, h, w, keep);
              }
            s.width = w, s.height = h, s.samples = spp;
            if (!progress.is_none()) {
              py::function fn = progress;
              d.dn->setProgress([fn](double f) {
                py::gil_scoped_acquire gil;
                return fn(f).cast<bool>();
              });
            } else {
              d.dn->setProgress({});
            }
            Result r;
            {
              py::gil_scoped_release nogil;
              r = d.dn->execute(s);
            }
            d.dn->setProgress({});
            return toArray(r.beauty, h, w);
          },
          py::arg("beauty"), py::arg("albedo") = py::none(), py::arg("normal") = py::none(),
          py::arg("position") = py::none(), py::arg("depth") = py::none(),
          py::arg("components") = py::none(), py::arg("progress") = py::none(), py::arg("spp") = 0,
          R"(Denoises one image; returns the beauty as an (H, W, 3) float32 array.

beauty: (H, W, 3 or 4) float32 or float16, read in place (any strides; other dtypes are
    converted). albedo, normal, position: (H, W, 3+), depth: (H, W) or (H, W, 1).
components: {"diffuse_light": ..., "diffuse_color": ..., "glossy_light": ..., ...}: the
    light passes and their colours; each light is filtered apart and remultiplied.
progress: called with the fraction done (0..1); return False to cancel (raises
    fhdenoise.Error "cancelled").
spp: samples per pixel of the input (0: the Denoiser's spp, else 1).)");

  m.def(
      "denoise_file",
      [](const std::string& path, const std::string& out, py::kwargs kw) {
        io::LoadOptions lo;
        Params params;
        io::OutputOptions oo;
        std::string device;
        bool inPlace = false;
        for (auto [k, v] : kw) {
          const std::string key = py::cast<std::string>(k);
          if (setParam(params, key, v)) continue;
          if (key == "device")
            device = py::str(v).cast<std::string>();
          else if (key == "layout")
            lo.layout = py::cast<std::string>(v);
          else if (key == "guides")
            lo.guides = py::cast<std::string>(v) == "denoising" ? io::Guides::Denoising
                                                                : io::Guides::Primary;
          else if (key == "maps")
            lo.maps = py::cast<std::map<std::string, std::string>>(v);
          else if (key == "view_layer")
            lo.viewLayers = py::isinstance<py::str>(v)
                                ? std::vector<std::string>{py::cast<std::string>(v)}
                                : py::cast<std::vector<std::string>>(v);
          else if (key == "passthrough")
            oo.passthrough = py::cast<bool>(v);
          else if (key == "write_components")
            oo.components = py::cast<bool>(v);
          else if (key == "in_place")
            inPlace = py::cast<bool>(v);
          else
            unknownKeyword(key, {"device", "layout", "guides", "maps", "view_layer", "passthrough",
                                 "write_components", "in_place"});
        }
        validateParams(params);
        if (!inPlace && io::sameFile(path, out))
          throw Error(ErrorCode::InvalidArgument, out + " is the input " + path +
                                                      ": refusing to overwrite it (in_place=True "
                                                      "replaces it)");
        io::checkWritable(out);
        py::gil_scoped_release nogil;
        const io::LoadedFile l = io::loadFile(path, lo);
        const DeviceInfo dev = selectDevice(device);
        Denoiser dn(dev);
        std::vector<Result> results(l.views.size());
        std::vector<io::ViewResult> written;
        for (std::size_t k = 0; k < l.views.size(); ++k) {
          const Params p = io::paramsFor(params, l.views[k].binding);
          dn.setParams(p);
          dn.commit();
          results[k] = dn.execute(l.views[k].stack);
          written.push_back({&l.views[k], &results[k].beauty, &results[k], p.describe()});
        }
        oo.device = dev.name;
        io::writeDenoised(l, written, oo, out);
      },
      py::arg("path"), py::arg("out"),
      R"(Denoises an EXR file as the command line does: every view layer (or view_layer=NAME or
a list), each beauty written back under its own channel names, every other layer passed
through. Keywords: the Denoiser's parameters, and device, layout="auto", guides="primary",
maps={"albedo": "DiffCol"}, view_layer, passthrough=True, write_components=False,
in_place=False (an out that is the input is refused without it).)");
}
