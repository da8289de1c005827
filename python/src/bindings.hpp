// Shared pieces of the fmeanet Python module: NumPy views of C++ buffers and the registration
// functions of each layer (one translation unit per layer keeps the pybind11 compile bounded).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace fmea::python {

namespace py = pybind11;

// A read-only NumPy array over `size` elements at `data` with C-order `shape`, owned by `base`
// (the Python object, or a capsule, that keeps the buffer alive). No copy is made.
template <typename T>
py::array readonly_view(const T* data, const std::vector<py::ssize_t>& shape, py::handle base) {
  std::vector<py::ssize_t> strides(shape.size());
  py::ssize_t stride = sizeof(T);
  for (std::size_t i = shape.size(); i-- > 0;) {
    strides[i] = stride;
    stride *= shape[i];
  }
  py::array a(py::dtype::of<T>(), shape, strides, data, base);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

// The same over a span whose size must equal the product of `shape`.
template <typename T>
py::array readonly_view(std::span<const T> s, const std::vector<py::ssize_t>& shape,
                        py::handle base) {
  return readonly_view(s.data(), shape, base);
}

// json.dumps of a Python value (dicts of config fields, events as dicts); NumPy scalars and
// arrays are written as the numbers and lists they hold.
inline std::string json_dumps(const py::handle& value) {
  const py::object dumps = py::module_::import("json").attr("dumps");
  const py::cpp_function numpy_values([](const py::handle& o) -> py::object {
    if (py::hasattr(o, "tolist")) return o.attr("tolist")();
    throw py::type_error("Object of type " + py::str(py::type::handle_of(o)).cast<std::string>() +
                         " is not JSON serializable");
  });
  return dumps(value, py::arg("default") = numpy_values).cast<std::string>();
}

void register_semantics(py::module_& m);
void register_solvers(py::module_& m);
void register_env(py::module_& m);

}  // namespace fmea::python
