// fmeanet._fmeanet: the compiled half of `import fmeanet`. Errors from C++ become Python
// exceptions: a GraphError (a graph that does not validate, a bad graph file) is
// fmeanet.GraphError, a subclass of ValueError; std::invalid_argument and the other
// std::runtime_errors the readers throw for bad input (a bad event line, a missing file) are
// ValueError, with the C++ message as it is but for the bytes a terminal could act on (ESC, BEL,
// text that is not UTF-8), escaped by semantics::printable as the command line does.
#include "bindings.hpp"

#include "fmea/semantics/graph.hpp"
#include "fmea/semantics/printable.hpp"

#include <stdexcept>
#include <string>

namespace py = pybind11;

namespace {

std::string message(const std::exception& e) { return fmea::semantics::printable(e.what()); }

}  // namespace

PYBIND11_MODULE(_fmeanet, m) {
  m.doc() = "fmeanet: differentiable FMEA semantics, calibration and the hazardous coverage world";
  static py::exception<fmea::semantics::GraphError> graph_error(m, "GraphError", PyExc_ValueError);
  // Translators run newest first: GraphError (a runtime_error) before runtime_error.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const std::out_of_range& e) {
      PyErr_SetString(PyExc_IndexError, message(e).c_str());
    } catch (const std::logic_error& e) {
      // invalid_argument, length_error, domain_error: bad input. Other logic_errors (a step
      // after the episode ended) are misuse: RuntimeError.
      if (dynamic_cast<const std::invalid_argument*>(&e) ||
          dynamic_cast<const std::length_error*>(&e) ||
          dynamic_cast<const std::domain_error*>(&e)) {
        PyErr_SetString(PyExc_ValueError, message(e).c_str());
      } else {
        PyErr_SetString(PyExc_RuntimeError, message(e).c_str());
      }
    } catch (const std::runtime_error& e) {
      PyErr_SetString(PyExc_ValueError, message(e).c_str());
    }
  });
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const fmea::semantics::GraphError& e) {
      graph_error(message(e).c_str());
    }
  });
  fmea::python::register_semantics(m);
  fmea::python::register_solvers(m);
  fmea::python::register_env(m);
}
