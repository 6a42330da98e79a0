#pragma once
// The fields of SimulationOptions, listed once: name, member, meaning. The Python binding builds
// options from a dict and reads them back through this list, and Python's list of solver options
// is derived from it; a new option needs one line here. The names of the two enums live here too.
#include <string>
#include <utility>

#include "gearcore/errors.hpp"
#include "gearcore/simulation.hpp"

namespace gearcore {

// Calls visit(name, &SimulationOptions::member, doc) for every option, in declaration order.
template <class Visitor>
void visit_simulation_option_fields(Visitor&& visit) {
  using O = SimulationOptions;
  visit("revolutions", &O::revolutions, "recorded pinion revolutions after the transient");
  visit("samples_per_mesh", &O::samples_per_mesh, "output samples per mesh period");
  visit("sample_interval_s", &O::sample_interval_s, "> 0: sample every this many seconds instead, s");
  visit("rtol", &O::rtol, "CVODE relative tolerance");
  visit("atol", &O::atol, "CVODE absolute tolerance on x = S/B (and the shaft twist)");
  visit("velocity_atol_factor", &O::velocity_atol_factor, "absolute tolerance on the velocities = atol * this");
  visit("method", &O::method, "auto (Adams, or BDF where the model is stiff), adams or bdf");
  visit("nonlinear", &O::nonlinear, "nonlinear solver with adams or bdf: fixed_point or newton");
  visit("kink_roots", &O::kink_roots, "stop and restart where the penetration rate changes sign");
  visit("restart_at_events", &O::restart_at_events, "CVodeReInit at every contact entry, exit and kink");
  visit("small_vector", &O::small_vector, "fixed-size N_Vector (same numbers; false: SUNDIALS' serial one)");
  visit("max_step_mesh_periods", &O::max_step_mesh_periods, "hmax as a fraction of the mesh period (0: none)");
  visit("transient_time_constants", &O::transient_time_constants, "transient = this many decay times 1/(xi wn)");
  visit("min_transient_mesh_periods", &O::min_transient_mesh_periods, "transient of at least this many mesh periods");
  visit("max_transient_revolutions", &O::max_transient_revolutions, "transient of at most this many revolutions");
  visit("transient_periodicity_tolerance", &O::transient_periodicity_tolerance,
        "a transient of >= 2 revolutions ends where the marker states repeat to this fraction (0: full count)");
  visit("transient_tolerance_factor", &O::transient_tolerance_factor,
        "the transient but its last ln(100 x) decay times runs at x times rtol and atol (1: off)");
  visit("max_extra_revolutions", &O::max_extra_revolutions, "re-record at most this often while not periodic");
  visit("periodicity_tolerance", &O::periodicity_tolerance, "state change over the record, relative to its range");
  visit("max_steps", &O::max_steps, "internal CVODE steps per simulation");
  visit("max_events_per_mesh_period", &O::max_events_per_mesh_period, "more contact events per mesh period: error");
  visit("initial_state", &O::initial_state, "empty: static equilibrium; else the state at a marker");
  visit("record_from_initial_state", &O::record_from_initial_state,
        "true: no transient; the record starts at initial_state (a shooting map)");
  visit("start_mesh_period", &O::start_mesh_period, "with record_from_initial_state: initial_state is this many mesh periods after a marker");
  visit("record_mesh_periods", &O::record_mesh_periods, "> 0 with record_from_initial_state: record this many mesh periods, not revolutions");
  visit("quasi_static_speed_ratio", &O::quasi_static_speed_ratio,
        "below this speed ratio N = f_mesh / f_n: the quasi-static path (0: always dynamic)");
  visit("state_jacobian", &O::state_jacobian,
        "with record_from_initial_state: also integrate the variational equations (final_state_jacobian)");
  visit("state_jacobian_rtol", &O::state_jacobian_rtol,
        "with state_jacobian: relative and absolute tolerance of its entries in CVODE's error test (0: outside it)");
  visit("parameter_sensitivity", &O::parameter_sensitivity,
        "with state_jacobian: none, rpm or torque: also d final_state / d p (final_state_parameter_derivative)");
}

// (name, value) of every enumerator; to_string/parse_enum below read these and nothing else.
inline constexpr std::pair<const char*, IntegratorMethod> kIntegratorMethodNames[] = {
    {"auto", IntegratorMethod::automatic}, {"adams", IntegratorMethod::adams}, {"bdf", IntegratorMethod::bdf}};
inline constexpr std::pair<const char*, NonlinearSolverKind> kNonlinearSolverNames[] = {
    {"fixed_point", NonlinearSolverKind::fixed_point}, {"newton", NonlinearSolverKind::newton}};
inline constexpr std::pair<const char*, OperatingParameter> kOperatingParameterNames[] = {
    {"none", OperatingParameter::none}, {"rpm", OperatingParameter::rpm}, {"torque", OperatingParameter::torque}};

template <class E>
struct EnumNames;
template <>
struct EnumNames<IntegratorMethod> {
  static constexpr const auto& table = kIntegratorMethodNames;
};
template <>
struct EnumNames<NonlinearSolverKind> {
  static constexpr const auto& table = kNonlinearSolverNames;
};
template <>
struct EnumNames<OperatingParameter> {
  static constexpr const auto& table = kOperatingParameterNames;
};

template <class E>
std::string enum_to_string(E value) {
  for (const auto& [name, e] : EnumNames<E>::table)
    if (e == value) return name;
  return "?";  // unreachable: every enumerator is in its table
}

// The enumerator called `text`; ConfigError naming `key` and the allowed names otherwise.
template <class E>
E enum_from_string(const std::string& key, const std::string& text) {
  std::string names;
  for (const auto& [name, e] : EnumNames<E>::table) {
    if (text == name) return e;
    names += (names.empty() ? "\"" : ", \"") + std::string(name) + "\"";
  }
  throw ConfigError(key + ": expected one of " + names + ", got \"" + text + "\"");
}

}  // namespace gearcore
