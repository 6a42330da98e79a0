#pragma once
// Strict Python -> C++ conversions shared by the bindings: a wrong type is a ConfigError (ValueError
// in Python) naming the field, never a silent conversion ("1e3" is not a speed, True is not a count).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <climits>
#include <string>
#include <utility>
#include <vector>

#include "gearcore/errors.hpp"

namespace gearcore::bindings {

namespace py = pybind11;

[[noreturn]] inline void wrong_type(const std::string& name, const char* expected, py::handle value) {
  throw ConfigError(name + ": expected " + expected + ", got " + py::repr(value).cast<std::string>() + " (" +
                    py::type::of(value).attr("__name__").cast<std::string>() + ")");
}

inline bool is_bool(py::handle v) {
  return PyBool_Check(v.ptr()) || py::type::of(v).attr("__name__").cast<std::string>() == "bool_";
}

// A real number: a Python or numpy float or integer (anything with __float__), not a bool or a string.
inline double to_number(const std::string& name, py::handle v) {
  if (is_bool(v) || !PyNumber_Check(v.ptr())) wrong_type(name, "a number", v);
  const double d = PyFloat_AsDouble(v.ptr());
  if (d == -1.0 && PyErr_Occurred()) {
    PyErr_Clear();
    wrong_type(name, "a real number of reasonable size", v);
  }
  return d;
}

// An integer in [lo, hi]: a Python or numpy integer, not a bool or a float.
inline long long to_integer(const std::string& name, py::handle v, long long lo, long long hi) {
  if (is_bool(v) || !PyIndex_Check(v.ptr())) wrong_type(name, "an integer", v);
  int overflow = 0;
  py::object index = py::reinterpret_steal<py::object>(PyNumber_Index(v.ptr()));
  if (!index) {
    PyErr_Clear();
    wrong_type(name, "an integer", v);
  }
  const long long i = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
  if (overflow != 0 || i < lo || i > hi)
    throw ConfigError(name + ": expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " +
                      py::repr(v).cast<std::string>());
  return i;
}

// A sequence of real numbers (list, tuple, 1-d array); each element as to_number.
inline std::vector<double> to_numbers(const std::string& name, py::handle v) {
  if (PyUnicode_Check(v.ptr()) || PyBytes_Check(v.ptr()) || !PySequence_Check(v.ptr()))
    wrong_type(name, "a sequence of numbers", v);
  std::vector<double> out;
  for (py::handle item : py::reinterpret_borrow<py::sequence>(v))
    out.push_back(to_number(name + "[" + std::to_string(out.size()) + "]", item));
  return out;
}

// Hands a vector's buffer to numpy without copying.
template <class T>
py::array_t<T> to_numpy(std::vector<T>&& v) {
  auto* holder = new std::vector<T>(std::move(v));
  py::capsule owner(holder, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>({static_cast<py::ssize_t>(holder->size())}, {static_cast<py::ssize_t>(sizeof(T))},
                        holder->data(), owner);
}

}  // namespace gearcore::bindings
