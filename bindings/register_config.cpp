// Config: a validated model built from (dotted key, value) pairs, and the list of keys.
#include <pybind11/stl.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "conversions.hpp"
#include "gearcore/config_entries.hpp"
#include "gearcore/gear_geometry.hpp"
#include "gearcore/model_config.hpp"
#include "register.hpp"

namespace gearcore::bindings {

namespace {

ConfigValue to_value(const std::string& key, const py::handle& obj) {
  if (py::isinstance<py::bool_>(obj)) return ConfigValue::of_bool(obj.cast<bool>());
  if (py::isinstance<py::int_>(obj)) {
    try {
      return ConfigValue::of_integer(obj.cast<long long>());
    } catch (const py::cast_error&) {
      throw ConfigError(key + ": expected an integer of reasonable size, got " + py::str(obj).cast<std::string>());
    }
  }
  if (py::isinstance<py::float_>(obj)) return ConfigValue::of_number(obj.cast<double>());
  if (py::isinstance<py::str>(obj)) return ConfigValue::of_text(obj.cast<std::string>());
  if (py::isinstance<py::list>(obj) || py::isinstance<py::tuple>(obj)) {
    std::vector<double> values;
    bool all_int = true;
    for (const auto& item : obj) {
      if (py::isinstance<py::bool_>(item) ||
          !(py::isinstance<py::int_>(item) || py::isinstance<py::float_>(item)))
        throw ConfigError(key + ": expected a list of numbers, got " + py::repr(obj).cast<std::string>());
      all_int = all_int && py::isinstance<py::int_>(item);
      try {
        values.push_back(item.cast<double>());
      } catch (const py::cast_error&) {
        throw ConfigError(key + ": expected a list of numbers, got " + py::repr(obj).cast<std::string>());
      }
    }
    return ConfigValue::of_list(std::move(values), all_int);
  }
  throw ConfigError(key + ": unsupported value " + py::repr(obj).cast<std::string>() +
                    " (expected a number, string, boolean or list of numbers)");
}

py::object from_value(const ConfigValue& v) {
  switch (v.kind) {
    case ConfigValue::Kind::number: return py::float_(v.number);
    case ConfigValue::Kind::integer: return py::int_(v.integer);
    case ConfigValue::Kind::text: return py::str(v.text);
    case ConfigValue::Kind::boolean: return py::bool_(v.boolean);
    case ConfigValue::Kind::number_list: {
      py::list l;
      for (double d : v.list) {
        if (v.list_all_integers) l.append(py::int_(static_cast<long long>(d)));
        else l.append(py::float_(d));
      }
      return std::move(l);
    }
  }
  return py::none();
}

std::vector<std::pair<std::string, ConfigValue>> to_entries(const py::iterable& items) {
  std::vector<std::pair<std::string, ConfigValue>> out;
  for (const auto& item : items) {
    auto t = item.cast<py::tuple>();
    if (t.size() != 2) throw ConfigError("entries: expected (key, value) pairs");
    const auto key = t[0].cast<std::string>();
    out.emplace_back(key, to_value(key, t[1]));
  }
  return out;
}

py::dict geometry_dict(const ModelConfig& c) {
  const GearGeometry g = compute_geometry(c);
  py::dict d;
  d["pitch_radius_m"] = py::make_tuple(g.pitch_radius_m[0], g.pitch_radius_m[1]);
  d["base_radius_m"] = py::make_tuple(g.base_radius_m[0], g.base_radius_m[1]);
  d["tip_radius_m"] = py::make_tuple(g.tip_radius_m[0], g.tip_radius_m[1]);
  d["contact_ratio"] = g.contact_ratio;
  d["equivalent_mass_kg"] = g.equivalent_mass_kg;
  d["derived_equivalent_mass_kg"] = g.derived_equivalent_mass_kg;
  d["natural_frequency_rad_s"] = g.natural_frequency_rad_s;
  d["natural_frequency_hz"] = g.natural_frequency_rad_s / (2.0 * M_PI);
  return d;
}

}  // namespace

void register_config(py::module_& m) {
  py::class_<ModelConfig>(m, "Config", "A validated gear-pair model (C++ ModelConfig)")
      .def(py::init<>(), "The chen2014 preset's values (the C++ defaults).")
      .def_static(
          "from_entries",
          [](const py::iterable& items) { return model_from_entries(to_entries(items)); },
          "A model from a file's (dotted key, value) pairs; required keys must be present.")
      .def(
          "with_entries",
          [](const ModelConfig& c, const py::iterable& items) {
            ModelConfig out = c;
            for (const auto& [k, v] : to_entries(items)) set_entry(out, k, v);
            validate(out);
            return out;
          },
          "A copy with entries set (overrides), validated.")
      .def(
          "without",
          [](const ModelConfig& c, const std::vector<std::string>& keys) {
            ModelConfig out = c;
            for (const auto& k : keys) unset_entry(out, k);
            validate(out);
            return out;
          },
          "A copy with optional entries removed.")
      .def("entries",
           [](const ModelConfig& c) {
             py::list l;
             for (const auto& [k, v] : get_entries(c)) l.append(py::make_tuple(k, from_value(v)));
             return l;
           })
      .def("geometry", &geometry_dict)
      .def("validate", [](const ModelConfig& c) { validate(c); });

  m.def("config_keys", [] {
    py::list l;
    for (const auto& k : config_keys()) {
      py::dict d;
      d["key"] = k.key;
      d["type"] = k.type;
      d["allowed"] = k.allowed;
      d["doc"] = k.doc;
      d["required"] = k.required;
      l.append(d);
    }
    return l;
  });
}

}  // namespace gearcore::bindings
