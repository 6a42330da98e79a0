// ISO 6336-1 dynamic factor and accuracy class (eqs 29-31 of the paper).
#include "gearcore/iso_dynamic_factor.hpp"
#include "register.hpp"

namespace gearcore::bindings {

namespace py = pybind11;

void register_iso(py::module_& m) {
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

}  // namespace gearcore::bindings
