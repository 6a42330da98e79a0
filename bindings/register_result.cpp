// SimulationResult: one bound type whose arrays are numpy views of the C++ vectors (no copies; each
// view keeps the result alive). Fields, pickling and restoring all go through the lists in
// gearcore/simulation_result_fields.hpp.
#include <pybind11/stl.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

#include "conversions.hpp"
#include "gearcore/simulation_result_fields.hpp"
#include "result_views.hpp"
#include "register.hpp"

namespace gearcore::bindings {

namespace {

// The inverse of field_value on a pickled state (arrays come back as copies).
template <class T>
void restore_field(T& out, py::handle v) {
  if constexpr (std::is_same_v<T, std::vector<ContactEvent>>) {
    out.assign(static_cast<std::size_t>(py::len(v)), ContactEvent{});
    visit_contact_event_fields([&](const char* name, auto member) {
      using F = std::remove_reference_t<decltype(std::declval<ContactEvent&>().*member)>;
      const py::object column = v.attr(name).attr("tolist")();
      std::size_t i = 0;
      for (py::handle item : column) {
        if constexpr (std::is_enum_v<F>) out[i++].*member = static_cast<F>(item.cast<std::underlying_type_t<F>>());
        else out[i++].*member = item.cast<F>();
      }
    });
  } else if constexpr (std::is_same_v<T, SolverStats>) {
    visit_solver_stats_fields([&](const char* name, auto member) { out.*member = v[py::str(name)].template cast<long>(); });
  } else {
    out = v.cast<T>();
  }
}

}  // namespace

void register_result(py::module_& m) {
  py::class_<SimulationResult> cls(m, "SimulationResult",
                                   "The core's result at one operating point (C++ SimulationResult); arrays are "
                                   "read without copying.");
  visit_simulation_result_fields([&](const char* name, auto member, const char* doc) {
    cls.def_property_readonly(
        name, [member](py::object self) { return field_value(self.cast<const SimulationResult&>().*member, self); },
        doc);
  });
  // the codes of `contact` and `events.flank` (C++ Flank)
  m.attr("CONTACT_NONE") = static_cast<int>(Flank::none);
  m.attr("CONTACT_DRIVE") = static_cast<int>(Flank::drive);
  m.attr("CONTACT_BACK") = static_cast<int>(Flank::back);
  m.def("simulation_result_names", [] {
    std::vector<std::string> names;
    visit_simulation_result_fields([&](const char* name, auto, const char*) { names.emplace_back(name); });
    return names;
  }, "The fields of SimulationResult, in declaration order.");
  cls.def(py::pickle(
      [](py::object self) {
        py::dict state;
        const auto& r = self.cast<const SimulationResult&>();
        visit_simulation_result_fields(
            [&](const char* name, auto member, const char*) { state[name] = field_value(r.*member, self); });
        return state;
      },
      [](const py::dict& state) {
        SimulationResult r;
        visit_simulation_result_fields(
            [&](const char* name, auto member, const char*) { restore_field(r.*member, state[py::str(name)]); });
        return r;
      }));
}

}  // namespace gearcore::bindings
