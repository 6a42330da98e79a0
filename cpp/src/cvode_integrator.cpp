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

// Phi' = J Phi (+ df/dD dD/dy0 in an impact-mode episode): Phi column-major after the state;
// S' = J S + df/dp in the column after it.
void variational_rhs(RhsContext& c, double tau, const Excitation& ex, const double* y, double* ydot) {
  const int n = c.sens.n;
  double J[16];
  c.model->jacobian(ex, y, J, c.memory);
  const double* phi = y + n;
  double* dphi = ydot + n;
  for (int j = 0; j < c.sens.cols; ++j)
    for (int i = 0; i < n; ++i) {
      double s = 0.0;
      for (int k = 0; k < n; ++k) s += J[i + k * n] * phi[k + j * n];
      dphi[i + j * n] = s;
    }
  if (c.sens.param != OperatingParameter::none) {
    double df_dp[4];
    c.model->rhs_parameter_derivative(c.sens.param, tau, ex, y, df_dp, c.memory);
    for (int i = 0; i < n; ++i) dphi[i + n * n] += df_dp[i];
  }
  double col[4];
  int fi = 0;
  if (!c.model->impact_damping_column(ex, y, c.memory, col, &fi)) return;
  const double dD_dv = c.model->contact_law().damping_coefficient_derivative(c.memory.impact_v_m_per_s[fi]);
  if (dD_dv == 0.0) return;
  for (int j = 0; j < n; ++j) {
    const double dD = dD_dv * c.sens.impact_v_sens[fi][j];
    for (int i = 0; i < n; ++i) dphi[i + j * n] += col[i] * dD;
  }
}

int rhs_cb(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
  auto* c = static_cast<RhsContext*>(user);
  const double* yy = data(y);
  double* yd = data(ydot);
  const Excitation& ex = c->excitation(t);
  c->model->rhs(ex, yy, yd, c->memory);
  int length = c->model->state_size();
  if (c->sens.on) {
    variational_rhs(*c, t, ex, yy, yd);
    length += length * c->sens.cols;
  }
  for (int i = 0; i < length; ++i)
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
  const int n = c->model->state_size();
  for (int i = 0; i < n; ++i) {
    const double tol = c->rtol * std::fabs(yy[i]) + c->atol[i];
    if (!(tol > 0.0)) return -1;
    ww[i] = c->sens.state_weight / tol;
  }
  if (c->sens.on)  // Phi's entries are O(1): absolute tolerance = relative; weight 0 outside the test
    for (int i = n; i < n + n * c->sens.cols; ++i)
      ww[i] = c->sens.rtol > 0 ? c->sens.phi_weight / (c->sens.rtol * (std::fabs(yy[i]) + 1.0)) : 0.0;
  return 0;
}

