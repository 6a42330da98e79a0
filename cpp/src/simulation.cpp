#include "gearcore/simulation.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>
#include <sunnonlinsol/sunnonlinsol_newton.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <sstream>

#include "gearcore/cvode_owner.hpp"
#include "gearcore/errors.hpp"
#include "gearcore/small_nvector.hpp"

namespace gearcore {

void check_cvode_flag(int flag, const char* call, double time_s, const compat::ErrorSink* sink) {
  if (flag >= 0) return;
  std::ostringstream os;
  os << call << " failed with " << compat::cvode_flag_name(flag) << " at t = " << format_number(time_s) << " s";
  if (sink && !sink->last_message.empty()) os << ": " << sink->last_message;
  throw SolverError(os.str(), time_s);
}

void check_created(const void* ptr, const char* call) {
  if (!ptr) throw SolverError(std::string(call) + " returned NULL (out of memory?)", 0.0);
}

void validate(const SimulationOptions& o) {
  auto bad = [](const std::string& key, const std::string& expected, double v) {
    throw ConfigError(key + ": expected " + expected + ", got " + format_number(v));
  };
  if (o.revolutions < 1 || o.revolutions > 10000) bad("revolutions", "an integer in 1..10000", o.revolutions);
  if (o.samples_per_mesh < 1 || o.samples_per_mesh > 100000)
    bad("samples_per_mesh", "an integer in 1..100000", o.samples_per_mesh);
  if (!(o.rtol > 0 && o.rtol < 1)) bad("rtol", "a relative tolerance in (0, 1)", o.rtol);
  if (!(o.sample_interval_s >= 0 && std::isfinite(o.sample_interval_s)))
    bad("sample_interval_s", "a finite interval >= 0 s (0: use samples_per_mesh)", o.sample_interval_s);
  if (!(o.atol > 0 && std::isfinite(o.atol))) bad("atol", "a finite absolute tolerance > 0", o.atol);
  if (!(o.velocity_atol_factor > 0 && std::isfinite(o.velocity_atol_factor)))
    bad("velocity_atol_factor", "a finite number > 0", o.velocity_atol_factor);
  if (!(o.max_step_mesh_periods >= 0 && std::isfinite(o.max_step_mesh_periods)))
    bad("max_step_mesh_periods", "a finite number >= 0", o.max_step_mesh_periods);
  if (!(o.transient_time_constants >= 0 && std::isfinite(o.transient_time_constants)))
    bad("transient_time_constants", "a finite number >= 0", o.transient_time_constants);
  if (o.min_transient_mesh_periods < 0) bad("min_transient_mesh_periods", "an integer >= 0", o.min_transient_mesh_periods);
  if (o.max_transient_revolutions < 0) bad("max_transient_revolutions", "an integer >= 0", o.max_transient_revolutions);
  if (o.max_extra_revolutions < 0) bad("max_extra_revolutions", "an integer >= 0", o.max_extra_revolutions);
  if (!(o.periodicity_tolerance > 0)) bad("periodicity_tolerance", "a number > 0", o.periodicity_tolerance);
  if (o.max_steps < 1) bad("max_steps", "an integer >= 1", static_cast<double>(o.max_steps));
  if (o.max_events_per_mesh_period < 2)
    bad("max_events_per_mesh_period", "an integer >= 2", o.max_events_per_mesh_period);
  for (double v : o.initial_state)
    if (!std::isfinite(v)) bad("initial_state", "finite values", v);
}

namespace {

int rhs_cb(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
  const auto* m = static_cast<const GearPairModel*>(user);
  const double* yy = N_VGetArrayPointer(y);
  double* yd = N_VGetArrayPointer(ydot);
  m->rhs(t, yy, yd);
  for (int i = 0; i < m->state_size(); ++i)
    if (!std::isfinite(yd[i])) return 1;  // recoverable: CVODE retries with a smaller step
  return 0;
}

int jac_cb(sunrealtype t, N_Vector y, N_Vector, SUNMatrix J, void* user, N_Vector, N_Vector, N_Vector) {
  const auto* m = static_cast<const GearPairModel*>(user);
  m->jacobian(t, N_VGetArrayPointer(y), SUNDenseMatrix_Data(J));
  return 0;
}

int root_cb(sunrealtype t, N_Vector y, sunrealtype* g, void* user) {
  const auto* m = static_cast<const GearPairModel*>(user);
  double all[GearPairModel::kRootCount];
  m->roots(t, N_VGetArrayPointer(y), all);
  // the kink roots are the last two; CVODE is told how many to use
  for (int i = 0; i < GearPairModel::kRootCount; ++i) g[i] = all[i];
  return 0;
}

int root_cb_contact_only(sunrealtype t, N_Vector y, sunrealtype* g, void* user) {
  const auto* m = static_cast<const GearPairModel*>(user);
  double all[GearPairModel::kRootCount];
  m->roots(t, N_VGetArrayPointer(y), all);
  g[0] = all[0];
  g[1] = all[1];
  return 0;
}

// One CVODE integration with its owners; destroyed in reverse order (memory before solvers).
class Integrator {
 public:
  Integrator(GearPairModel& model, const SimulationOptions& opt, double tau0, const std::vector<double>& y0)
      : model_(model), small_vector_(opt.small_vector), n_(model.state_size()) {
    const double wn = model.natural_frequency_rad_s();
    y_.reset(new_vector());
    std::copy(y0.begin(), y0.end(), N_VGetArrayPointer(y_.get()));
    IntegratorMethod method = opt.method;
    NonlinearSolverKind nonlinear = opt.nonlinear;
    if (method == IntegratorMethod::automatic) {  // measured: Adams/fixed point unless stiff (README)
      method = model.stiff() ? IntegratorMethod::bdf : IntegratorMethod::adams;
      nonlinear = model.stiff() ? NonlinearSolverKind::newton : NonlinearSolverKind::fixed_point;
    }
    const int lmm = method == IntegratorMethod::adams ? CV_ADAMS : CV_BDF;
    mem_.reset(CVodeCreate(lmm, ctx_));
    check_created(mem_.get(), "CVodeCreate");
    check(compat::install_error_sink(ctx_, mem_.get(), &sink_), "install error handler", tau0 / wn);
    check(CVodeInit(mem_.get(), rhs_cb, tau0, y_.get()), "CVodeInit", tau0 / wn);
    check(CVodeSetUserData(mem_.get(), &model_), "CVodeSetUserData", tau0 / wn);
    atol_.reset(new_vector());
    for (int i = 0; i < n_; ++i)  // state layout: displacement, velocity (, twist, twist rate)
      N_VGetArrayPointer(atol_.get())[i] = (i % 2 == 1) ? opt.atol * opt.velocity_atol_factor : opt.atol;
    check(CVodeSVtolerances(mem_.get(), opt.rtol, atol_.get()), "CVodeSVtolerances", tau0 / wn);
    if (nonlinear == NonlinearSolverKind::newton) {
      A_.reset(SUNDenseMatrix(n_, n_, ctx_));
      check_created(A_.get(), "SUNDenseMatrix");
      ls_.reset(SUNLinSol_Dense(y_.get(), A_.get(), ctx_));
      check_created(ls_.get(), "SUNLinSol_Dense");
      check(CVodeSetLinearSolver(mem_.get(), ls_.get(), A_.get()), "CVodeSetLinearSolver", tau0 / wn);
      check(CVodeSetJacFn(mem_.get(), jac_cb), "CVodeSetJacFn", tau0 / wn);
      nls_.reset(SUNNonlinSol_Newton(y_.get(), ctx_));
      check_created(nls_.get(), "SUNNonlinSol_Newton");
    } else {
      nls_.reset(SUNNonlinSol_FixedPoint(y_.get(), 0, ctx_));
      check_created(nls_.get(), "SUNNonlinSol_FixedPoint");
    }
    check(CVodeSetNonlinearSolver(mem_.get(), nls_.get()), "CVodeSetNonlinearSolver", tau0 / wn);
    // kink roots only pay off when the integration restarts at them
    roots_ = (opt.kink_roots && opt.restart_at_events) ? GearPairModel::kRootCount : 2;
    model.arm_kink_roots(tau0, y0.data());
    check(CVodeRootInit(mem_.get(), roots_, roots_ == GearPairModel::kRootCount ? root_cb : root_cb_contact_only), "CVodeRootInit",
          tau0 / wn);
    check(CVodeSetNoInactiveRootWarn(mem_.get()), "CVodeSetNoInactiveRootWarn", tau0 / wn);
    check(CVodeSetMaxNumSteps(mem_.get(), 100000), "CVodeSetMaxNumSteps", tau0 / wn);
    if (opt.max_step_mesh_periods > 0) {
      const double hmax = opt.max_step_mesh_periods * wn / model.mesh_frequency_hz();
      check(CVodeSetMaxStep(mem_.get(), hmax), "CVodeSetMaxStep", tau0 / wn);
    }
  }

