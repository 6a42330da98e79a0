// SimulationOptions: built from keyword arguments (one dict) and read back, field by field, through
// the one list in gearcore/simulation_option_fields.hpp.
#include <pybind11/stl.h>

#include <climits>
#include <string>
#include <type_traits>
#include <vector>

#include "conversions.hpp"
#include "gearcore/simulation_option_fields.hpp"
#include "option_conversions.hpp"
#include "register.hpp"

namespace gearcore::bindings {

namespace {

// The Python type of a field and, for an enum, its allowed names.
template <class T>
std::pair<const char*, std::vector<std::string>> python_type() {
  if constexpr (std::is_same_v<T, bool>) return {"bool", {}};
  else if constexpr (std::is_integral_v<T>) return {"int", {}};
  else if constexpr (std::is_same_v<T, double>) return {"float", {}};
  else if constexpr (std::is_same_v<T, std::vector<double>>) return {"list[float]", {}};
  else {
    std::vector<std::string> names;
    for (const auto& [n, e] : EnumNames<T>::table) names.emplace_back(n);
    return {"str", names};
  }
}

template <class M>
using member_type = std::remove_reference_t<decltype(std::declval<SimulationOptions&>().*std::declval<M>())>;

std::vector<std::string> option_names() {
  std::vector<std::string> names;
  visit_simulation_option_fields([&](const char* name, auto, const char*) { names.emplace_back(name); });
  return names;
}

void set_option(SimulationOptions& o, const std::string& key, py::handle value) {
  bool found = false;
  visit_simulation_option_fields([&](const char* name, auto member, const char*) {
    if (key == name) {
      assign(name, o.*member, value);
      found = true;
    }
  });
  if (found) return;
  std::string known;
  for (const auto& n : option_names()) known += (known.empty() ? "" : ", ") + n;
  throw ConfigError("unknown solver option '" + key + "'; known: " + known);
}

SimulationOptions options_from(const py::dict& values) {
  SimulationOptions o;
  for (const auto& [key, value] : values) {
    if (!PyUnicode_Check(key.ptr())) wrong_type("solver option name", "a string", key);
    set_option(o, key.cast<std::string>(), value);
  }
  validate(o);
  return o;
}

py::dict options_dict(const SimulationOptions& o) {
  py::dict d;
  visit_simulation_option_fields([&](const char* name, auto member, const char*) { d[name] = to_python(o.*member); });
  return d;
}

py::list option_fields() {
  const SimulationOptions defaults;
  py::list l;
  visit_simulation_option_fields([&](const char* name, auto member, const char* doc) {
    const auto [type, choices] = python_type<member_type<decltype(member)>>();
    py::dict d;
    d["name"] = name;
    d["type"] = type;
    d["choices"] = choices;
    d["default"] = to_python(defaults.*member);
    d["doc"] = doc;
    l.append(d);
  });
  return l;
}

}  // namespace

void register_options(py::module_& m) {
  py::class_<SimulationOptions> cls(m, "SimulationOptions",
                                    "Solver options (C++ SimulationOptions); fields: simulation_option_fields().");
  cls.def(py::init([](const py::kwargs& kw) { return options_from(kw); }),
          "Options from keyword arguments (the others keep their defaults), validated; an unknown name or a "
          "wrong type is a ValueError naming the option.");
  visit_simulation_option_fields([&](const char* name, auto member, const char* doc) {
    cls.def_property(
        name, [member](const SimulationOptions& o) { return to_python(o.*member); },
        [member, name](SimulationOptions& o, py::handle v) { assign(name, o.*member, v); }, doc);
  });
  cls.def("to_dict", &options_dict, "Every option by name.")
      .def("validate", [](const SimulationOptions& o) { validate(o); })
      .def("__repr__",
           [](const SimulationOptions& o) {
             return "SimulationOptions(**" + py::repr(options_dict(o)).cast<std::string>() + ")";
           })
      .def("__eq__", [](const SimulationOptions& a, const SimulationOptions& b) {
        return options_dict(a).equal(options_dict(b));
      })
      .def(py::pickle([](const SimulationOptions& o) { return options_dict(o); },
                      [](const py::dict& d) { return options_from(d); }));
  m.def("simulation_option_names", &option_names, "The names SimulationOptions takes, in declaration order.");
  m.def("simulation_option_fields", &option_fields,
        "One dict per option: name, type (bool, int, float, str, list[float]), choices (of a str), default, doc.");
}

}  // namespace gearcore::bindings
