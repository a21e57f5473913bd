// numpy arrays in and out of the speclink module.
//
// In: point arrays are checked (an ndarray or something numpy.asarray takes, real numbers, shape
// (N, 3), finite) and copied into the library's own vectors, which is the layout the library
// needs; strided and Fortran-ordered arrays are read through their strides, other real dtypes
// are converted. Every failure is a Python TypeError or ValueError naming the argument.
// Out: a vector the library returned is handed to numpy without a copy (the array owns it
// through a capsule); arrays of a Cloud's data are read-only views that keep the Cloud alive.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

namespace speclink::python {

namespace py = pybind11;

// An (N, 3) array of real numbers (or a single point, shape (3,), when single_ok; then *single
// is set) copied into doubles. Throws TypeError for non-arrays and non-real dtypes, ValueError
// for other shapes, for an empty array unless empty_ok, and for a non-finite coordinate
// (naming its row).
std::vector<glm::dvec3> points_from(py::handle object, const char* name, bool empty_ok = false,
                                    bool single_ok = false, bool* single = nullptr);

// A (3,)-like sequence of finite numbers.
glm::dvec3 point_from(py::handle object, const char* name);
// The same for a point that is traced: also within +-kMaxCoordinate (geometry/hit_record.h).
glm::dvec3 position_from(py::handle object, const char* name);

// A whole number (a Python or numpy integer, not a bool) in [lo, hi]: TypeError naming `name`
// for other types, ValueError out of range.
long whole_from(py::handle object, const char* name, long lo, long hi);

// Hands a vector to numpy, shape `shape` of element type E; T must be a whole number of Es
// (glm::vec3 -> 3 floats).
template <class E, class T>
py::array give(std::vector<T>&& values, std::vector<py::ssize_t> shape) {
  static_assert(sizeof(T) % sizeof(E) == 0, "T must be made of Es");
  auto* owned = new std::vector<T>(std::move(values));
  py::capsule owner(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<E>(std::move(shape), reinterpret_cast<E*>(owned->data()), owner);
}

// A read-only view of `data` (element type E, C order) that keeps `base` alive.
template <class E>
py::array view(const void* data, std::vector<py::ssize_t> shape, py::handle base) {
  py::array_t<E> a(std::move(shape), static_cast<const E*>(data), base);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

}  // namespace speclink::python