  void check(int flag, const char* call, double t_s) const { check_cvode_flag(flag, call, t_s, &sink_); }
  void* mem() const { return mem_.get(); }
  double* y() { return N_VGetArrayPointer(y_.get()); }
  N_Vector yvec() { return y_.get(); }
  int roots() const { return roots_; }

  // Dense output of the state at tau within the last step.
  void state_at(double tau, double* out) {
    if (!tmp_) {
      tmp_.reset(new_vector());
    }
    check(CVodeGetDky(mem_.get(), tau, 0, tmp_.get()), "CVodeGetDky", tau / model_.natural_frequency_rad_s());
    std::copy(N_VGetArrayPointer(tmp_.get()), N_VGetArrayPointer(tmp_.get()) + n_, out);
  }

  void accumulate_stats(SolverStats& s) {
    long v = 0;
    CVodeGetNumSteps(mem_.get(), &v); s.steps += v;
    CVodeGetNumRhsEvals(mem_.get(), &v); s.rhs_evals += v;
    CVodeGetNumNonlinSolvIters(mem_.get(), &v); s.nonlinear_iterations += v;
    CVodeGetNumErrTestFails(mem_.get(), &v); s.error_test_failures += v;
    if (A_) { CVodeGetNumJacEvals(mem_.get(), &v); s.jac_evals += v; }
  }

