#include "validate.hpp"

#include <charconv>
#include <climits>
#include <cmath>
#include <stdexcept>
#include <string>

namespace fmea::python {
namespace {

[[noreturn]] void refuse(const std::string& message) { throw std::invalid_argument(message); }

// What was received, for "expected X, got Y": an array by dtype and shape, anything else by its
// value and type.
std::string received(const py::handle& value) {
  if (py::isinstance<py::array>(value)) {
    const auto a = py::reinterpret_borrow<py::array>(value);
    return "an array of dtype " + py::str(a.dtype()).cast<std::string>() + " and shape " +
           shape_text(a);
  }
  return value_text(value) + " (" + type_name(value) + ")";
}

bool is_bool(const py::handle& value) {
  return PyBool_Check(value.ptr()) ||
         py::isinstance(value, py::module_::import("numpy").attr("bool_"));
}

// Every row of `m` a distribution: finite entries >= 0 summing to 1. `one`: a single row, named
// without a row number.
void check_distributions(const Eigen::Ref<const semantics::Matrix>& m, const char* name, bool one) {
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    const std::string row = one ? "" : std::to_string(r) + ", ";
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      const double x = m(r, c);
      if (!std::isfinite(x) || x < 0.0) {
        refuse(std::string(name) + "[" + row + std::to_string(c) + "] = " + number_text(x) +
               ", expected a finite probability >= 0");
      }
    }
    const double sum = m.row(r).sum();
    if (!(std::abs(sum - 1.0) <= kRowSumTolerance)) {
      refuse(std::string(name) + (one ? "" : " row " + std::to_string(r)) + " sums to " +
             number_text(sum) + ", expected 1 (within " + number_text(kRowSumTolerance) + ")");
    }
  }
}

DoubleArray vector_of(const py::handle& value, int k, const char* name) {
  const std::string shape = "(" + std::to_string(k) + ",)";
  const DoubleArray a = number_array(value, name, "an array of shape " + shape);
  if (a.ndim() != 1 || a.shape(0) != k) {
    refuse(std::string(name) + ": expected shape " + shape + ", got " + shape_text(a));
  }
  return a;
}

}  // namespace

std::string type_name(const py::handle& value) {
  const py::handle type = py::type::handle_of(value);
  const auto module = py::str(type.attr("__module__")).cast<std::string>();
  const auto name = py::str(type.attr("__qualname__")).cast<std::string>();
  return module == "builtins" ? name : module + "." + name;
}

std::string value_text(const py::handle& value) {
  std::string text = py::repr(value).cast<std::string>();
  if (text.size() > 80) text = text.substr(0, 77) + "...";
  return text;
}

std::string number_text(double v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, ec == std::errc() ? end : buf);
}

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

DoubleArray number_array(const py::handle& value, const std::string& name,
                         const std::string& expected) {
  // ensure() makes an array of a nested sequence too (null, error cleared, if NumPy cannot).
  const py::array a = py::array::ensure(value);
  const char kind = a ? a.dtype().kind() : '\0';
  if (kind != 'i' && kind != 'u' && kind != 'f') {
    refuse(name + ": expected " + expected + " of numbers, got " + received(value));
  }
  return DoubleArray::ensure(a);
}

semantics::Matrix belief_rows(const py::handle& value, int k, const char* name) {
  const std::string shape = "(n, " + std::to_string(k) + ") or (" + std::to_string(k) + ",)";
  const DoubleArray a = number_array(value, name, "an array of shape " + shape);
  const bool one = a.ndim() == 1 && a.shape(0) == k;
  const bool batch = a.ndim() == 2 && a.shape(1) == k;
  if (!one && !batch) {
    refuse(std::string(name) + ": expected shape " + shape + ", got " + shape_text(a));
  }
  const Eigen::Map<const semantics::Matrix> m(a.data(), one ? 1 : a.shape(0), k);
  check_distributions(m, name, one);
  return m;
}

semantics::Vector probability_row(const py::handle& value, int k, const char* name) {
  const DoubleArray a = vector_of(value, k, name);
  const Eigen::Map<const semantics::Matrix> m(a.data(), 1, k);
  check_distributions(m, name, true);
  return m.row(0).transpose();
}