// With the variational equations: J on every diagonal block, the state's and each column of
// Phi's (Newton's matrix without the coupling d(J Phi)/dy, as CVODES' simultaneous corrector).
int jac_cb(sunrealtype t, N_Vector y, N_Vector, SUNMatrix J, void* user, N_Vector, N_Vector, N_Vector) {
  auto* c = static_cast<RhsContext*>(user);
  if (!c->sens.on) {
    c->model->jacobian(c->excitation(t), data(y), SUNDenseMatrix_Data(J), c->memory);
    return 0;
  }
  const int n = c->sens.n, blocks = c->sens.cols + 1, length = n * blocks;
  double Jn[16];
  c->model->jacobian(c->excitation(t), data(y), Jn, c->memory);
  double* a = SUNDenseMatrix_Data(J);
  std::fill(a, a + length * length, 0.0);
  for (int b = 0; b < blocks; ++b)
    for (int col = 0; col < n; ++col)
      for (int row = 0; row < n; ++row) a[(b * n + row) + (b * n + col) * length] = Jn[row + col * n];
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
    : model_(model), small_vector_(opt.small_vector), n_(model.state_size()),
      length_(!opt.state_jacobian ? n_ : n_ + n_ * (n_ + (opt.parameter_sensitivity != OperatingParameter::none))),
      rtol_(opt.rtol), wn_(model.natural_frequency_rad_s()) {
  ctx_data_.model = &model;
  y_.reset(new_vector());
  std::copy(y0.begin(), y0.end(), y());
  if (opt.state_jacobian) {
    Sensitivity& s = ctx_data_.sens;
    s.on = true;
    s.rtol = opt.state_jacobian_rtol;
    s.n = n_;
    s.param = opt.parameter_sensitivity;
    s.cols = n_ + (s.param != OperatingParameter::none);
    s.state_weight = std::sqrt(static_cast<double>(length_) / n_);
    s.phi_weight = std::sqrt(static_cast<double>(length_) / (n_ * s.cols));
    for (int j = 0; j < n_; ++j)
      for (int i = 0; i < n_; ++i) y()[n_ + i + j * n_] = i == j ? 1.0 : 0.0;  // Phi(t0) = I
    for (int i = 0; s.param != OperatingParameter::none && i < n_; ++i) y()[n_ + n_ * n_ + i] = 0.0;  // S(tau0)
  }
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
    A_.reset(SUNDenseMatrix(length_, length_, ctx_));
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
  N_Vector v = small_vector_ ? make_small_vector(length_, ctx_) : N_VNew_Serial(length_, ctx_);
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

void CvodeIntegrator::set_impact_velocity(double tau, Flank f, double v_m_per_s, bool located) {
  if (!model_.impact_mode()) return;
  ContactMemory& mem = ctx_data_.memory;
  mem.set_impact_velocity(f, v_m_per_s);
  Sensitivity& s = ctx_data_.sens;
  if (!s.on) return;
  double* row = s.impact_v_sens[f == Flank::back ? 1 : 0];
  for (int j = 0; j < n_; ++j) row[j] = 0.0;
  if (!(v_m_per_s > 0.0)) return;
  // v- = |r| rate_scale, r = sigma (x' - s') - b' (dimensionless): dr/dy0 = sigma Phi_1 + r' dtau*/dy0 where
  // the event g = sigma (x - s) - b = 0 moves by dtau*/dy0 = -sigma Phi_0 / g' (g' = r)
  const Excitation& ex = excitation(tau);
  const double* yy = y();
  const double* phi = yy + n_;
  const double sigma = f == Flank::back ? -1.0 : 1.0;
  const double rate = sigma * (yy[1] - ex.shift_rate) - ex.gap_rate;
  double rate_dot = 0.0;
  if (located && rate != 0.0) {
    double yd[4];
    model_.rhs(ex, yy, yd, mem);  // continuous at the boundary: either side's value
    const double h = 1e-6 * wn_ / model_.mesh_frequency_hz();  // the excitation's rates by central differences
    const Excitation ep = model_.excitation(tau + h), em = model_.excitation(tau - h);
    rate_dot = sigma * (yd[1] - (ep.shift_rate - em.shift_rate) / (2.0 * h)) - (ep.gap_rate - em.gap_rate) / (2.0 * h);
  }
  const double scale = (rate >= 0.0 ? 1.0 : -1.0) * model_.half_backlash_m() * wn_;
  for (int j = 0; j < n_; ++j) {
    double dr = sigma * phi[1 + j * n_];
    if (located && rate != 0.0) dr += rate_dot * (-sigma * phi[0 + j * n_] / rate);
    row[j] = scale * dr;
  }
}

std::vector<double> CvodeIntegrator::state_jacobian() const {
  std::vector<double> out(static_cast<std::size_t>(n_ * n_));
  const double* phi = y() + n_;
  for (int i = 0; i < n_; ++i)
    for (int j = 0; j < n_; ++j) out[i * n_ + j] = phi[i + j * n_];
  return out;
}

std::vector<double> CvodeIntegrator::parameter_derivative() const {
  std::vector<double> out(y() + n_ + n_ * n_, y() + n_ + n_ * n_ + n_);
  // F0 = T / (Rb1 k0 B); omega1 = 2 pi (rpm / 60) / wn
  const double per_unit = ctx_data_.sens.param == OperatingParameter::torque
                              ? 1.0 / (model_.base_radius_pinion_m() * model_.force_scale_N())
                              : model_.shaft_rate() / (model_.shaft_frequency_hz() * 60.0);
  for (double& v : out) v *= per_unit;
  return out;
}

void CvodeIntegrator::restart(double tau, Flank in_contact, SolverStats& s) {
  accumulate_stats(s);
  model_.arm_kink_roots(excitation(tau), y(), in_contact, ctx_data_.memory);
  check(CVodeReInit(mem_.get(), tau, y_.get()), "CVodeReInit", tau);
  s.restarts++;
}

}  // namespace gearcore