  void restart(double tau, SolverStats& s) {
    accumulate_stats(s);
    model_.arm_kink_roots(tau, y());
    check(CVodeReInit(mem_.get(), tau, y_.get()), "CVodeReInit", tau / model_.natural_frequency_rad_s());
    s.restarts++;
  }

 private:
  // Every other vector CVODE and its solvers need is cloned from these.
  N_Vector new_vector() {
    N_Vector v = small_vector_ ? make_small_vector(n_, ctx_) : N_VNew_Serial(n_, ctx_);
    check_created(v, small_vector_ ? "make_small_vector" : "N_VNew_Serial");
    return v;
  }

  GearPairModel& model_;
  bool small_vector_;
  int n_;
  int roots_ = 2;
  sundials::Context ctx_;
  compat::ErrorSink sink_;
  NVectorPtr y_, tmp_, atol_;
  MatrixPtr A_;
  LinearSolverPtr ls_;
  NonlinearSolverPtr nls_;
  CvodeMemPtr mem_;  // last member: freed first
};

// Golden-section search for the maximum of f on [a, b] (f unimodal there).
template <class F>
std::pair<double, double> golden_max(F&& f, double a, double b, double fa_hint_t, double fa_hint) {
  const double gr = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - gr * (b - a), d = a + gr * (b - a);
  double fc = f(c), fd = f(d);
  for (int it = 0; it < 60 && (b - a) > 1e-14 * std::max(1.0, std::fabs(a)); ++it) {
    if (fc > fd) {
      b = d; d = c; fd = fc; c = b - gr * (b - a); fc = f(c);
    } else {
      a = c; c = d; fc = fd; d = a + gr * (b - a); fd = f(d);
    }
  }
  double t = fc > fd ? c : d, v = std::max(fc, fd);
  if (fa_hint > v) { t = fa_hint_t; v = fa_hint; }
  return {t, v};
}

class Run {
 public:
  Run(const ModelConfig& config, const OperatingPoint& op, const SimulationOptions& opt)
      : model_(config, op), opt_(opt) {
    validate(opt);
    wn_ = model_.natural_frequency_rad_s();
    n_ = model_.state_size();
    tau_mesh_ = wn_ / model_.mesh_frequency_hz();
    tau_rev_ = wn_ / model_.shaft_frequency_hz();
    if (!opt.initial_state.empty() && static_cast<int>(opt.initial_state.size()) != n_) {
      throw ConfigError("initial_state: expected " + std::to_string(n_) + " values for this model, got " +
                        std::to_string(opt.initial_state.size()));
    }
  }

