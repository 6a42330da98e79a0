#pragma once
// The fields of SimulationResult, ContactEvent and SolverStats, listed once under the names the
// Python face uses (gearcore.Response: t, dte, dmf, ...). The binding exposes, pickles and restores
// results through these lists; a new result field needs one line here.
#include "gearcore/simulation.hpp"

namespace gearcore {

// Calls visit(name, &SimulationResult::member, doc) for every field, in declaration order.
template <class Visitor>
void visit_simulation_result_fields(Visitor&& visit) {
  using R = SimulationResult;
  visit("t", &R::time_s, "sample times, s (t = 0 at a once-per-revolution marker)");
  visit("x", &R::x, "S/B, dimensionless");
  visit("dx_dtau", &R::dx_dtau, "dx/dtau, dimensionless");
  visit("dte_m", &R::dte_m, "dynamic transmission error along the line of action, m");
  visit("dte", &R::dte_rad, "dynamic transmission error on the pinion, rad");
  visit("dmf", &R::dmf_N, "dynamic mesh force (contact force; negative on the back flank), N");
  visit("contact", &R::contact, "0 no contact, 1 drive flank, 2 back flank");
  visit("events", &R::events, "contact events in the record");
  visit("df", &R::df, "dynamic factor max|DMF|/SMF of the continuous force");
  visit("max_dmf", &R::max_dmf_N, "max |DMF| of the continuous force, N");
  visit("max_dmf_time_s", &R::max_dmf_time_s, "time of max |DMF|, s");
  visit("smf", &R::smf_N, "static mesh force T1/Rb1, N");
  visit("separations", &R::separations, "drive-flank separations in the record");
  visit("back_impacts", &R::back_impacts, "back-flank impacts in the record");
  visit("revolutions", &R::revolutions, "recorded pinion revolutions");
  visit("samples_per_mesh", &R::samples_per_mesh, "samples per mesh period");
  visit("mesh_frequency_hz", &R::mesh_frequency_hz, "mesh frequency, Hz");
  visit("shaft_frequency_hz", &R::shaft_frequency_hz, "pinion shaft frequency, Hz");
  visit("natural_frequency_hz", &R::natural_frequency_hz, "mesh natural frequency, Hz");
  visit("transient_s", &R::transient_s, "time integrated before the record, s");
  visit("periodic", &R::periodic, "record start and end states agree to periodicity_tolerance");
  visit("periodicity_residual", &R::periodicity_residual, "state change over the record, relative to its range");
  visit("extra_revolutions", &R::extra_revolutions, "revolutions re-recorded while waiting for periodicity");
  visit("quasi_static", &R::quasi_static, "true: from the quasi-static path (no contact events, no solver stats)");
  visit("final_state", &R::final_state, "state at the end of the record (a marker instant)");
  visit("final_state_jacobian", &R::final_state_jacobian,
        "d final_state / d initial_state, n x n row-major, dimensionless (empty unless state_jacobian)");
  visit("final_state_parameter_derivative", &R::final_state_parameter_derivative,
        "d final_state / d rpm (per rev/min) or d torque (per N m) (empty unless parameter_sensitivity)");
  visit("stats", &R::stats, "solver counters");
}

// Calls visit(name, &ContactEvent::member) for every field of a contact event.
template <class Visitor>
void visit_contact_event_fields(Visitor&& visit) {
  visit("time_s", &ContactEvent::time_s);
  visit("flank", &ContactEvent::flank);
  visit("entry", &ContactEvent::entry);
  visit("rate_m_per_s", &ContactEvent::penetration_rate_m_per_s);
}

// Calls visit(name, &SolverStats::member) for every solver counter.
template <class Visitor>
void visit_solver_stats_fields(Visitor&& visit) {
  using S = SolverStats;
  visit("steps", &S::steps);
  visit("rhs_evals", &S::rhs_evals);
  visit("jac_evals", &S::jac_evals);
  visit("nonlinear_iterations", &S::nonlinear_iterations);
  visit("error_test_failures", &S::error_test_failures);
  visit("root_returns", &S::root_returns);
  visit("restarts", &S::restarts);
  visit("kink_roots", &S::kink_roots);
  visit("contact_events", &S::contact_events);
  visit("resynced_events", &S::resynced_events);
}

}  // namespace gearcore
