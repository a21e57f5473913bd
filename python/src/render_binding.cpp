// speclink.render: the scene's camera view as a float32 (H, W, 3) linear-RGB array. A thin layer
// over render() (render/integrator.h) that sets only samples, seed, caustics, light_paths,
// environment_paths, the scene's environment and the image size, with the checks of `speclink
// render`; and speclink.write_exr / read_exr, the CLI's OpenEXR files (render/image.h).
//
// Progress: render() reports each finished unit of a phase (photon blocks, then rows) from its
// worker threads; the Python callback gets (phase, done, total) under the GIL. An exception in
// the callback, or Ctrl-C (checked whenever the calling thread finishes a unit), stops the
// render: the progress hook throws, TBB cancels the remaining work and rethrows in the calling
// thread, and the Python error is raised there.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include "arrays.h"
#include "bindings.h"
#include "scene_binding.h"
#include "speclink/connect/search.h"
#include "speclink/core/error.h"
#include "speclink/core/parallel.h"
#include "speclink/io/file_bytes.h"
#include "speclink/render/environment.h"
#include "speclink/render/integrator.h"

namespace speclink::python {
namespace {

// Thrown through render() to stop it; the reason is the Python error kept beside it.
struct Stopped {};

class ProgressHook {
 public:
  explicit ProgressHook(py::object callback)
      : callback_(std::move(callback)), caller_(std::this_thread::get_id()) {}

  void operator()(RenderPhase phase, std::size_t total) {
    const std::size_t done = ++done_[phase == RenderPhase::kRows ? 1 : 0];
    const bool caller = std::this_thread::get_id() == caller_;
    if (callback_.is_none() && !caller) return;  // only the calling thread sees Ctrl-C
    py::gil_scoped_acquire gil;
    if (error_) throw Stopped{};
    try {
      if (caller && PyErr_CheckSignals() != 0) throw py::error_already_set();
      if (!callback_.is_none())
        callback_(phase == RenderPhase::kRows ? "rows" : "light_paths", done, total);
    } catch (py::error_already_set& e) {
      error_.emplace(std::move(e));
      throw Stopped{};
    }
  }

  // Raises the Python error that stopped the render (call with the GIL held).
  [[noreturn]] void raise() {
    py::error_already_set e = std::move(*error_);
    error_.reset();
    throw e;
  }