  SimulationResult run() {
    SimulationResult res;
    // transient: decay times of the slowest linear mode, bounded below and above
    const double t_mesh = 1.0 / model_.mesh_frequency_hz(), t_rev = 1.0 / model_.shaft_frequency_hz();
    // 0 time constants means no decay-based transient, even for an undamped model (0 * inf)
    double ttr = opt_.transient_time_constants > 0 ? opt_.transient_time_constants * model_.decay_time_s() : 0.0;
    ttr = std::max(ttr, opt_.min_transient_mesh_periods * t_mesh);
    ttr = std::min(ttr, opt_.max_transient_revolutions * t_rev);
    double tau0;
    std::vector<double> y0;
    if (opt_.initial_state.empty()) {
      tau0 = -ttr * wn_;
      y0 = model_.static_state(tau0);
    } else {
      // a state given at a marker instant starts a whole number of revolutions before the record
      const double revs = std::max(1.0, std::ceil(ttr / t_rev - 1e-9));
      tau0 = -revs * tau_rev_;
      y0 = opt_.initial_state;
    }
    res.transient_s = -tau0 / wn_;
    integ_ = std::make_unique<Integrator>(model_, opt_, tau0, y0);
    tau_ = tau0;
    tracked_ = model_.flank(tau0, y0.data());
    integrate(0.0, nullptr);

    const double tau_record = opt_.revolutions * tau_rev_;
    // samples t_k = k dt with t_k < record length: the grid k / fs of a rig record that long
    const long n_samples = opt_.sample_interval_s > 0
                               ? static_cast<long>(std::ceil(tau_record / (opt_.sample_interval_s * wn_) - 1e-9))
                               : static_cast<long>(opt_.revolutions) * model_.pinion_teeth() * opt_.samples_per_mesh;
    std::vector<double> start(n_);
    for (int attempt = 0;; ++attempt) {
      rec_start_ = tau_;
      std::copy(integ_->y(), integ_->y() + n_, start.begin());
      prepare_record(res, n_samples);
      integrate(rec_start_ + tau_record, &res);
      res.extra_revolutions = attempt * opt_.revolutions;
      if (!model_.revolution_periodic()) {
        res.periodic = false;
        res.periodicity_residual = std::numeric_limits<double>::quiet_NaN();
        break;
      }
      res.periodicity_residual = periodicity_residual(start, res);
      res.periodic = is_periodic(start);
      if (res.periodic || attempt >= opt_.max_extra_revolutions) break;
    }
    finish(res);
    return res;
  }

 private:
  void prepare_record(SimulationResult& res, long n) {
    res.time_s.assign(n, 0.0);
    res.x.assign(n, 0.0);
    res.dx_dtau.assign(n, 0.0);
    res.contact.assign(n, 0);
    res.dmf_N.assign(n, 0.0);
    res.events.clear();
    state_min_.assign(n_, std::numeric_limits<double>::infinity());
    state_max_.assign(n_, -std::numeric_limits<double>::infinity());
    next_sample_ = 0;
    n_samples_ = n;
    sample_dtau_ = opt_.sample_interval_s > 0 ? opt_.sample_interval_s * wn_ : tau_mesh_ / opt_.samples_per_mesh;
    best_force_ = -1.0;
    best_tau_ = rec_start_;
    last_force_ = force_at_state(rec_start_, integ_->y());
    consider_max(rec_start_, last_force_);
  }

