#pragma once
// Python value <-> option field, strictly (shared by the steady and the ramp options): a wrong type
// is a ConfigError naming the option.
#include <climits>
#include <string>
#include <type_traits>
#include <vector>

#include "conversions.hpp"
#include "gearcore/simulation_option_fields.hpp"

namespace gearcore::bindings {

template <class T>
struct is_enum_with_names : std::false_type {};
template <>
struct is_enum_with_names<IntegratorMethod> : std::true_type {};
template <>
struct is_enum_with_names<NonlinearSolverKind> : std::true_type {};
template <>
struct is_enum_with_names<OperatingParameter> : std::true_type {};

// Python value -> field, strictly; ConfigError naming the option otherwise.
template <class T>
void assign(const std::string& name, T& out, py::handle v) {
  if constexpr (std::is_same_v<T, bool>) {
    if (!is_bool(v)) wrong_type(name, "True or False", v);
    out = v.cast<bool>();
  } else if constexpr (std::is_same_v<T, int>) {
    out = static_cast<int>(to_integer(name, v, INT_MIN, INT_MAX));
  } else if constexpr (std::is_same_v<T, long>) {
    out = static_cast<long>(to_integer(name, v, LONG_MIN, LONG_MAX));
  } else if constexpr (std::is_same_v<T, double>) {
    out = to_number(name, v);
  } else if constexpr (std::is_same_v<T, std::vector<double>>) {
    out = to_numbers(name, v);
  } else {
    static_assert(is_enum_with_names<T>::value, "an option type without a conversion");
    if (!PyUnicode_Check(v.ptr())) wrong_type(name, "a string", v);
    out = enum_from_string<T>(name, v.cast<std::string>());
  }
}

template <class T>
py::object to_python(const T& value) {
  if constexpr (is_enum_with_names<T>::value) return py::str(enum_to_string(value));
  else return py::cast(value);
}

}  // namespace gearcore::bindings
