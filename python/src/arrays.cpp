#include "arrays.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include "speclink/geometry/hit_record.h"

namespace speclink::python {
namespace {

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t d = 0; d < a.ndim(); ++d) {
    if (d) s += ", ";
    s += std::to_string(a.shape(d));
  }
  return s + (a.ndim() == 1 ? ",)" : ")");
}

std::string dtype_text(const py::array& a) { return py::str(a.dtype()).cast<std::string>(); }

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// An ndarray of real numbers (numpy.asarray of anything else), float64 unless it already is.
py::array real_array(py::handle object, const char* name) {
  py::array a;
  if (py::isinstance<py::array>(object)) {
    a = py::reinterpret_borrow<py::array>(object);
  } else {
    try {
      a = py::module_::import("numpy").attr("asarray")(object);
    } catch (const py::error_already_set&) {
      throw py::type_error(std::string(name) + ": expected an array of shape (N, 3), got " +
                           py::str(py::type::handle_of(object)).cast<std::string>());
    }
  }
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::type_error(std::string(name) +
                         ": expected real numbers (a float or integer dtype), " + "got dtype " +
                         dtype_text(a));
  // Native-order float64 is read in place; anything else (float32, integers, a byte-swapped
  // '>f8') is converted to it first (a copy).
  if (py::array_t<double>::check_(a)) return a;
  return py::array_t<double>::ensure(a);
}

}  // namespace

std::vector<glm::dvec3> points_from(py::handle object, const char* name, bool empty_ok,
                                    bool single_ok, bool* single) {
  const py::array a = real_array(object, name);
  const bool one = single_ok && a.ndim() == 1 && a.shape(0) == 3;
  if (single) *single = one;
  if (!one && (a.ndim() != 2 || a.shape(1) != 3))
    throw py::value_error(std::string(name) + ": expected shape (N, 3)" +
                          (single_ok ? " or (3,)" : "") + ", got " + shape_text(a));
  const std::size_t n = one ? 1 : std::size_t(a.shape(0));
  if (n == 0 && !empty_ok)
    throw py::value_error(std::string(name) + ": no points (shape " + shape_text(a) + ")");
  // Rows and columns through the strides: C, Fortran and sliced arrays alike, no copy first.
  const auto* base = static_cast<const char*>(a.data());
  const py::ssize_t row_stride = one ? 0 : a.strides(0);
  const py::ssize_t col_stride = one ? a.strides(0) : a.strides(1);
  std::vector<glm::dvec3> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const char* row = base + py::ssize_t(i) * row_stride;
    for (int c = 0; c < 3; ++c) std::memcpy(&out[i][c], row + c * col_stride, sizeof(double));
    if (!(std::isfinite(out[i].x) && std::isfinite(out[i].y) && std::isfinite(out[i].z)))
      throw py::value_error(
          std::string(name) + ": " + (one ? "" : "row " + std::to_string(i) + " is ") + "(" +
          number_text(out[i].x) + ", " + number_text(out[i].y) + ", " + number_text(out[i].z) +
          "): coordinates must be finite" +
          (one ? "" : " (drop such rows with points[np.isfinite(points).all(axis=1)])"));
  }
  return out;
}

glm::dvec3 point_from(py::handle object, const char* name) {
  const py::array a = real_array(object, name);
  if (a.ndim() != 1 || a.shape(0) != 3)
    throw py::value_error(std::string(name) + ": expected 3 numbers (x, y, z), got shape " +
                          shape_text(a));
  return points_from(a, name, false, true)[0];
}

glm::dvec3 position_from(py::handle object, const char* name) {
  const glm::dvec3 p = point_from(object, name);
  if (!within_coordinate_range(p))
    throw py::value_error(std::string(name) + ": beyond " + kCoordinateRangeText);
  return p;
}

long whole_from(py::handle object, const char* name, long lo, long hi) {
  const bool integer = !py::isinstance<py::bool_>(object) &&
                       (py::isinstance<py::int_>(object) ||
                        py::isinstance(object, py::module_::import("numpy").attr("integer")));
  if (!integer)
    throw py::type_error(std::string(name) + ": expected a whole number, got " +
                         py::repr(object).cast<std::string>());
  const py::int_ v(py::reinterpret_borrow<py::object>(object));
  const py::int_ low(lo), high(hi);
  const int below = PyObject_RichCompareBool(v.ptr(), low.ptr(), Py_LT);
  const int above = PyObject_RichCompareBool(v.ptr(), high.ptr(), Py_GT);
  if (below < 0 || above < 0) throw py::error_already_set();
  if (below || above)
    throw py::value_error(std::string(name) + ": " + py::repr(v).cast<std::string>() +
                          ", expected " + std::to_string(lo) + " .. " + std::to_string(hi));
  return v.cast<long>();
}

}  // namespace speclink::python
