// The model's time-only inputs and its linearisation: mesh_stiffness, excitation, linear_modes_hz.
#include <pybind11/stl.h>

#include <vector>

#include "conversions.hpp"
#include "gearcore/gear_geometry.hpp"
#include "gearcore/gear_pair_model.hpp"
#include "gearcore/mesh_stiffness.hpp"
#include "register.hpp"

namespace gearcore::bindings {

void register_excitation(py::module_& m) {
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
}

}  // namespace gearcore::bindings
