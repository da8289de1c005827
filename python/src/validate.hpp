// The checks of the arguments bound functions take, one per kind of argument, shared by every
// function that takes that kind, so that siblings refuse the same values with the same words:
// each message names the argument, what was received (the value, or its type and shape) and what
// was expected. They run before the C++ code sees the value: nothing out of range reaches it.
//
//   kind                      validator           taken by
//   cause beliefs (batched)   belief_rows         forward, risk_gradient
//   one distribution          probability_row     attribute_risk, cause_given_*, fmea_ranking
//   non-negative weights      weight_vector       simulate_events(cause_weights)
//   table-shaped arrays       table_array         Tables.replace (values: Tables::check)
//   indices                   index_argument      VecEnv.agent_infos/render_ascii, World.reset
//   modes and effects         node_argument       cause_given_*, mode_given_effect
//   ids >= 0                  count_argument      VecEnv.episode_seed
//   tolerances                tolerance_argument  Graph.validate, Tables.check, *_event_log
//   digits                    precision_argument  Tables.to_text
//   worksheet rows            ranking_rows        format_ranking
//   actions                   action_span         VecEnv.step, World.step
//   event index columns       index_column        calibrate / OnlineCalibrator.add (dict form)
//
// Errors are std::invalid_argument (ValueError in Python, module.cpp).
#pragma once

#include "fmea/semantics/inference.hpp"
#include "fmea/semantics/tables.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace fmea::python {

namespace py = pybind11;

// The tolerance on |sum - 1| of a distribution given as an argument: that of the C++ readers
// (EventLogOptions::belief_tolerance, ValidateOptions::row_sum_tolerance).
inline constexpr double kRowSumTolerance = 1e-6;

// ---- Words for messages ----

// The type of `value` as Python names it: "float", "str", "numpy.float64",
// "fmeanet._fmeanet.Event".
std::string type_name(const py::handle& value);
// repr(value), cut to 80 characters (an array's repr can be long).
std::string value_text(const py::handle& value);
// The shortest text that reads back as `v` (1e-09, 0.1, nan), unlike std::to_string's 0.000000.
std::string number_text(double v);
// "(2, 3)", "(6,)".
std::string shape_text(const py::array& a);

// ---- Arrays of numbers ----

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// `value` as a C-ordered float64 array: any array or nested sequence of integers or floats (a
// NumPy array of another numeric dtype is converted). Strings, objects, bools and complex numbers
// are refused; `expected` says what the argument is ("an array of shape (n, 6)").
DoubleArray number_array(const py::handle& value, const std::string& name,
                         const std::string& expected);

// Cause beliefs: shape (n, k) or (k,) (a batch of one); every row a distribution over the k
// causes (finite entries >= 0 summing to 1 within kRowSumTolerance). An empty batch (0, k) is
// allowed.
semantics::Matrix belief_rows(const py::handle& value, int k, const char* name);
// One distribution over k outcomes: shape (k,), finite entries >= 0 summing to 1.
semantics::Vector probability_row(const py::handle& value, int k, const char* name);
// Relative weights of k outcomes: shape (k,), finite entries >= 0 with a positive sum.
semantics::Vector weight_vector(const py::handle& value, int k, const char* name);
// A table of the tables' shape: (rows, cols), or (rows,) for a vector (cols < 0). Only the shape
// and the type are checked here; the values are Tables::check's.
semantics::Matrix table_array(const py::handle& value, Eigen::Index rows, Eigen::Index cols,
                              const char* name);

// ---- Integers ----

// An integer argument: a Python int or NumPy integer (anything with __index__ but a bool).
// Floats, even 2.0, strings and bools are refused, as Discrete.contains and NumPy indexing do.
long long integer_argument(const py::handle& value, const char* name, const std::string& expected);
// An index into `count` things: 0 <= i < count.
int index_argument(const py::handle& value, std::size_t count, const char* name);
// An id or count >= 0 without an upper bound (an episode id).
std::int64_t count_argument(const py::handle& value, const char* name);
// A mode or effect: its index, or its id in `ids`; `kind` is "mode" or "effect".
int node_argument(const py::handle& value, const std::vector<std::string>& ids, const char* kind);

// ---- Scalars ----

// A tolerance: semantics::is_valid_tolerance, finite and in [0, 1) like the C++ options (NaN would
// make every comparison false, a negative one refuse all, 1 accept a row of zeros).
double tolerance_argument(double value, const char* name);
// Digits after the decimal point of a formatted table: 0..17 (a double holds 17 significant ones).
int precision_argument(int value, const char* name);

// ---- Composite arguments ----

// Worksheet rows (fmea_ranking) for `tables`: every cause, mode and effect index inside them, so
// that rows of other, larger tables are refused instead of read out of range.
void ranking_rows(const semantics::Tables& tables, const std::vector<semantics::FmeaRow>& rows,
                  const char* name);

// Actions as the C++ int span: an integer array (or a list or scalar NumPy makes one of) of any
// shape; the count and the values 0..4 are checked by the C++ step, which names env and agent.
// int32 C-contiguous input is used in place, anything else converted into `scratch`; values
// outside int are refused here so that they cannot wrap into 0..4.
std::span<const int> action_span(const py::handle& actions, std::vector<int>& scratch);

// Event index column `name` ("cause", "mode", ...): a 1-D integer array of length n (n < 0: any
// length) whose values are indices or -1, as int64.
py::array_t<long long> index_column(const py::handle& value, const std::string& name,
                                    py::ssize_t n);

}  // namespace fmea::python
