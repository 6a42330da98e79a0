// simulate_runup, RunupOptions and RunupResult: the ramp path of the core. Options are built from
// keyword arguments through gearcore/runup_fields.hpp; result arrays are numpy views. The GIL is
// released while C++ integrates.
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "conversions.hpp"
#include "gearcore/runup_fields.hpp"
#include "option_conversions.hpp"
#include "register.hpp"
#include "result_views.hpp"

namespace gearcore::bindings {

namespace {

std::vector<std::string> runup_option_names() {
  std::vector<std::string> names;
  visit_runup_option_fields([&](const char* name, auto, const char*) { names.emplace_back(name); });
  return names;
}

RunupOptions runup_options_from(const py::dict& values) {
  RunupOptions o;
  for (const auto& [key, value] : values) {
    if (!PyUnicode_Check(key.ptr())) wrong_type("run-up option name", "a string", key);
    const std::string k = key.cast<std::string>();
    bool found = false;
    visit_runup_option_fields([&](const char* name, auto member, const char*) {
      if (k == name) {
        assign(name, o.*member, value);
        found = true;
      }
    });
    if (!found) {
      std::string known;
      for (const auto& n : runup_option_names()) known += (known.empty() ? "" : ", ") + n;
      throw ConfigError("unknown run-up option '" + k + "'; known: " + known);
    }
  }
  validate(o);
  return o;
}

py::dict runup_options_dict(const RunupOptions& o) {
  py::dict d;
  visit_runup_option_fields([&](const char* name, auto member, const char*) { d[name] = to_python(o.*member); });
  return d;
}

}  // namespace

void register_runup(py::module_& m) {
  py::class_<RunupOptions> opts(m, "RunupOptions", "Options of the ramp path (C++ RunupOptions).");
  opts.def(py::init([](const py::kwargs& kw) { return runup_options_from(kw); }),
           "Options from keyword arguments (the others keep their defaults), validated; an unknown name or a wrong "
           "type is a ValueError naming the option.");
  visit_runup_option_fields([&](const char* name, auto member, const char* doc) {
    opts.def_property_readonly(name, [member](const RunupOptions& o) { return to_python(o.*member); }, doc);
  });
  opts.def("to_dict", &runup_options_dict, "Every option by name.");
  m.def("runup_option_names", &runup_option_names, "The names RunupOptions takes, in declaration order.");

  py::class_<RunupResult> res(m, "RunupResult", "The core's record along a speed profile (C++ RunupResult).");
  visit_runup_result_fields([&](const char* name, auto member, const char* doc) {
    res.def_property_readonly(
        name, [member](py::object self) { return field_value(self.cast<const RunupResult&>().*member, self); }, doc);
  });
  m.def("runup_result_names", [] {
    std::vector<std::string> names;
    visit_runup_result_fields([&](const char* name, auto, const char*) { names.emplace_back(name); });
    return names;
  }, "The fields of RunupResult, in declaration order.");

  m.def(
      "simulate_runup",
      [](const ModelConfig& c, const py::sequence& time_s, const py::sequence& rpm, py::handle torque,
         const RunupOptions& o) {
        const SpeedProfile profile(to_numbers("time_s", time_s), to_numbers("rpm", rpm));
        const double t = to_number("torque", torque);
        py::gil_scoped_release release;
        return simulate_runup(c, profile, t, o);
      },
      py::arg("config"), py::arg("time_s"), py::arg("rpm"), py::arg("torque"), py::arg("options"),
      "Simulate along a pinion speed profile: knots time_s (s, from 0, increasing) and rpm (rev/min), piecewise "
      "linear between them; pinion torque (N*m) as the load.");
}

}  // namespace gearcore::bindings
