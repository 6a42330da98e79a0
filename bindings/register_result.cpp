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
#include "register.hpp"

namespace gearcore::bindings {

namespace {

static_assert(sizeof(bool) == 1 && sizeof(Flank) == 4, "the event dtype below assumes these sizes");

template <class T>
struct is_vector : std::false_type {};
template <class T>
struct is_vector<std::vector<T>> : std::true_type {};

template <class T>
std::string numpy_format() {
  if constexpr (std::is_same_v<T, bool>) return "?";
  else if constexpr (std::is_same_v<T, Flank>) return "<i4";
  else return py::format_descriptor<T>::format().c_str();
}

template <class S, class T>
py::ssize_t offset_of(T S::*member) {
  static const S probe{};
  return reinterpret_cast<const char*>(&(probe.*member)) - reinterpret_cast<const char*>(&probe);
}

// The events as a numpy record array viewing the C++ vector: events.time_s, .flank, .entry, .rate_m_per_s.
py::object events_view(const std::vector<ContactEvent>& events, py::handle owner) {
  py::list names, formats, offsets;
  visit_contact_event_fields([&](const char* name, auto member) {
    using T = std::remove_reference_t<decltype(std::declval<ContactEvent&>().*member)>;
    names.append(name);
    formats.append(numpy_format<T>());
    offsets.append(offset_of(member));
  });
  const py::dtype dt(names, formats, offsets, sizeof(ContactEvent));
  const py::array a(dt, {static_cast<py::ssize_t>(events.size())}, {static_cast<py::ssize_t>(sizeof(ContactEvent))},
                    events.empty() ? nullptr : events.data(), owner);
  return a.attr("view")(py::module_::import("numpy").attr("recarray"));
}

py::dict stats_dict(const SolverStats& s) {
  py::dict d;
  visit_solver_stats_fields([&](const char* name, auto member) { d[name] = s.*member; });
  return d;
}

// A field as Python sees it: arrays view `owner`'s memory.
template <class T>
py::object field_value(const T& value, py::handle owner) {
  if constexpr (std::is_same_v<T, std::vector<ContactEvent>>) return events_view(value, owner);
  else if constexpr (std::is_same_v<T, SolverStats>) return stats_dict(value);
  else if constexpr (is_vector<T>::value)
    return py::array_t<typename T::value_type>(py::array::ShapeContainer{static_cast<py::ssize_t>(value.size())},
                                               value.data(), owner);
  else return py::cast(value);
}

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
