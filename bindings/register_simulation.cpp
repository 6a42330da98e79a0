// simulate and simulate_many: the GIL is released while C++ integrates.
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "conversions.hpp"
#include "gearcore/simulation.hpp"
#include "gearcore/sweep.hpp"
#include "register.hpp"

namespace gearcore::bindings {

void register_simulation(py::module_& m) {
  m.def(
      "simulate",
      [](const ModelConfig& c, py::handle rpm, py::handle torque, const SimulationOptions& o) {
        const OperatingPoint op{to_number("rpm", rpm), to_number("torque", torque)};
        py::gil_scoped_release release;  // threads simulate in parallel
        return simulate(c, op, o);
      },
      py::arg("config"), py::arg("rpm"), py::arg("torque"), py::arg("options"),
      "Simulate one operating point: pinion speed rpm (rev/min), pinion torque (N*m).");

  m.def("state_jacobian_obstacle", [](const ModelConfig& c) { return state_jacobian_obstacle(c); }, py::arg("config"),
        "Why simulate refuses state_jacobian for this model (\"\" where it has a state Jacobian).");

  m.def(
      "simulate_many",
      [](const std::vector<ModelConfig>& configs, const py::sequence& rpm, const py::sequence& torque,
         const SimulationOptions& o, int threads) {
        const std::vector<double> rpms = to_numbers("rpm", rpm), torques = to_numbers("torque", torque);
        if (configs.size() != rpms.size() || rpms.size() != torques.size())
          throw ConfigError("simulate_many: configs, rpm and torque must have the same length");
        std::vector<SweepTask> tasks;
        for (std::size_t i = 0; i < rpms.size(); ++i) tasks.push_back({configs[i], {rpms[i], torques[i]}});
        std::vector<SweepOutcome> out;
        {
          py::gil_scoped_release release;
          out = run_tasks(tasks, o, threads);
        }
        py::list l;
        for (auto& oc : out) {
          if (oc.ok) l.append(py::cast(std::move(oc.result)));
          else l.append(py::str(oc.error));
        }
        return l;
      },
      py::arg("configs"), py::arg("rpm"), py::arg("torque"), py::arg("options"), py::arg("threads") = 0,
      "Simulate many points on C++ threads; failed points come back as their error message.");
}

}  // namespace gearcore::bindings
