#pragma once
// Result fields as Python sees them: vectors as numpy views of the C++ memory (each view keeps its
// owner alive), contact events as a record array, solver counters as a dict. Shared by the steady
// and the ramp results.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <string>
#include <type_traits>
#include <vector>

#include "conversions.hpp"
#include "gearcore/simulation_result_fields.hpp"

namespace gearcore::bindings {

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
inline py::object events_view(const std::vector<ContactEvent>& events, py::handle owner) {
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

inline py::dict stats_dict(const SolverStats& s) {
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

}  // namespace gearcore::bindings
