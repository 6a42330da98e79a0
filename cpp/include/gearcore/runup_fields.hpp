#pragma once
// The fields of RunupOptions and RunupResult, listed once: name, member, meaning. The Python
// binding builds options from keyword arguments and exposes results through these lists.
#include "gearcore/runup.hpp"

namespace gearcore {

template <class Visitor>
void visit_runup_option_fields(Visitor&& visit) {
  using O = RunupOptions;
  visit("sample_interval_s", &O::sample_interval_s, "> 0: the record's sample step, s; 0: samples_per_mesh at the top speed");
  visit("samples_per_mesh", &O::samples_per_mesh, "samples per mesh period at the profile's highest speed");
  visit("rtol", &O::rtol, "CVODE relative tolerance");
  visit("atol", &O::atol, "CVODE absolute tolerance on x = S/B (and the shaft twist)");
  visit("velocity_atol_factor", &O::velocity_atol_factor, "absolute tolerance on the velocities = atol * this");
  visit("method", &O::method, "auto (Adams, or BDF where the model is stiff), adams or bdf");
  visit("nonlinear", &O::nonlinear, "nonlinear solver with adams or bdf: fixed_point or newton");
  visit("kink_roots", &O::kink_roots, "stop and restart where the penetration rate changes sign");
  visit("restart_at_events", &O::restart_at_events, "CVodeReInit at every contact entry, exit and kink");
  visit("small_vector", &O::small_vector, "fixed-size N_Vector");
  visit("max_step_mesh_periods", &O::max_step_mesh_periods, "hmax as a fraction of the top speed's mesh period (0: none)");
  visit("settle_time_constants", &O::settle_time_constants, "settle at the first speed for this many decay times 1/(xi wn)");
  visit("min_settle_mesh_periods", &O::min_settle_mesh_periods, "settle for at least this many mesh periods");
  visit("max_settle_revolutions", &O::max_settle_revolutions, "settle for at most this many revolutions");
  visit("max_steps", &O::max_steps, "internal CVODE steps per run");
  visit("max_events_per_mesh_period", &O::max_events_per_mesh_period, "more contact events per top-speed mesh period: error");
  visit("max_samples", &O::max_samples, "refuse a record of more samples");
}

template <class Visitor>
void visit_runup_result_fields(Visitor&& visit) {
  using R = RunupResult;
  visit("t", &R::time_s, "sample times, s (t = 0 at the profile's start, the pinion's marker)");
  visit("pinion_angle", &R::pinion_angle_rad, "pinion angle of the profile, rad from the marker");
  visit("speed_rpm", &R::speed_rpm, "pinion speed of the profile, rev/min");
  visit("x", &R::x, "S/B, dimensionless");
  visit("dx_dtau", &R::dx_dtau, "dx/dtau, dimensionless");
  visit("dte_m", &R::dte_m, "dynamic transmission error along the line of action, m");
  visit("dte", &R::dte_rad, "dynamic transmission error on the pinion, rad");
  visit("dmf", &R::dmf_N, "dynamic mesh force |DMF|, N");
  visit("contact", &R::contact, "0 no contact, 1 drive flank, 2 back flank");
  visit("events", &R::events, "contact events over the profile");
  visit("smf", &R::smf_N, "static mesh force T1/Rb1, N");
  visit("max_dmf", &R::max_dmf_N, "largest sampled |DMF|, N");
  visit("max_dmf_time_s", &R::max_dmf_time_s, "time of the largest sampled |DMF|, s");
  visit("separations", &R::separations, "drive-flank separations over the profile");
  visit("back_impacts", &R::back_impacts, "back-flank impacts over the profile");
  visit("natural_frequency_hz", &R::natural_frequency_hz, "mesh natural frequency sqrt(k0/me) / 2 pi, Hz");
  visit("settle_s", &R::settle_s, "time integrated at the first speed before t = 0, s");
  visit("sample_interval_s", &R::sample_interval_s, "sample step of the record, s");
  visit("stats", &R::stats, "solver counters");
}

}  // namespace gearcore
