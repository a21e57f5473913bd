// The parts of the speclink module, each adding its functions and classes to the module.
#pragma once

#include <pybind11/pybind11.h>

namespace speclink::python {

namespace py = pybind11;

void bind_cloud(py::module_& m);   // Cloud, read_cloud, estimate_normals, KdTree
void bind_scene(py::module_& m);   // Scene, load_scene, connect
void bind_render(py::module_& m);  // render

}  // namespace speclink::python
