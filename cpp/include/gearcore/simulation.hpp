#pragma once
// One operating point: CVODE with rootfinding at the backlash boundaries, a transient, then a
// record of an integer number of pinion revolutions. Options struct in, result struct out.
#include <cstdint>
#include <vector>

#include "gearcore/gear_pair_model.hpp"
#include "gearcore/model_config.hpp"
#include "gearcore/operating_point.hpp"

namespace gearcore {

// automatic: Adams with fixed-point iteration, or BDF with Newton where the model is stiff
enum class IntegratorMethod { automatic, adams, bdf };
enum class NonlinearSolverKind { fixed_point, newton };

struct SimulationOptions {
  int revolutions = 1;           // recorded pinion revolutions after the transient
  int samples_per_mesh = 32;     // output samples per mesh period
  double sample_interval_s = 0;  // > 0: sample every this many seconds instead (a rig's grid k / fs)
  double rtol = 1e-8;            // CVODE relative tolerance
  double atol = 1e-10;           // CVODE absolute tolerance on x = S/B (and the shaft twist)
  double velocity_atol_factor = 1.0;  // absolute tolerance on the velocities = atol * this
  IntegratorMethod method = IntegratorMethod::automatic;
  NonlinearSolverKind nonlinear = NonlinearSolverKind::fixed_point;  // with adams or bdf
  bool kink_roots = true;        // stop and restart where the penetration rate changes sign
  bool restart_at_events = true; // CVodeReInit at every contact entry, exit and kink
  bool small_vector = true;      // fixed-size N_Vector (same numbers; false: SUNDIALS' serial one)
  double max_step_mesh_periods = 0.25;     // hmax as a fraction of the mesh period (0: none)
  double transient_time_constants = 20.0;  // transient = this many decay times 1/(xi wn) ...
  int min_transient_mesh_periods = 2;      // ... but at least this many mesh periods ...
  int max_transient_revolutions = 20;      // ... and at most this many revolutions
  // A transient of two revolutions or more ends at the first marker where the state repeats the
  // previous marker's within this fraction of its range (plus rtol |y| + atol); 0: the full count.
  double transient_periodicity_tolerance = 1e-8;
  // The transient up to its last ln(100 x) decay times runs at x times rtol and atol (rtol at most
  // 1e-4): an error made there reaches the record damped by e^-k over the k decay times left
  // (<= 1 % of rtol); 1: off.
  double transient_tolerance_factor = 1000.0;
  int max_extra_revolutions = 8;  // re-record while the record is not periodic
  double periodicity_tolerance = 1e-6;     // state change over the record, relative to its range
  long max_steps = 20000000;      // internal steps per simulation
  int max_events_per_mesh_period = 40;     // more contact events than this in one mesh period: error
  std::vector<double> initial_state;       // empty: static equilibrium; else the state at a marker
  bool record_from_initial_state = false;  // true: no transient, the record starts at initial_state
  // With record_from_initial_state: initial_state is the state this many mesh periods after a
  // marker, and (record_mesh_periods > 0) the record is that many mesh periods long instead of
  // `revolutions` revolutions, never repeated: one segment of a multiple-shooting map.
  int start_mesh_period = 0;
  int record_mesh_periods = 0;
  // Below this speed ratio N = f_mesh / f_n: the quasi-static path (quasi_static.hpp), where the
  // dynamic one would take ~50 steps per natural period; 0: always dynamic.
  double quasi_static_speed_ratio = 0.0025;
  // With record_from_initial_state: integrate the variational equations alongside the state and
  // return final_state_jacobian = d final_state / d initial_state (docs/folds.md). Its entries
  // enter CVODE's error test at relative and absolute tolerance state_jacobian_rtol (0: outside
  // it, the state's steps; measured: errors of ~0.4 % then, docs/folds.md).
  bool state_jacobian = false;
  double state_jacobian_rtol = 1e-8;
  // With state_jacobian: also d final_state / d p at fixed initial_state, p the speed (rev/min)
  // or the torque (N m), the segment's ends moving with the speed (final_state_parameter_derivative).
  OperatingParameter parameter_sensitivity = OperatingParameter::none;
};

struct ContactEvent {
  double time_s;                    // from the start of the record (negative: transient)
  Flank flank;                      // drive or back
  bool entry;                       // true: contact begins; false: separation
  double penetration_rate_m_per_s;  // at the event
};

struct SolverStats {
  long steps = 0, rhs_evals = 0, jac_evals = 0, nonlinear_iterations = 0, error_test_failures = 0;
  long root_returns = 0, restarts = 0, kink_roots = 0, contact_events = 0, resynced_events = 0;
};

struct SimulationResult {
  // samples over the record, t = 0 at a once-per-revolution marker
  std::vector<double> time_s, x, dx_dtau, dte_m, dte_rad, dmf_N;
  std::vector<std::int8_t> contact;  // 0 none, 1 drive flank, 2 back flank
  std::vector<ContactEvent> events;  // in the record
  double df = 0;                     // max |DMF| / SMF of the continuous force
  double max_dmf_N = 0, max_dmf_time_s = 0;
  double smf_N = 0;
  int separations = 0;               // drive-flank exits in the record
  int back_impacts = 0;              // back-flank entries in the record
  int revolutions = 0, samples_per_mesh = 0;
  double mesh_frequency_hz = 0, shaft_frequency_hz = 0, natural_frequency_hz = 0;
  double transient_s = 0;            // integrated before the record
  bool periodic = false;             // record start and end state agree to periodicity_tolerance
  double periodicity_residual = 0;
  int extra_revolutions = 0;         // revolutions re-recorded while waiting for periodicity
  std::vector<double> final_state;   // state at the end of the record (a marker instant)
  // d final_state / d initial_state, n x n row-major, dimensionless (empty unless state_jacobian)
  std::vector<double> final_state_jacobian;
  // d final_state / d p (n; per rev/min or per N m; empty unless parameter_sensitivity)
  std::vector<double> final_state_parameter_derivative;
  bool quasi_static = false;         // true: from the quasi-static path (no contact events, no stats)
  SolverStats stats;
};

void validate(const SimulationOptions& options);
SimulationResult simulate(const ModelConfig& config, const OperatingPoint& op, const SimulationOptions& options = {});

}  // namespace gearcore