semantics::Vector weight_vector(const py::handle& value, int k, const char* name) {
  const DoubleArray a = vector_of(value, k, name);
  const semantics::Vector w = Eigen::Map<const semantics::Vector>(a.data(), k);
  for (int c = 0; c < k; ++c) {
    if (!std::isfinite(w[c]) || w[c] < 0.0) {
      refuse(std::string(name) + "[" + std::to_string(c) + "] = " + number_text(w[c]) +
             ", expected a finite weight >= 0");
    }
  }
  if (!(w.sum() > 0.0)) refuse(std::string(name) + " sums to 0, expected a positive sum");
  return w;
}

semantics::Matrix table_array(const py::handle& value, Eigen::Index rows, Eigen::Index cols,
                              const char* name) {
  const std::string shape =
      "(" + std::to_string(rows) + (cols < 0 ? ",)" : ", " + std::to_string(cols) + ")");
  const DoubleArray a = number_array(value, name, "an array of shape " + shape);
  const bool fits = cols < 0 ? a.ndim() == 1 && a.shape(0) == rows
                             : a.ndim() == 2 && a.shape(0) == rows && a.shape(1) == cols;
  if (!fits) refuse(std::string(name) + ": expected shape " + shape + ", got " + shape_text(a));
  return Eigen::Map<const semantics::Matrix>(a.data(), rows, cols < 0 ? 1 : cols);
}

long long integer_argument(const py::handle& value, const char* name, const std::string& expected) {
  const std::string refused = std::string(name) + " = " + value_text(value) + " (" +
                              type_name(value) + "), expected " + expected;
  if (is_bool(value) || !PyIndex_Check(value.ptr())) refuse(refused);
  // __index__ may still fail (a NumPy array that is not an integer scalar).
  const auto index = py::reinterpret_steal<py::object>(PyNumber_Index(value.ptr()));
  if (!index) {
    PyErr_Clear();
    refuse(refused);
  }
  int overflow = 0;
  const long long v = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
  if (overflow != 0)
    refuse(std::string(name) + " = " + value_text(value) + ", expected " + expected);
  return v;
}

int index_argument(const py::handle& value, std::size_t count, const char* name) {
  const std::string expected = count == 0 ? "an index, but there is nothing to index"
                                          : "an index 0.." + std::to_string(count - 1);
  const long long i = integer_argument(value, name, expected);
  if (i < 0 || static_cast<unsigned long long>(i) >= count) {
    refuse(std::string(name) + " = " + std::to_string(i) + ", expected " + expected);
  }
  return static_cast<int>(i);
}

std::int64_t count_argument(const py::handle& value, const char* name) {
  const long long v = integer_argument(value, name, "an integer >= 0");
  if (v < 0) refuse(std::string(name) + " = " + std::to_string(v) + ", expected an integer >= 0");
  return v;
}

int node_argument(const py::handle& value, const std::vector<std::string>& ids, const char* kind) {
  if (py::isinstance<py::str>(value)) {
    const auto id = value.cast<std::string>();
    for (std::size_t i = 0; i < ids.size(); ++i) {
      if (ids[i] == id) return static_cast<int>(i);
    }
    std::string known;
    for (const auto& k : ids) known += (known.empty() ? "" : ", ") + k;
    refuse(std::string("unknown ") + kind + " '" + id + "', expected one of " + known);
  }
  const std::string a_kind = (kind[0] == 'e' ? "an " : "a ") + std::string(kind);
  const std::string expected =
      ids.empty()
          ? a_kind + ", but these tables have none"
          : a_kind + " index 0.." + std::to_string(ids.size() - 1) + " or " + a_kind + " id";
  const long long i = integer_argument(value, kind, expected);
  if (i < 0 || static_cast<unsigned long long>(i) >= ids.size()) {
    refuse(std::string(kind) + " = " + std::to_string(i) + ", expected " + expected);
  }
  return static_cast<int>(i);
}

double tolerance_argument(double value, const char* name) {
  if (std::string error; !semantics::is_valid_tolerance(value, name, &error)) refuse(error);
  return value;
}

int precision_argument(int value, const char* name) {
  if (value < 0 || value > 17) {
    refuse(std::string(name) + " = " + std::to_string(value) +
           ", expected 0..17 digits after the decimal point");
  }
  return value;
}