  double force_at_state(double tau, const double* y) const {
    return std::fabs(model_.contact_force(model_.excitation(tau), y));
  }

  void consider_max(double tau, double f) {
    if (f > best_force_) { best_force_ = f; best_tau_ = tau; }
  }

  // Samples and the force maximum on [ta, tb], which lies inside the last CVODE step.
  void cover(double ta, double tb, SimulationResult& res) {
    std::vector<double>& buf = buf_;
    buf.resize(n_);
    while (next_sample_ < n_samples_) {
      const double ts = rec_start_ + next_sample_ * sample_dtau_;
      if (ts > tb) break;
      const double tq = std::max(ts, ta);
      integ_->state_at(tq, buf.data());
      Flank f;
      const double force = model_.contact_force(model_.excitation(tq), buf.data(), &f);
      res.time_s[next_sample_] = (ts - rec_start_) / wn_;
      res.x[next_sample_] = buf[0];
      res.dx_dtau[next_sample_] = buf[1];
      res.contact[next_sample_] = static_cast<std::int8_t>(f);
      res.dmf_N[next_sample_] = force * model_.force_scale_N();
      for (int i = 0; i < n_; ++i) {
        state_min_[i] = std::min(state_min_[i], buf[i]);
        state_max_[i] = std::max(state_max_[i], buf[i]);
      }
      ++next_sample_;
    }
    if (tb <= ta) return;
    // The force maximum: a look at the step's ends; a full search only when the step could hold a
    // new maximum (an end within 1 % of the best so far: steps are a small fraction of any
    // oscillation, so an interior peak rises far less than that above both ends).
    const double fb = force_at_state(tb, integ_->y());
    const double fa = last_force_;
    last_force_ = fb;
    consider_max(tb, fb);
    if (std::max(fa, fb) < 0.99 * best_force_) return;
    constexpr int kScan = 8;
    double fs[kScan + 1];
    int jbest = 0;
    for (int j = 0; j <= kScan; ++j) {
      const double t = ta + (tb - ta) * j / kScan;
      integ_->state_at(t, buf.data());
      fs[j] = force_at_state(t, buf.data());
      if (fs[j] > fs[jbest]) jbest = j;
    }
    const double lo = ta + (tb - ta) * std::max(0, jbest - 1) / kScan;
    const double hi = ta + (tb - ta) * std::min(kScan, jbest + 1) / kScan;
    auto f = [&](double t) {
      integ_->state_at(t, buf.data());
      return force_at_state(t, buf.data());
    };
    const auto [tm, vm] = golden_max(f, lo, hi, ta + (tb - ta) * jbest / kScan, fs[jbest]);
    consider_max(tm, vm);
  }

  // "(rpm R, torque T N*m)" for error messages
  std::string where() const {
    return "(rpm " + format_number(model_.shaft_frequency_hz() * 60.0) + ", torque " +
           format_number(model_.static_mesh_force_N() * model_.base_radius_pinion_m()) + " N*m)";
  }

  void record_event(double tau, Flank f, bool entry, double rate, SimulationResult* res) {
    stats_.contact_events++;
    // flood guard: too many events within one mesh period is chatter the model cannot resolve
    event_times_.push_back(tau);
    while (static_cast<int>(event_times_.size()) > opt_.max_events_per_mesh_period) event_times_.pop_front();
    if (static_cast<int>(event_times_.size()) == opt_.max_events_per_mesh_period &&
        tau - event_times_.front() < tau_mesh_) {
      std::ostringstream os;
      os << "contact chatter: " << opt_.max_events_per_mesh_period << " contact events within one mesh period at t = "
         << format_number(tau / wn_) << " s (rpm " << format_number(model_.shaft_frequency_hz() * 60.0)
         << ", torque " << format_number(model_.static_mesh_force_N() * model_.base_radius_pinion_m())
         << " N*m); raise max_events_per_mesh_period or add damping";
      throw SolverError(os.str(), tau / wn_);
    }
    if (model_.impact_mode()) model_.set_impact_velocity(f, entry ? std::max(std::fabs(rate), 0.0) : 0.0);
    if (res) res->events.push_back({(tau - rec_start_) / wn_, f, entry, rate});
  }

