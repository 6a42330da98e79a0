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

// The user data of CVODE's callbacks.
struct RhsContext {
  const GearPairModel* model = nullptr;
  ContactMemory memory;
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