void ranking_rows(const semantics::Tables& tables, const std::vector<semantics::FmeaRow>& rows,
                  const char* name) {
  auto check = [&](std::size_t i, const char* field, int v, int count) {
    if (v < 0 || v >= count) {
      refuse(std::string(name) + "[" + std::to_string(i) + "]." + field + " = " +
             std::to_string(v) + ", expected 0.." + std::to_string(count - 1) +
             " (these rows are not of tables '" + tables.schema.name + "')");
    }
  };
  for (std::size_t i = 0; i < rows.size(); ++i) {
    check(i, "cause", rows[i].cause, tables.num_causes());
    check(i, "mode", rows[i].mode, tables.num_modes());
    check(i, "effect", rows[i].effect, tables.num_effects());
  }
}

std::span<const int> action_span(const py::handle& actions, std::vector<int>& scratch) {
  const py::array a = py::array::ensure(actions);
  const char kind = a ? a.dtype().kind() : '\0';
  if (kind != 'i' && kind != 'u') {
    std::string got = received(actions);
    if (kind == 'f' && a.size() > 0) {
      // Name a value: a float action is refused even when integral, as Discrete.contains does.
      const auto f = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
      got += " (element 0 = " + number_text(f.data()[0]) + ")";
    }
    refuse("actions: expected an integer array (values 0..4), got " + got);
  }
  // In place only when `actions` itself is the array: an array made here dies on return.
  if (a.ptr() == actions.ptr() && a.dtype().is(py::dtype::of<int>()) &&
      (a.flags() & py::array::c_style) == py::array::c_style) {
    return {static_cast<const int*>(a.data()), static_cast<std::size_t>(a.size())};
  }
  scratch.resize(static_cast<std::size_t>(a.size()));
  auto out_of_int = [](py::ssize_t i, const std::string& v) {
    refuse("actions: element " + std::to_string(i) + " = " + v +
           ", expected 0..4 (up, down, left, right, stay)");
  };
  // Unsigned values are read as unsigned: 2**64 - 1 must not become -1.
  if (kind == 'u') {
    const auto u =
        py::array_t<unsigned long long, py::array::c_style | py::array::forcecast>::ensure(a);
    for (py::ssize_t i = 0; i < u.size(); ++i) {
      if (u.data()[i] > INT_MAX) out_of_int(i, std::to_string(u.data()[i]));
      scratch[static_cast<std::size_t>(i)] = static_cast<int>(u.data()[i]);
    }
  } else {
    const auto s = py::array_t<long long, py::array::c_style | py::array::forcecast>::ensure(a);
    for (py::ssize_t i = 0; i < s.size(); ++i) {
      if (s.data()[i] < INT_MIN || s.data()[i] > INT_MAX) {
        out_of_int(i, std::to_string(s.data()[i]));
      }
      scratch[static_cast<std::size_t>(i)] = static_cast<int>(s.data()[i]);
    }
  }
  return scratch;
}

py::array_t<long long> index_column(const py::handle& value, const std::string& name,
                                    py::ssize_t n) {
  const std::string column = "events[\"" + name + "\"]";
  const py::array a = py::array::ensure(value);
  const char kind = a ? a.dtype().kind() : '\0';
  if ((kind != 'i' && kind != 'u') || a.ndim() != 1 || (n >= 0 && a.shape(0) != n)) {
    refuse(column + ": expected a 1-D integer array" +
           (n >= 0 ? " of the length of events[\"cause\"] (" + std::to_string(n) + ")" : "") +
           ", got " + received(value));
  }
  auto bad = [&](py::ssize_t i, const std::string& v) {
    refuse(column + "[" + std::to_string(i) + "] = " + v + ", expected an index or -1");
  };
  if (kind == 'u') {
    const auto u =
        py::array_t<unsigned long long, py::array::c_style | py::array::forcecast>::ensure(a);
    for (py::ssize_t i = 0; i < u.size(); ++i) {
      if (u.data()[i] > INT_MAX) bad(i, std::to_string(u.data()[i]));
    }
  }
  auto s = py::array_t<long long, py::array::c_style | py::array::forcecast>::ensure(a);
  for (py::ssize_t i = 0; i < s.size(); ++i) {
    if (s.data()[i] < -1 || s.data()[i] > INT_MAX) bad(i, std::to_string(s.data()[i]));
  }
  return s;
}

}  // namespace fmea::python
