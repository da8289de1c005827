// Shared pieces of the fmeanet Python module: NumPy views of C++ buffers, the one-call-at-a-time
// rule of the objects that are not thread-safe, and the registration functions of each layer (one
// translation unit per layer keeps the pybind11 compile bounded). The argument checks are in
// validate.hpp.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <atomic>
#include <cstddef>
#include <span>
#include <stdexcept>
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

// The thread rule of the bound objects that are not thread-safe, as their C++ classes are not
// (OnlineCalibrator, VecEnv, World): one call at a time. The GIL alone does not give that: a call
// that releases it (update, step) runs beside whatever another thread calls on the same object,
// and any call that runs Python code (a conversion, json.dumps) can be interrupted by another
// thread. So every bound method holds a Use for its length, and a call that finds the object in
// use raises RuntimeError instead of racing on the C++ state. The flag is also where an object
// that can be closed (the envs) records it: a call after close() raises RuntimeError too.
//
// Errors are std::logic_error: misuse, RuntimeError in Python (module.cpp).
class ExclusiveUse {
 public:
  // `type` names the object in messages ("VecEnv").
  explicit ExclusiveUse(const char* type) : type_(type) {}

  // Held by one bound call; `what` names it in messages ("VecEnv.step").
  class Use {
   public:
    enum class AfterClose { kRefused, kAllowed };
    Use(ExclusiveUse& owner, const char* what, AfterClose after_close = AfterClose::kRefused)
        : owner_(owner) {
      if (owner_.busy_.exchange(true, std::memory_order_acquire)) {
        throw std::logic_error(std::string(what) + ": this " + owner_.type_ +
                               " is being used by another thread; it is not thread-safe, use one "
                               "per thread");
      }
      if (owner_.closed_ && after_close == AfterClose::kRefused) {
        owner_.busy_.store(false, std::memory_order_release);
        throw std::logic_error(std::string(what) + ": this " + owner_.type_ +
                               " is closed (close() was called)");
      }
    }
    ~Use() { owner_.busy_.store(false, std::memory_order_release); }
    Use(const Use&) = delete;
    Use& operator=(const Use&) = delete;

    // Marks the object closed: every later call but close() raises.
    void close() { owner_.closed_ = true; }

   private:
    ExclusiveUse& owner_;
  };

 private:
  const char* type_;
  std::atomic<bool> busy_{false};
  bool closed_ = false;  // written and read only under busy_
};

void register_semantics(py::module_& m);
void register_solvers(py::module_& m);
void register_env(py::module_& m);

}  // namespace fmea::python