 private:
  py::object callback_;
  std::thread::id caller_;
  std::atomic<std::size_t> done_[2] = {0, 0};
  std::optional<py::error_already_set> error_;  // guarded by the GIL
};

CausticMethod caustic_method(const std::string& name) {
  for (CausticMethod c : {CausticMethod::kMis, CausticMethod::kConnect, CausticMethod::kPathTrace,
                          CausticMethod::kNone})
    if (to_string(c) == name) return c;
  throw py::value_error("caustics: '" + name +
                        "', expected 'mis', 'connect', 'path-trace' or 'none'");
}

py::array render_scene(const SceneHandle& scene, int samples, std::uint64_t seed,
                       const std::string& caustics, double light_paths, int environment_paths,
                       int light_image_samples, int width, int height, int threads,
                       py::object progress) {
  const World& world = scene.loaded.world;
  RenderOptions options;
  if (samples < 1 || samples > 1'000'000)
    throw py::value_error("samples: " + std::to_string(samples) + ", expected 1 .. 1000000");
  options.samples = samples;
  options.seed = seed;
  options.caustics = caustic_method(caustics);
  if (light_paths != RenderOptions::kAutoLightPaths && !(light_paths >= 0.0 && light_paths <= 1e6))
    throw py::value_error("light_paths: expected 'auto' or a number in [0, 1e6]");
  options.light_paths = light_paths;
  for (const auto& [value, name] : {std::pair{width, "width"}, std::pair{height, "height"}})
    if (value < 0 || value > 16384)
      throw py::value_error(std::string(name) + ": " + std::to_string(value) +
                            ", expected 1 .. 16384 (or None: the scene camera's)");
  if (!progress.is_none() && !PyCallable_Check(progress.ptr()))
    throw py::type_error("progress: expected a callable (phase, done, total) or None");

  if (!world.camera())
    throw Error(scene.name +
                ": no camera to render from (add \"camera\": {\"eye\": ..., "
                "\"look_at\": ...}; see docs/scene-format.md)");
  const Camera camera = with_image_size(*world.camera(), width, height);
  constexpr std::uint64_t kMaxPixels = 8192ull * 8192ull;
  const std::uint64_t pixels = std::uint64_t(camera.width) * std::uint64_t(camera.height);
  if (pixels > kMaxPixels)
    throw py::value_error("the image is " + std::to_string(camera.width) + " x " +
                          std::to_string(camera.height) + " = " + grouped(pixels) +
                          " pixels, more than speclink renders (" + grouped(kMaxPixels) +
                          ", 8192 x 8192); lower width / height");
  // The scene's environment (sky or map; a map's file is read here), as `speclink render`.
  if (scene.loaded.environment) {
    py::gil_scoped_release release;
    options.environment = make_environment(*scene.loaded.environment);
  }
  if (environment_paths < 1 || environment_paths > 1024)
    throw py::value_error("environment_paths: " + std::to_string(environment_paths) +
                          ", expected 1 .. 1024");
  options.environment_paths = environment_paths;
  if (light_image_samples < 0 || light_image_samples > 65536)
    throw py::value_error("light_image_samples: " + std::to_string(light_image_samples) +
                          ", expected 0 .. 65536");
  options.light_image_samples = light_image_samples;
  // As `speclink render`: no caustic work where no chain can exist (an environment's caustics
  // need casters only).
  if (default_casters(world, TraceOptions{}).empty() ||
      (world.lights().empty() && !options.environment))
    options.caustics = CausticMethod::kNone;

  ProgressHook hook(progress);
  Image image;
  bool stopped = false;
  {
    py::gil_scoped_release release;
    const ThreadLimit limit(threads);
    try {
      image = render(world, camera, options, nullptr,
                     [&](RenderPhase phase, std::size_t total) { hook(phase, total); });
    } catch (const Stopped&) {
      stopped = true;
    }
  }
  if (stopped) hook.raise();
  const py::ssize_t h = image.height, w = image.width;
  return give<float>(std::move(image.pixels), {h, w, 3});
}

// An (H, W, 3) array of real numbers as an Image (float32 linear RGB).
Image image_from(py::handle object) {
  if (!py::isinstance<py::array>(object))
    throw py::type_error("image: expected a numpy array of shape (H, W, 3)");
  const auto a = py::reinterpret_borrow<py::array>(object);
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::type_error("image: expected real numbers, got dtype " +
                         py::str(a.dtype()).cast<std::string>());
  if (a.ndim() != 3 || a.shape(2) != 3 || a.shape(0) < 1 || a.shape(1) < 1 || a.shape(0) > 16384 ||
      a.shape(1) > 16384)
    throw py::value_error("image: expected shape (H, W, 3) with 1 <= H, W <= 16384");
  const auto f = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
  Image image(int(f.shape(1)), int(f.shape(0)));
  std::memcpy(image.pixels.data(), f.data(), image.pixels.size() * sizeof(glm::vec3));
  // NaN, inf, or a value beyond float's range (inf once stored): refused, naming the pixel.
  for (std::size_t i = 0; i < image.pixels.size(); ++i) {
    const glm::vec3 v = image.pixels[i];
    if (!(std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z)))
      throw py::value_error("image: pixel (row " + std::to_string(i / std::size_t(image.width)) +
                            ", column " + std::to_string(i % std::size_t(image.width)) +
                            ") is not finite in float32 (NaN, inf or beyond 3.4e38)");
  }
  return image;
}

}  // namespace

void bind_render(py::module_& m) {
  m.def(
      "write_exr",
      [](const std::string& path, py::handle image) {
        const Image im = image_from(image);
        py::gil_scoped_release release;
        // A temporary beside `path`, renamed over it once whole: a failed write leaves nothing.
        write_atomically(path, [&](const std::filesystem::path& temp) { write_exr(temp, im); });
      },
      py::arg("path"), py::arg("image"));
  m.def(
      "read_exr",
      [](const std::string& path) {
        Image im;
        {
          py::gil_scoped_release release;
          im = read_exr(path);
        }
        const py::ssize_t h = im.height, w = im.width;
        return give<float>(std::move(im.pixels), {h, w, 3});
      },
      py::arg("path"));
  m.def("render", &render_scene, py::arg("scene"), py::arg("samples"), py::arg("seed"),
        py::arg("caustics"), py::arg("light_paths"), py::arg("environment_paths"),
        py::arg("light_image_samples"), py::arg("width"), py::arg("height"), py::arg("threads"),
        py::arg("progress"));
  const RenderOptions d;
  py::dict defaults;
  defaults["samples"] = d.samples;
  defaults["seed"] = d.seed;
  defaults["caustics"] = std::string(to_string(d.caustics));
  defaults["light_paths"] = d.light_paths;
  defaults["environment_paths"] = d.environment_paths;
  defaults["light_image_samples"] = d.light_image_samples;
  m.attr("render_defaults") = defaults;
  m.attr("auto_light_paths") = RenderOptions::kAutoLightPaths;
}

}  // namespace speclink::python