  // Handle a root return at tau; returns true when the integration should restart there.
  bool handle_roots(double tau, SimulationResult* res) {
    int info[GearPairModel::kRootCount] = {0, 0, 0, 0};
    integ_->check(CVodeGetRootInfo(integ_->mem(), info), "CVodeGetRootInfo", tau / wn_);
    stats_.root_returns++;
    const double* y = integ_->y();
    bool restart = false;
    auto rate = [&](Flank f) { return model_.penetration_rate_m_per_s(tau, y, f); };
    // exits before entries so a drive exit and back entry at one instant keep order
    if (info[0] == -1 && tracked_ == Flank::drive) {
      record_event(tau, Flank::drive, false, rate(Flank::drive), res);
      tracked_ = Flank::none;
      restart = true;
    }
    if (info[1] == 1 && tracked_ == Flank::back) {
      record_event(tau, Flank::back, false, rate(Flank::back), res);
      tracked_ = Flank::none;
      restart = true;
    }
    if (info[0] == 1 && tracked_ != Flank::drive) {
      record_event(tau, Flank::drive, true, rate(Flank::drive), res);
      tracked_ = Flank::drive;
      restart = true;
    }
    if (info[1] == -1 && tracked_ != Flank::back) {
      record_event(tau, Flank::back, true, rate(Flank::back), res);
      tracked_ = Flank::back;
      restart = true;
    }
    if (integ_->roots() > 2) {
      if ((info[2] != 0 && tracked_ == Flank::drive) || (info[3] != 0 && tracked_ == Flank::back)) {
        stats_.kink_roots++;
        restart = true;
      }
    }
    return restart && opt_.restart_at_events;
  }

  // Resynchronise the tracked flank with the state at a step end (a pair of crossings inside one
  // step is invisible to sign-change rootfinding; the right-hand side is state-based regardless).
  void resync(double tau, SimulationResult* res) {
    const Flank actual = model_.flank(tau, integ_->y());
    if (actual == tracked_) return;
    stats_.resynced_events++;
    if (tracked_ != Flank::none) record_event(tau, tracked_, false, model_.penetration_rate_m_per_s(tau, integ_->y(), tracked_), res);
    if (actual != Flank::none) record_event(tau, actual, true, model_.penetration_rate_m_per_s(tau, integ_->y(), actual), res);
    tracked_ = actual;
  }

  void integrate(double tau_end, SimulationResult* res) {
    void* mem = integ_->mem();
    integ_->check(CVodeSetStopTime(mem, tau_end), "CVodeSetStopTime", tau_ / wn_);
    long stalled = 0;
    while (tau_ < tau_end) {
      double tret = tau_;
      const int flag = CVode(mem, tau_end, integ_->yvec(), &tret, CV_ONE_STEP);
      if (flag < 0) {
        integ_->check(flag, ("CVode " + where()).c_str(), tret / wn_);
      }
      if (res) cover(tau_, tret, *res);
      stalled = (tret - tau_ <= 1e-13 * std::max(1.0, std::fabs(tret))) ? stalled + 1 : 0;
      if (stalled > 1000)
        throw SolverError("CVode made no progress over 1000 returns at t = " + format_number(tret / wn_) + " s " +
                              where(), tret / wn_);
      tau_ = tret;
      if (flag == CV_ROOT_RETURN) {
        if (handle_roots(tret, res)) {
          integ_->restart(tret, stats_);
          integ_->check(CVodeSetStopTime(mem, tau_end), "CVodeSetStopTime", tret / wn_);
        }
      } else {
        resync(tret, res);
      }
      long steps = 0;
      CVodeGetNumSteps(mem, &steps);
      if (stats_.steps + steps > opt_.max_steps)
        throw SolverError("more than max_steps = " + std::to_string(opt_.max_steps) + " internal steps at t = " +
                              format_number(tret / wn_) + " s " + where() +
                              (opt_.method != IntegratorMethod::bdf ? "; a stiff case may want method=\"bdf\"" : ""),
                          tret / wn_);
      if (flag == CV_TSTOP_RETURN) break;
    }
    tau_ = tau_end;
  }

