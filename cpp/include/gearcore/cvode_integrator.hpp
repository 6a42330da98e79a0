#pragma once
// One CVODE integration of a GearPairModel: the SUNDIALS objects it owns, the solver state the
// model's equations read (contact memory, the excitation of the last time asked), one-step
// advance, dense output and restarts. The model itself stays const and stateless.
#include <cmath>
#include <limits>
#include <vector>

#include "gearcore/cvode_owner.hpp"
#include "gearcore/gear_pair_model.hpp"
#include "gearcore/simulation.hpp"

namespace gearcore {

// The variational equations (SimulationOptions::state_jacobian): CVODE's vector holds the state y
// (n) and then Phi = dy/dy0 column by column (n x n); Phi' = J Phi + df/dD dD/dy0, J the exact
// Jacobian of the right-hand side, D the damping coefficient of an impact-mode contact episode,
// set from v- at its entry (a state-dependent reset: its sensitivity is kept per flank). With a
// parameter, one more column S = dy/dp (p: F0 at fixed tau, or omega1 at fixed pinion angle
// omega1 tau), S' = J S + the model's rhs_parameter_derivative, S(tau0) = 0.
struct Sensitivity {
  bool on = false;
  double rtol = 0;  // of Phi's entries, relative and absolute (0: outside the error test)
  int n = 0;     // states
  int cols = 0;  // n, or n + 1 with a parameter: the vector has n + n cols entries
  OperatingParameter param = OperatingParameter::none;
  double impact_v_sens[2][4] = {{0, 0, 0, 0}, {0, 0, 0, 0}};  // dv-/dy0 of each flank's episode, m/s
  // The error weights of the state times sqrt(N / n) (and of Phi times sqrt(N / n^2) where it is
  // controlled) keep each part's RMS norm what it would be alone: the state takes the same steps.
  double state_weight = 1, phi_weight = 0;
};

// The user data of CVODE's callbacks.
struct RhsContext {
  const GearPairModel* model = nullptr;
  ContactMemory memory;
  Sensitivity sens;
  // CVODE's error weights are 1 / (rtol |y_i| + atol_i), these scaled by a factor during a
  // transient's start (CvodeIntegrator::scale_tolerances)
  double rtol = 0;
  double atol[4] = {0, 0, 0, 0};
  // CVODE evaluates the right-hand side, roots and outputs repeatedly at one time: cache by tau
  double cached_tau = std::numeric_limits<double>::quiet_NaN();
  Excitation cached{};
  const Excitation& excitation(double tau) {
    if (tau != cached_tau) {
      cached = model->excitation(tau);
      cached_tau = tau;
    }
    return cached;
  }
};

class CvodeIntegrator {
 public:
  CvodeIntegrator(const GearPairModel& model, const SimulationOptions& opt, double tau0, const std::vector<double>& y0);

  // One internal step towards tau_end (a stop time): the CVode flag, the time reached in tret.
  int step(double tau_end, double* tret);
  void set_stop_time(double tau_end);
  void check(int flag, const char* call, double tau) const;
  // Dense output of the state at tau within the last step (into out[0..n)).
  void state_at(double tau, double* out);
  // CVodeGetRootInfo of the last root return (at tau).
  void root_info(int* info, double tau) const;
  // Restart at tau from the current state (new step history, kink roots re-armed for the flank
  // in contact).
  void restart(double tau, Flank in_contact, SolverStats& s);
  // rtol and atol times `factor` from the next error weights on (1: the options' tolerances).
  void scale_tolerances(double factor);
  // The impact memory of flank f set to v- = v_m_per_s (0: the episode ended) at tau; with the
  // variational equations also its sensitivity, the entry time moving with the state where
  // `located` (a root: g = 0 there) and fixed at the step end otherwise (a resynced event).
  void set_impact_velocity(double tau, Flank f, double v_m_per_s, bool located);
  // Phi = d y / d y0 at the current time, n x n row-major (state_jacobian only).
  std::vector<double> state_jacobian() const;
  // d y / d p at the current time (parameter_sensitivity only): per rev/min at a fixed pinion
  // angle (the segment's ends at fixed mesh periods), or per N m.
  std::vector<double> parameter_derivative() const;
  void accumulate_stats(SolverStats& s) const;
  long steps_so_far() const;

  double* y() { return NV_DATA_S(y_.get()); }  // serial layout (see cvode_integrator.cpp)
  const double* y() const { return NV_DATA_S(y_.get()); }
  int roots() const { return roots_; }
  double natural_frequency_rad_s() const { return wn_; }  // tau = wn t
  RhsContext& context() { return ctx_data_; }
  const Excitation& excitation(double tau) { return ctx_data_.excitation(tau); }

 private:
  N_Vector new_vector();
  void setup_nonlinear_solver(NonlinearSolverKind nonlinear, double tau0);

  const GearPairModel& model_;
  bool small_vector_;
  int n_;
  int length_;  // CVODE's vector: n_, or n_ + n_ cols with the variational equations
  int roots_ = 2;
  double rtol_;
  double wn_;
  RhsContext ctx_data_;
  sundials::Context ctx_;
  compat::ErrorSink sink_;
  NVectorPtr y_, tmp_;
  double base_atol_[4] = {0, 0, 0, 0};
  MatrixPtr A_;
  LinearSolverPtr ls_;
  NonlinearSolverPtr nls_;
  CvodeMemPtr mem_;  // last member: freed first
};

}  // namespace gearcore
