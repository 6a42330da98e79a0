#pragma once
// A run-up or coast-down: the gear pair along a prescribed pinion speed (speed_profile.hpp), the
// torque as the load. The rig's speed controller feeds the drive (the motor with shaft compliance,
// the pinion otherwise) the load torque plus the train's inertia torque J alpha, so the train
// follows the profile while the mesh and shaft modes stay as free as at a steady point (the
// controller acts far below the mesh frequency; docs/runup.md derives the equations). The mesh
// phase, every static-TE order, a tooth fault and an order ripple follow the integrated pinion
// angle. The integration settles at the first speed, then records the whole profile on a uniform
// time grid. Options struct in, result struct out; the steady path (simulation.hpp) is untouched.
#include <cstdint>
#include <vector>

#include "gearcore/model_config.hpp"
#include "gearcore/simulation.hpp"
#include "gearcore/speed_profile.hpp"

namespace gearcore {

struct RunupOptions {
  double sample_interval_s = 0;   // > 0: the record's sample step; 0: samples_per_mesh at the top speed
  int samples_per_mesh = 16;      // samples per mesh period at the profile's highest speed
  // CVODE's tolerances, looser than the steady defaults (1e-8, 1e-10), and no kink roots: on the 30 s
  // run-up of the preset the order tracks stay within 1.2e-4 (99th percentile; 5.3e-4 at most) of
  // those at rtol 1e-8 in 40 % of the steps (docs/runup.md, "Speed"). A restart at every sign change
  // of the penetration rate, twice a vibration cycle, costs more steps than it saves error there.
  double rtol = 1e-6;             // CVODE relative tolerance
  double atol = 1e-7;             // CVODE absolute tolerance on x = S/B (and the shaft twist)
  double velocity_atol_factor = 1.0;  // absolute tolerance on the velocities = atol * this
  IntegratorMethod method = IntegratorMethod::automatic;
  NonlinearSolverKind nonlinear = NonlinearSolverKind::fixed_point;  // with adams or bdf
  bool kink_roots = false;        // stop and restart where the penetration rate changes sign
  bool restart_at_events = true;  // CVodeReInit at every contact entry, exit and kink
  bool small_vector = true;       // fixed-size N_Vector
  double max_step_mesh_periods = 0.25;     // hmax as a fraction of the top speed's mesh period (0: none)
  double settle_time_constants = 20.0;     // settle at the first speed for this many decay times 1/(xi wn) ...
  int min_settle_mesh_periods = 2;         // ... at least this many mesh periods ...
  int max_settle_revolutions = 20;         // ... at most this many revolutions at the first speed
  long max_steps = 500000000;     // internal steps per run
  int max_events_per_mesh_period = 40;     // more contact events than this in one top-speed mesh period: error
  long max_samples = 100000000;   // refuse a record longer than this many samples
};

struct RunupResult {
  // samples over the profile, t = 0 at its start (the pinion's marker)
  std::vector<double> time_s, pinion_angle_rad, speed_rpm, x, dx_dtau, dte_m, dte_rad, dmf_N;
  std::vector<std::int8_t> contact;  // 0 none, 1 drive flank, 2 back flank
  std::vector<ContactEvent> events;  // over the profile (time_s from its start)
  double smf_N = 0;                  // static mesh force T1/Rb1, N
  double max_dmf_N = 0, max_dmf_time_s = 0;  // largest sampled |DMF| and its time
  int separations = 0, back_impacts = 0;
  double natural_frequency_hz = 0;
  double settle_s = 0;               // integrated at the first speed before t = 0
  double sample_interval_s = 0;
  SolverStats stats;
};

void validate(const RunupOptions& options);
RunupResult simulate_runup(const ModelConfig& config, const SpeedProfile& profile, double torque_Nm,
                           const RunupOptions& options = {});

}  // namespace gearcore