  double periodicity_residual(const std::vector<double>& start, const SimulationResult&) const {
    double r = 0.0;
    for (int i = 0; i < n_; ++i) {
      const double range = std::max(state_max_[i] - state_min_[i], 1e-6 * std::max(1.0, std::fabs(start[i])));
      r = std::max(r, std::fabs(integ_->y()[i] - start[i]) / range);
    }
    return r;
  }

  // Periodic when every state returns to its start within the tolerance of its range, plus an
  // allowance for the integrator's own error (a state that barely moves, like a stiff shaft's twist,
  // cannot return closer than its absolute tolerance).
  bool is_periodic(const std::vector<double>& start) const {
    for (int i = 0; i < n_; ++i) {
      const double range = state_max_[i] - state_min_[i];
      const double atol = (i % 2 == 1) ? opt_.atol * opt_.velocity_atol_factor : opt_.atol;
      const double allowance = opt_.periodicity_tolerance * range + 100.0 * (opt_.rtol * std::fabs(start[i]) + atol);
      if (!(std::fabs(integ_->y()[i] - start[i]) <= allowance)) return false;
    }
    return true;
  }

  void finish(SimulationResult& res) {
    integ_->accumulate_stats(stats_);
    res.stats = stats_;
    const double B = model_.half_backlash_m(), rb1 = model_.base_radius_pinion_m();
    res.dte_m.resize(res.x.size());
    res.dte_rad.resize(res.x.size());
    for (std::size_t i = 0; i < res.x.size(); ++i) {
      res.dte_m[i] = res.x[i] * B;
      res.dte_rad[i] = res.x[i] * B / rb1;
    }
    res.smf_N = model_.static_mesh_force_N();
    res.max_dmf_N = best_force_ * model_.force_scale_N();
    res.max_dmf_time_s = (best_tau_ - rec_start_) / wn_;
    res.df = res.smf_N > 0 ? res.max_dmf_N / res.smf_N : std::numeric_limits<double>::infinity();
    res.separations = res.back_impacts = 0;
    for (const auto& e : res.events) {
      if (e.flank == Flank::drive && !e.entry) res.separations++;
      if (e.flank == Flank::back && e.entry) res.back_impacts++;
    }
    res.revolutions = opt_.revolutions;
    res.samples_per_mesh = opt_.samples_per_mesh;
    res.mesh_frequency_hz = model_.mesh_frequency_hz();
    res.shaft_frequency_hz = model_.shaft_frequency_hz();
    res.natural_frequency_hz = wn_ / (2.0 * M_PI);
    res.final_state.assign(integ_->y(), integ_->y() + n_);
  }

  GearPairModel model_;
  const SimulationOptions& opt_;
  std::unique_ptr<Integrator> integ_;
  double wn_, tau_mesh_, tau_rev_, tau_ = 0, rec_start_ = 0;
  int n_;
  Flank tracked_ = Flank::none;
  SolverStats stats_;
  std::deque<double> event_times_;
  long next_sample_ = 0, n_samples_ = 0;
  double sample_dtau_ = 1;
  double best_force_ = -1, best_tau_ = 0, last_force_ = 0;
  std::vector<double> state_min_, state_max_, buf_;
};

}  // namespace

SimulationResult simulate(const ModelConfig& config, const OperatingPoint& op, const SimulationOptions& options) {
  Run run(config, op, options);
  return run.run();
}

}  // namespace gearcore
