// The compiled part of `import speclink` (speclink._speclink); python/speclink/__init__.py is the
// layer users call. Library exceptions become Python exceptions with the library's message,
// the one the CLI prints after "speclink COMMAND: ":
//   speclink::FileError -> speclink.FileError (attributes file, where, message)
//   speclink::Error     -> speclink.Error (a RuntimeError)
//   std::invalid_argument -> ValueError, std::bad_alloc -> MemoryError (pybind11's own).
#include <pybind11/pybind11.h>

#include <exception>

#include "bindings.h"
#include "speclink/core/error.h"
#include "speclink/io/pcl_module.h"

namespace py = pybind11;

PYBIND11_MODULE(_speclink, m) {
  m.doc() = "speclink's C++ library (use the speclink package, which wraps this module)";
  m.attr("__version__") = "0.1.0";
  // PCL's module (reading PCD files) is the build tree's, which built this module.
  speclink::pcl_module::add_search_path(SPECLINK_PCL_MODULE_PATH);

  // Held for the life of the process (never released: a static py::object would be released
  // after the interpreter has gone).
  static auto* error = new py::exception<speclink::Error>(m, "Error", PyExc_RuntimeError);
  static auto* file_error = new py::exception<speclink::FileError>(m, "FileError", error->ptr());
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const speclink::FileError& e) {
      py::object x = py::reinterpret_borrow<py::object>(file_error->ptr())(e.what());
      x.attr("file") = e.file();
      x.attr("where") = e.where();
      x.attr("message") = e.message();
      PyErr_SetObject(file_error->ptr(), x.ptr());
    } catch (const speclink::Error& e) {
      (*error)(e.what());
    }
  });

  speclink::python::bind_cloud(m);
  speclink::python::bind_scene(m);
  speclink::python::bind_render(m);
}
