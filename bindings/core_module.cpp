// gearcore._core: the pybind11 face of the C++ core. Conversions only; no model logic here.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <sundials/sundials_config.h>

#include "gearcore/config_entries.hpp"
#include "gearcore/errors.hpp"
#include "gearcore/gear_geometry.hpp"
#include "gearcore/gear_pair_model.hpp"
#include "gearcore/iso_dynamic_factor.hpp"
#include "gearcore/mesh_stiffness.hpp"
#include "gearcore/simulation.hpp"
#include "gearcore/sweep.hpp"

namespace py = pybind11;
using namespace gearcore;

namespace {

// Hands a vector's buffer to numpy without copying.
template <class T>
py::array_t<T> to_numpy(std::vector<T>&& v) {
  auto* holder = new std::vector<T>(std::move(v));
  py::capsule owner(holder, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>({static_cast<py::ssize_t>(holder->size())}, {static_cast<py::ssize_t>(sizeof(T))},
                        holder->data(), owner);
}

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

py::dict result_dict(SimulationResult&& r) {
  py::dict d;
  d["t"] = to_numpy(std::move(r.time_s));
  d["x"] = to_numpy(std::move(r.x));
  d["dx_dtau"] = to_numpy(std::move(r.dx_dtau));
  d["dte_m"] = to_numpy(std::move(r.dte_m));
  d["dte"] = to_numpy(std::move(r.dte_rad));
  d["dmf"] = to_numpy(std::move(r.dmf_N));
  d["contact"] = to_numpy(std::move(r.contact));
  std::vector<double> et, er;
  std::vector<std::int8_t> ef, ee;
  for (const auto& e : r.events) {
    et.push_back(e.time_s);
    ef.push_back(static_cast<std::int8_t>(e.flank));
    ee.push_back(e.entry ? 1 : 0);
    er.push_back(e.penetration_rate_m_per_s);
  }
  d["event_time_s"] = to_numpy(std::move(et));
  d["event_flank"] = to_numpy(std::move(ef));
  d["event_entry"] = to_numpy(std::move(ee));
  d["event_rate_m_per_s"] = to_numpy(std::move(er));
  d["df"] = r.df;
  d["max_dmf"] = r.max_dmf_N;
  d["max_dmf_time_s"] = r.max_dmf_time_s;
  d["smf"] = r.smf_N;
  d["separations"] = r.separations;
  d["back_impacts"] = r.back_impacts;
  d["revolutions"] = r.revolutions;
  d["samples_per_mesh"] = r.samples_per_mesh;
  d["mesh_frequency_hz"] = r.mesh_frequency_hz;
  d["shaft_frequency_hz"] = r.shaft_frequency_hz;
  d["natural_frequency_hz"] = r.natural_frequency_hz;
  d["transient_s"] = r.transient_s;
  d["periodic"] = r.periodic;
  d["periodicity_residual"] = r.periodicity_residual;
  d["extra_revolutions"] = r.extra_revolutions;
  d["final_state"] = to_numpy(std::move(r.final_state));
  py::dict s;
  s["steps"] = r.stats.steps;
  s["rhs_evals"] = r.stats.rhs_evals;
  s["jac_evals"] = r.stats.jac_evals;
  s["nonlinear_iterations"] = r.stats.nonlinear_iterations;
  s["error_test_failures"] = r.stats.error_test_failures;
  s["root_returns"] = r.stats.root_returns;
  s["restarts"] = r.stats.restarts;
  s["kink_roots"] = r.stats.kink_roots;
  s["contact_events"] = r.stats.contact_events;
  s["resynced_events"] = r.stats.resynced_events;
  d["stats"] = s;
  return d;
}

template <class E>
E parse_enum(const std::string& key, const std::string& v, std::initializer_list<std::pair<const char*, E>> options) {
  std::string names;
  for (const auto& [n, e] : options) {
    if (v == n) return e;
    names += (names.empty() ? "\"" : ", \"") + std::string(n) + "\"";
  }
  throw ConfigError(key + ": expected one of " + names + ", got \"" + v + "\"");
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "gearcore C++ core: gear-pair dynamics on SUNDIALS CVODE";
  m.attr("sundials_version") = SUNDIALS_VERSION;
  py::register_exception<SolverError>(m, "SolverError", PyExc_RuntimeError);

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

  py::class_<SimulationOptions>(m, "SimulationOptions")
      .def(py::init<>())
      .def_readwrite("revolutions", &SimulationOptions::revolutions)
      .def_readwrite("samples_per_mesh", &SimulationOptions::samples_per_mesh)
      .def_readwrite("sample_interval_s", &SimulationOptions::sample_interval_s)
      .def_readwrite("rtol", &SimulationOptions::rtol)
      .def_readwrite("atol", &SimulationOptions::atol)
      .def_readwrite("velocity_atol_factor", &SimulationOptions::velocity_atol_factor)
      .def_property(
          "method",
          [](const SimulationOptions& o) {
            return o.method == IntegratorMethod::adams ? "adams" : o.method == IntegratorMethod::bdf ? "bdf" : "auto";
          },
          [](SimulationOptions& o, const std::string& v) {
            o.method = parse_enum<IntegratorMethod>(
                "method", v,
                {{"auto", IntegratorMethod::automatic}, {"adams", IntegratorMethod::adams}, {"bdf", IntegratorMethod::bdf}});
          })
      .def_property(
          "nonlinear",
          [](const SimulationOptions& o) { return o.nonlinear == NonlinearSolverKind::newton ? "newton" : "fixed_point"; },
          [](SimulationOptions& o, const std::string& v) {
            o.nonlinear = parse_enum<NonlinearSolverKind>(
                "nonlinear", v, {{"fixed_point", NonlinearSolverKind::fixed_point}, {"newton", NonlinearSolverKind::newton}});
          })
      .def_readwrite("kink_roots", &SimulationOptions::kink_roots)
      .def_readwrite("restart_at_events", &SimulationOptions::restart_at_events)
      .def_readwrite("max_step_mesh_periods", &SimulationOptions::max_step_mesh_periods)
      .def_readwrite("transient_time_constants", &SimulationOptions::transient_time_constants)
      .def_readwrite("min_transient_mesh_periods", &SimulationOptions::min_transient_mesh_periods)
      .def_readwrite("max_transient_revolutions", &SimulationOptions::max_transient_revolutions)
      .def_readwrite("max_extra_revolutions", &SimulationOptions::max_extra_revolutions)
      .def_readwrite("periodicity_tolerance", &SimulationOptions::periodicity_tolerance)
      .def_readwrite("max_steps", &SimulationOptions::max_steps)
      .def_readwrite("max_events_per_mesh_period", &SimulationOptions::max_events_per_mesh_period)
      .def_readwrite("initial_state", &SimulationOptions::initial_state)
      .def("validate", [](const SimulationOptions& o) { validate(o); });

  m.def(
      "simulate",
      [](const ModelConfig& c, double rpm, double torque, const SimulationOptions& o) {
        SimulationResult r;
        {
          py::gil_scoped_release release;  // threads simulate in parallel
          r = simulate(c, OperatingPoint{rpm, torque}, o);
        }
        return result_dict(std::move(r));
      },
      py::arg("config"), py::arg("rpm"), py::arg("torque"), py::arg("options"));

  m.def(
      "simulate_many",
      [](const std::vector<ModelConfig>& configs, const std::vector<double>& rpm, const std::vector<double>& torque,
         const SimulationOptions& o, int threads) {
        if (configs.size() != rpm.size() || rpm.size() != torque.size())
          throw ConfigError("simulate_many: configs, rpm and torque must have the same length");
        std::vector<SweepTask> tasks;
        for (std::size_t i = 0; i < rpm.size(); ++i) tasks.push_back({configs[i], {rpm[i], torque[i]}});
        std::vector<SweepOutcome> out;
        {
          py::gil_scoped_release release;
          out = run_tasks(tasks, o, threads);
        }
        py::list l;
        for (auto& oc : out) {
          if (oc.ok) l.append(result_dict(std::move(oc.result)));
          else l.append(py::str(oc.error));
        }
        return l;
      },
      py::arg("configs"), py::arg("rpm"), py::arg("torque"), py::arg("options"), py::arg("threads") = 0,
      "Simulate many points on C++ threads; failed points come back as their error message.");

  m.def(
      "mesh_stiffness",
      [](const ModelConfig& c, const std::vector<double>& theta_m) {
        const GearGeometry g = compute_geometry(c);
        MeshStiffnessSeries s(g.contact_ratio, c.mesh.stiffness_harmonics);
        std::vector<double> out;
        for (double t : theta_m) out.push_back(s.at_angle(t));
        return to_numpy(std::move(out));
      },
      "k/k0 at mesh angles theta_m (rad).");

  m.def(
      "excitation",
      [](const ModelConfig& c, double rpm, double torque, const std::vector<double>& t_s) {
        GearPairModel model(c, {rpm, torque});
        std::vector<double> k, b, s, load;
        const double wn = model.natural_frequency_rad_s();
        for (double t : t_s) {
          const Excitation e = model.excitation(t * wn);
          k.push_back(e.stiffness);
          b.push_back(e.gap);
          s.push_back(e.shift);
          load.push_back(e.load + e.drive_ripple);
        }
        py::dict d;
        d["stiffness"] = to_numpy(std::move(k));
        d["gap"] = to_numpy(std::move(b));
        d["shift"] = to_numpy(std::move(s));
        d["load"] = to_numpy(std::move(load));
        d["static_load"] = model.static_load();
        d["static_mesh_force_N"] = model.static_mesh_force_N();
        return d;
      },
      "Time-only inputs of the model at times t (s): k/k0, gap b, shift s and dimensionless load.");

  m.def(
      "linear_modes_hz",
      [](const ModelConfig& c, double rpm, double torque) { return GearPairModel(c, {rpm, torque}).linear_modes_hz(); },
      py::arg("config"), py::arg("rpm"), py::arg("torque"),
      "Natural frequencies (Hz) linearised about static equilibrium: the mesh mode, or the two coupled "
      "modes with shaft compliance.");

  m.def(
      "iso_dynamic_factor",
      [](double v, double C) {
        const auto r = iso_dynamic_factor(v, C);
        return py::make_tuple(r.kv, r.v_max_m_per_s, r.valid);
      },
      py::arg("pitch_line_velocity_m_per_s"), py::arg("accuracy_class"), "(Kv, v_max m/s, valid) of eqs 29-30.");
  m.def("iso_accuracy_class", &iso_accuracy_class, py::arg("teeth"), py::arg("module_mm"),
        py::arg("single_pitch_deviation_um"), "C of eq 31.");
  m.def("iso_class_formula_valid", &iso_class_formula_valid, py::arg("teeth"), py::arg("module_mm"));
}
