#include "gearcore/cvode_integrator.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>
#include <sunnonlinsol/sunnonlinsol_newton.h>

#include <algorithm>
#include <cmath>

#include "gearcore/small_nvector.hpp"

namespace gearcore {

namespace {

// Both vector kinds (small_nvector.hpp and SUNDIALS' serial one) have the serial content layout,
// so the callbacks read the data directly instead of through N_VGetArrayPointer's dispatch.
inline double* data(N_Vector v) { return NV_DATA_S(v); }

int rhs_cb(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
  auto* c = static_cast<RhsContext*>(user);
  const double* yy = data(y);
  double* yd = data(ydot);
  c->model->rhs(c->excitation(t), yy, yd, c->memory);
  for (int i = 0; i < c->model->state_size(); ++i)
    if (!std::isfinite(yd[i])) return 1;  // recoverable: CVODE retries with a smaller step
  return 0;
}

// The error weights of CVodeSVtolerances, 1 / (rtol |y_i| + atol_i), computed in one loop; the
// tolerances live in the user data so that they can change between steps (CVodeSVtolerances
// between CVode calls leaves CVODE 6 without its weight function's data until a CVodeReInit).
int ewt_cb(N_Vector y, N_Vector w, void* user) {
  const auto* c = static_cast<const RhsContext*>(user);
  const double* yy = data(y);
  double* ww = data(w);
  for (int i = 0; i < c->model->state_size(); ++i) {
    const double tol = c->rtol * std::fabs(yy[i]) + c->atol[i];
    if (!(tol > 0.0)) return -1;
    ww[i] = 1.0 / tol;
  }
  return 0;
}

int jac_cb(sunrealtype t, N_Vector y, N_Vector, SUNMatrix J, void* user, N_Vector, N_Vector, N_Vector) {
  auto* c = static_cast<RhsContext*>(user);
  c->model->jacobian(c->excitation(t), data(y), SUNDenseMatrix_Data(J), c->memory);
  return 0;
}

// CVODE is told how many roots to use; the kink roots are the last two.
int root_cb(sunrealtype t, N_Vector y, sunrealtype* g, void* user) {
  auto* c = static_cast<RhsContext*>(user);
  c->model->roots(c->excitation(t), data(y), g, c->memory);
  return 0;
}

int root_cb_contact_only(sunrealtype t, N_Vector y, sunrealtype* g, void* user) {
  auto* c = static_cast<RhsContext*>(user);
  double all[GearPairModel::kRootCount];
  c->model->roots(c->excitation(t), data(y), all, c->memory);
  g[0] = all[0];
  g[1] = all[1];
  return 0;
}

}  // namespace

CvodeIntegrator::CvodeIntegrator(const GearPairModel& model, const SimulationOptions& opt, double tau0,
                                 const std::vector<double>& y0)
    : model_(model), small_vector_(opt.small_vector), n_(model.state_size()), rtol_(opt.rtol), wn_(model.natural_frequency_rad_s()) {
  ctx_data_.model = &model;
  y_.reset(new_vector());
  std::copy(y0.begin(), y0.end(), y());
  IntegratorMethod method = opt.method;
  NonlinearSolverKind nonlinear = opt.nonlinear;
  if (method == IntegratorMethod::automatic) {  // measured: Adams/fixed point unless stiff (README)
    method = model.stiff() ? IntegratorMethod::bdf : IntegratorMethod::adams;
    nonlinear = model.stiff() ? NonlinearSolverKind::newton : NonlinearSolverKind::fixed_point;
  }
  mem_.reset(CVodeCreate(method == IntegratorMethod::adams ? CV_ADAMS : CV_BDF, ctx_));
  check_created(mem_.get(), "CVodeCreate");
  check(compat::install_error_sink(ctx_, mem_.get(), &sink_), "install error handler", tau0);
  check(CVodeInit(mem_.get(), rhs_cb, tau0, y_.get()), "CVodeInit", tau0);
  check(CVodeSetUserData(mem_.get(), &ctx_data_), "CVodeSetUserData", tau0);
  for (int i = 0; i < n_; ++i)  // state layout: displacement, velocity (, twist, twist rate)
    base_atol_[i] = (i % 2 == 1) ? opt.atol * opt.velocity_atol_factor : opt.atol;
  scale_tolerances(1.0);
  check(CVodeWFtolerances(mem_.get(), ewt_cb), "CVodeWFtolerances", tau0);
  setup_nonlinear_solver(nonlinear, tau0);
  // kink roots only pay off when the integration restarts at them
  roots_ = (opt.kink_roots && opt.restart_at_events) ? GearPairModel::kRootCount : 2;
  model.arm_kink_roots(excitation(tau0), y0.data(), model.flank(excitation(tau0), y0.data()), ctx_data_.memory);
  check(CVodeRootInit(mem_.get(), roots_, roots_ == GearPairModel::kRootCount ? root_cb : root_cb_contact_only),
        "CVodeRootInit", tau0);
  check(CVodeSetNoInactiveRootWarn(mem_.get()), "CVodeSetNoInactiveRootWarn", tau0);
  check(CVodeSetMaxNumSteps(mem_.get(), 100000), "CVodeSetMaxNumSteps", tau0);
  if (opt.max_step_mesh_periods > 0) {
    const double hmax = opt.max_step_mesh_periods * wn_ / model.mesh_frequency_hz();
    check(CVodeSetMaxStep(mem_.get(), hmax), "CVodeSetMaxStep", tau0);
  }
}

void CvodeIntegrator::setup_nonlinear_solver(NonlinearSolverKind nonlinear, double tau0) {
  if (nonlinear == NonlinearSolverKind::newton) {
    A_.reset(SUNDenseMatrix(n_, n_, ctx_));
    check_created(A_.get(), "SUNDenseMatrix");
    ls_.reset(SUNLinSol_Dense(y_.get(), A_.get(), ctx_));
    check_created(ls_.get(), "SUNLinSol_Dense");
    check(CVodeSetLinearSolver(mem_.get(), ls_.get(), A_.get()), "CVodeSetLinearSolver", tau0);
    check(CVodeSetJacFn(mem_.get(), jac_cb), "CVodeSetJacFn", tau0);
    nls_.reset(SUNNonlinSol_Newton(y_.get(), ctx_));
    check_created(nls_.get(), "SUNNonlinSol_Newton");
  } else {
    nls_.reset(SUNNonlinSol_FixedPoint(y_.get(), 0, ctx_));
    check_created(nls_.get(), "SUNNonlinSol_FixedPoint");
  }
  check(CVodeSetNonlinearSolver(mem_.get(), nls_.get()), "CVodeSetNonlinearSolver", tau0);
}

// Every other vector CVODE and its solvers need is cloned from these.
N_Vector CvodeIntegrator::new_vector() {
  N_Vector v = small_vector_ ? make_small_vector(n_, ctx_) : N_VNew_Serial(n_, ctx_);
  check_created(v, small_vector_ ? "make_small_vector" : "N_VNew_Serial");
  return v;
}

void CvodeIntegrator::check(int flag, const char* call, double tau) const {
  check_cvode_flag(flag, call, tau / wn_, &sink_);
}

int CvodeIntegrator::step(double tau_end, double* tret) {
  return CVode(mem_.get(), tau_end, y_.get(), tret, CV_ONE_STEP);
}

void CvodeIntegrator::set_stop_time(double tau_end) {
  check(CVodeSetStopTime(mem_.get(), tau_end), "CVodeSetStopTime", tau_end);
}

void CvodeIntegrator::state_at(double tau, double* out) {
  if (!tmp_) tmp_.reset(new_vector());
  check(CVodeGetDky(mem_.get(), tau, 0, tmp_.get()), "CVodeGetDky", tau);
  std::copy(data(tmp_.get()), data(tmp_.get()) + n_, out);
}

void CvodeIntegrator::root_info(int* info, double tau) const {
  check(CVodeGetRootInfo(mem_.get(), info), "CVodeGetRootInfo", tau);
}

void CvodeIntegrator::accumulate_stats(SolverStats& s) const {
  long v = 0;
  CVodeGetNumSteps(mem_.get(), &v); s.steps += v;
  CVodeGetNumRhsEvals(mem_.get(), &v); s.rhs_evals += v;
  CVodeGetNumNonlinSolvIters(mem_.get(), &v); s.nonlinear_iterations += v;
  CVodeGetNumErrTestFails(mem_.get(), &v); s.error_test_failures += v;
  if (A_) { CVodeGetNumJacEvals(mem_.get(), &v); s.jac_evals += v; }
}

long CvodeIntegrator::steps_so_far() const {
  long steps = 0;
  CVodeGetNumSteps(mem_.get(), &steps);
  return steps;
}

void CvodeIntegrator::scale_tolerances(double factor) {
  ctx_data_.rtol = factor * rtol_;
  for (int i = 0; i < n_; ++i) ctx_data_.atol[i] = factor * base_atol_[i];
}

void CvodeIntegrator::restart(double tau, Flank in_contact, SolverStats& s) {
  accumulate_stats(s);
  model_.arm_kink_roots(excitation(tau), y(), in_contact, ctx_data_.memory);
  check(CVodeReInit(mem_.get(), tau, y_.get()), "CVodeReInit", tau);
  s.restarts++;
}

}  // namespace gearcore
