#include "gearcore/simulation.hpp"

#include <cvode/cvode.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <sstream>

#include "gearcore/cvode_integrator.hpp"
#include "gearcore/cvode_owner.hpp"
#include "gearcore/errors.hpp"
#include "gearcore/event_tracker.hpp"
#include "gearcore/quasi_static.hpp"
#include "gearcore/step_loop.hpp"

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
  if (!(o.quasi_static_speed_ratio >= 0 && o.quasi_static_speed_ratio < 1))
    bad("quasi_static_speed_ratio", "a speed ratio f_mesh / f_n in [0, 1) (0: always dynamic)", o.quasi_static_speed_ratio);
  if (!(o.transient_periodicity_tolerance >= 0 && std::isfinite(o.transient_periodicity_tolerance)))
    bad("transient_periodicity_tolerance", "a finite number >= 0 (0: the full transient)", o.transient_periodicity_tolerance);
  if (!(o.transient_tolerance_factor >= 1 && o.transient_tolerance_factor <= 1e6))
    bad("transient_tolerance_factor", "a factor in [1, 1e6] (1: the transient at rtol and atol throughout)", o.transient_tolerance_factor);
  if (!(o.periodicity_tolerance > 0)) bad("periodicity_tolerance", "a number > 0", o.periodicity_tolerance);
  if (o.max_steps < 1) bad("max_steps", "an integer >= 1", static_cast<double>(o.max_steps));
  if (o.max_events_per_mesh_period < 2)
    bad("max_events_per_mesh_period", "an integer >= 2", o.max_events_per_mesh_period);
  for (double v : o.initial_state)
    if (!std::isfinite(v)) bad("initial_state", "finite values", v);
  if (o.record_from_initial_state && o.initial_state.empty())
    throw ConfigError("record_from_initial_state: needs an initial_state to start the record at");
  if (o.start_mesh_period < 0) bad("start_mesh_period", "an integer >= 0", o.start_mesh_period);
  if (o.record_mesh_periods < 0 || o.record_mesh_periods > 10000000)
    bad("record_mesh_periods", "an integer in 0..10000000 (0: whole revolutions)", o.record_mesh_periods);
  if ((o.start_mesh_period > 0 || o.record_mesh_periods > 0) && !o.record_from_initial_state)
    throw ConfigError("start_mesh_period, record_mesh_periods: need record_from_initial_state (a segment from a given state)");
  if (o.state_jacobian && !o.record_from_initial_state)
    throw ConfigError("state_jacobian: needs record_from_initial_state (the derivative of final_state with respect to "
                      "initial_state, the record's start)");
  if (o.parameter_sensitivity != OperatingParameter::none && !o.state_jacobian)
    throw ConfigError("parameter_sensitivity: needs state_jacobian");
  if (!(o.state_jacobian_rtol >= 0 && o.state_jacobian_rtol < 1))
    bad("state_jacobian_rtol", "a tolerance in [0, 1) (0: outside the error test)", o.state_jacobian_rtol);
}

namespace {

// The record's length in tau = wn t: `revolutions` revolutions, or a segment of mesh periods.
double record_length_tau(const GearPairModel& model, const SimulationOptions& opt) {
  const double wn = model.natural_frequency_rad_s();
  return opt.record_mesh_periods > 0 ? opt.record_mesh_periods * wn / model.mesh_frequency_hz()
                                     : opt.revolutions * wn / model.shaft_frequency_hz();
}

// Where the integration starts: static equilibrium a transient before the record, or a given
// state at a marker a whole number of revolutions before it.
struct Start {
  double tau0;
  std::vector<double> y0;
};

Start plan_start(const GearPairModel& model, const SimulationOptions& opt) {
  const double wn = model.natural_frequency_rad_s();
  const double t_mesh = 1.0 / model.mesh_frequency_hz(), t_rev = 1.0 / model.shaft_frequency_hz();
  // transient: decay times of the slowest linear mode, bounded below and above;
  // 0 time constants means no decay-based transient, even for an undamped model (0 * inf)
  double ttr = opt.transient_time_constants > 0 ? opt.transient_time_constants * model.decay_time_s() : 0.0;
  ttr = std::max(ttr, opt.min_transient_mesh_periods * t_mesh);
  ttr = std::min(ttr, opt.max_transient_revolutions * t_rev);
  if (opt.initial_state.empty()) {
    const double tau0 = -ttr * wn;
    return {tau0, model.static_state(tau0)};
  }
  // a given state sits at a marker, so a transient is whole revolutions (at least one), or none
  // when the record is to start at that state (a shooting map)
  if (opt.record_from_initial_state) return {opt.start_mesh_period * (wn / model.mesh_frequency_hz()), opt.initial_state};
  const double revs = std::max(1.0, std::ceil(ttr / t_rev - 1e-9));
  return {-revs * (wn / model.shaft_frequency_hz()), opt.initial_state};
}

// Golden-section search for the maximum of f on [a, b] (f unimodal there), to 1e-6 of the
// bracket: near a maximum f falls off quadratically, so the value is then within ~1e-12 of it
// relative to f's variation over the bracket (itself ~1 % of f at most).
template <class F>
std::pair<double, double> golden_max(F&& f, double a, double b, double fa_hint_t, double fa_hint) {
  const double gr = 0.5 * (std::sqrt(5.0) - 1.0);
  const double width = 1e-6 * (b - a);
  double c = b - gr * (b - a), d = a + gr * (b - a);
  double fc = f(c), fd = f(d);
  for (int it = 0; it < 60 && (b - a) > width; ++it) {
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

// The smallest and largest value of every state over a stretch of the integration.
struct StateRange {
  std::vector<double> min, max;
  void reset(int n) {
    min.assign(n, std::numeric_limits<double>::infinity());
    max.assign(n, -std::numeric_limits<double>::infinity());
  }
  void add(const double* y) {
    for (std::size_t i = 0; i < min.size(); ++i) {
      min[i] = std::min(min[i], y[i]);
      max[i] = std::max(max[i], y[i]);
    }
  }
};

// The record: samples on its grid, the range of every state, and the maximum of the continuous
// mesh force, all from CVODE's dense output step by step.
class RecordSampler {
 public:
  RecordSampler(const GearPairModel& model, const SimulationOptions& opt, CvodeIntegrator& integ)
      : model_(model), integ_(integ), n_(model.state_size()) {
    const double wn = model.natural_frequency_rad_s();
    const double tau_record = record_length_tau(model, opt);
    const long mesh_periods = opt.record_mesh_periods > 0 ? opt.record_mesh_periods
                                                          : static_cast<long>(opt.revolutions) * model.pinion_teeth();
    // samples t_k = k dt with t_k < record length: the grid k / fs of a rig record that long
    n_samples_ = opt.sample_interval_s > 0
                     ? static_cast<long>(std::ceil(tau_record / (opt.sample_interval_s * wn) - 1e-9))
                     : mesh_periods * opt.samples_per_mesh;
    sample_dtau_ = opt.sample_interval_s > 0 ? opt.sample_interval_s * wn
                                             : wn / model.mesh_frequency_hz() / opt.samples_per_mesh;
    buf_.resize(n_);
  }

  void begin(double rec_start, SimulationResult& res) {
    const long n = n_samples_;
    res.time_s.assign(n, 0.0);
    res.x.assign(n, 0.0);
    res.dx_dtau.assign(n, 0.0);
    res.contact.assign(n, 0);
    res.dmf_N.assign(n, 0.0);
    res.events.clear();
    range_.reset(n_);
    rec_start_ = rec_start;
    next_sample_ = 0;
    best_force_ = -1.0;
    best_tau_ = rec_start;
    last_force_ = force_at(rec_start, integ_.y());
    consider_max(rec_start, last_force_);
  }

  // Samples and the force maximum on [ta, tb], which lies inside the last CVODE step.
  void cover(double ta, double tb, SimulationResult& res) {
    take_samples(ta, tb, res);
    if (tb > ta) search_peak(ta, tb);
  }

  double best_force() const { return best_force_; }
  double best_tau() const { return best_tau_; }
  const StateRange& range() const { return range_; }

 private:
  double force_at(double tau, const double* y) {
    return std::fabs(model_.contact_force(integ_.excitation(tau), y, nullptr, integ_.context().memory));
  }
  void consider_max(double tau, double f) {
    if (f > best_force_) { best_force_ = f; best_tau_ = tau; }
  }

  void take_samples(double ta, double tb, SimulationResult& res) {
    const double wn = model_.natural_frequency_rad_s();
    while (next_sample_ < n_samples_) {
      const double ts = rec_start_ + static_cast<double>(next_sample_) * sample_dtau_;
      if (ts > tb) break;
      const double tq = std::max(ts, ta);
      integ_.state_at(tq, buf_.data());
      Flank f;
      const double force = model_.contact_force(integ_.excitation(tq), buf_.data(), &f, integ_.context().memory);
      res.time_s[next_sample_] = (ts - rec_start_) / wn;
      res.x[next_sample_] = buf_[0];
      res.dx_dtau[next_sample_] = buf_[1];
      res.contact[next_sample_] = static_cast<std::int8_t>(f);
      res.dmf_N[next_sample_] = force * model_.force_scale_N();
      range_.add(buf_.data());
      ++next_sample_;
    }
  }

  // A look at the step's ends; a full search only when the step could hold a new maximum: an end
  // within 1 % of the best so far (steps are a small fraction of any oscillation, so an interior
  // peak rises far less than that above both ends), and the force rising out of ta and falling
  // into tb (a step holds one extremum at most; otherwise its maximum is an end). The slopes are
  // read 1e-5 of the step inside its ends: an extremum closer to an end than that is within
  // ~1e-10 of the step's force variation of that end's value.
  void search_peak(double ta, double tb) {
    const double fb = force_at(tb, integ_.y());
    const double fa = last_force_;
    last_force_ = fb;
    consider_max(tb, fb);
    if (std::max(fa, fb) < 0.99 * best_force_) return;
    auto f = [&](double t) {
      integ_.state_at(t, buf_.data());
      return force_at(t, buf_.data());
    };
    const double eps = 1e-5 * (tb - ta);
    if (!(f(ta + eps) > fa && f(tb - eps) > fb)) return;
    constexpr int kScan = 8;
    double fs[kScan + 1];
    int jbest = 0;
    for (int j = 0; j <= kScan; ++j) {
      fs[j] = f(ta + (tb - ta) * j / kScan);
      if (fs[j] > fs[jbest]) jbest = j;
    }
    const double lo = ta + (tb - ta) * std::max(0, jbest - 1) / kScan;
    const double hi = ta + (tb - ta) * std::min(kScan, jbest + 1) / kScan;
    const auto [tm, vm] = golden_max(f, lo, hi, ta + (tb - ta) * jbest / kScan, fs[jbest]);
    consider_max(tm, vm);
  }

  const GearPairModel& model_;
  CvodeIntegrator& integ_;
  int n_;
  long next_sample_ = 0, n_samples_ = 0;
  double sample_dtau_ = 1, rec_start_ = 0;
  double best_force_ = -1, best_tau_ = 0, last_force_ = 0;
  StateRange range_;
  std::vector<double> buf_;
};

// Largest change of a state over the record relative to its range.
double periodicity_residual(const std::vector<double>& start, const double* end, const StateRange& states) {
  double r = 0.0;
  for (std::size_t i = 0; i < start.size(); ++i) {
    const double range = std::max(states.max[i] - states.min[i], 1e-6 * std::max(1.0, std::fabs(start[i])));
    r = std::max(r, std::fabs(end[i] - start[i]) / range);
  }
  return r;
}

// Periodic when every state returns to its start within `tolerance` of its range, plus an
// allowance of `solver_factor` times the integrator's tolerance (a state that barely moves, like a
// stiff shaft's twist, cannot return closer than its absolute tolerance).
bool is_periodic(const std::vector<double>& start, const double* end, const StateRange& states,
                 const SimulationOptions& opt, double tolerance, double solver_factor) {
  for (std::size_t i = 0; i < start.size(); ++i) {
    const double range = states.max[i] - states.min[i];
    const double atol = (i % 2 == 1) ? opt.atol * opt.velocity_atol_factor : opt.atol;
    const double allowance = tolerance * range + solver_factor * (opt.rtol * std::fabs(start[i]) + atol);
    if (!(std::fabs(end[i] - start[i]) <= allowance)) return false;
  }
  return true;
}

// The result's derived fields: DTE, DF, event counts, frequencies.
void assemble(const GearPairModel& model, const SimulationOptions& opt, const RecordSampler& rec, double rec_start,
              SimulationResult& res) {
  const double wn = model.natural_frequency_rad_s();
  const double B = model.half_backlash_m(), rb1 = model.base_radius_pinion_m();
  res.dte_m.resize(res.x.size());
  res.dte_rad.resize(res.x.size());
  for (std::size_t i = 0; i < res.x.size(); ++i) {
    res.dte_m[i] = res.x[i] * B;
    res.dte_rad[i] = res.x[i] * B / rb1;
  }
  res.smf_N = model.static_mesh_force_N();
  res.max_dmf_N = rec.best_force() * model.force_scale_N();
  res.max_dmf_time_s = (rec.best_tau() - rec_start) / wn;
  res.df = res.smf_N > 0 ? res.max_dmf_N / res.smf_N : std::numeric_limits<double>::infinity();
  res.separations = res.back_impacts = 0;
  for (const auto& e : res.events) {
    if (e.flank == Flank::drive && !e.entry) res.separations++;
    if (e.flank == Flank::back && e.entry) res.back_impacts++;
  }
  res.revolutions = opt.revolutions;
  res.samples_per_mesh = opt.samples_per_mesh;
  res.mesh_frequency_hz = model.mesh_frequency_hz();
  res.shaft_frequency_hz = model.shaft_frequency_hz();
  res.natural_frequency_hz = wn / (2.0 * M_PI);
}

// One simulation: the transient, then records of `revolutions` until one is periodic.
class Run {
 public:
  Run(const ModelConfig& config, const OperatingPoint& op, const SimulationOptions& opt)
      : model_(config, op), opt_(opt), wn_(model_.natural_frequency_rad_s()) {
    validate(opt);
    const int n = model_.state_size();
    if (!opt.initial_state.empty() && static_cast<int>(opt.initial_state.size()) != n) {
      throw ConfigError("initial_state: expected " + std::to_string(n) + " values for this model, got " +
                        std::to_string(opt.initial_state.size()));
    }
    if (opt.state_jacobian) {
      const std::string obstacle = model_.state_jacobian_obstacle();
      if (!obstacle.empty()) throw ConfigError("state_jacobian: not available for this model: " + obstacle);
    }
    if (opt.parameter_sensitivity != OperatingParameter::none && model_.impact_mode())
      throw ConfigError("parameter_sensitivity: not available with contact.damping_velocity = \"impact\" (the "
                        "entry velocities' parameter sensitivity is not carried); use differences in the parameter");
    if (opt.parameter_sensitivity == OperatingParameter::torque && !(model_.static_load() > 0))
      throw ConfigError("parameter_sensitivity = \"torque\": needs a torque > 0");
    const double record_s = record_length_tau(model_, opt) / wn_;
    if (opt.sample_interval_s >= record_s) {
      throw ConfigError("sample_interval_s: expected less than the record's length " + format_number(record_s) +
                        " s (revolutions / shaft frequency, or record_mesh_periods / mesh frequency), got " + format_number(opt.sample_interval_s) + " s");
    }
  }

  SimulationResult run() {
    // the quasi-static path has no given start state: a shooting map always integrates
    if (!opt_.record_from_initial_state && quasi_static_applies(model_, opt_)) return simulate_quasi_static(model_, opt_);
    SimulationResult res;
    const Start start = plan_start(model_, opt_);
    CvodeIntegrator integ(model_, opt_, start.tau0, start.y0);
    RecordSampler rec(model_, opt_, integ);
    EventTracker events(model_, opt_, integ, model_.flank(integ.excitation(start.tau0), start.y0.data()),
                        [this](double) { return where(model_); });
    tau_ = start.tau0;
    run_transient(integ, events);
    res.transient_s = (tau_ - start.tau0) / wn_;  // re-recorded revolutions are not transient
    const double tau_record = record_length_tau(model_, opt_);
    std::vector<double> y_start(model_.state_size());
    for (int attempt = 0;; ++attempt) {
      rec_start_ = tau_;
      std::copy(integ.y(), integ.y() + y_start.size(), y_start.begin());
      rec.begin(rec_start_, res);
      integrate(integ, events, &rec, &res, nullptr, rec_start_ + tau_record);
      res.extra_revolutions = attempt * opt_.revolutions;
      if (!model_.revolution_periodic()) {
        res.periodic = false;
        res.periodicity_residual = std::numeric_limits<double>::quiet_NaN();
        break;
      }
      res.periodicity_residual = periodicity_residual(y_start, integ.y(), rec.range());
      res.periodic = is_periodic(y_start, integ.y(), rec.range(), opt_, opt_.periodicity_tolerance, 100.0);
      if (res.periodic || attempt >= opt_.max_extra_revolutions || opt_.record_mesh_periods > 0) break;
    }
    integ.accumulate_stats(stats_);
    res.stats = stats_;
    assemble(model_, opt_, rec, rec_start_, res);
    res.final_state.assign(integ.y(), integ.y() + model_.state_size());
    if (opt_.state_jacobian) res.final_state_jacobian = integ.state_jacobian();
    if (opt_.parameter_sensitivity != OperatingParameter::none)
      res.final_state_parameter_derivative = integ.parameter_derivative();
    return res;
  }

 private:
  // The transient: the full count or, when it spans two revolutions or more, up to the first marker
  // whose state repeats the previous marker's within transient_periodicity_tolerance of its range.
  // The record then starts at that marker (the excitations repeat every revolution).
  void run_transient(CvodeIntegrator& integ, EventTracker& events) {
    const double tau_rev = wn_ / model_.shaft_frequency_hz();
    const long markers = static_cast<long>(std::floor(-tau_ / tau_rev + 1e-9));
    if (!(opt_.transient_periodicity_tolerance > 0) || !model_.revolution_periodic() || markers < 2) {
      run_loose_prefix(integ, events);
      integrate(integ, events, nullptr, nullptr, nullptr, 0.0);
      return;
    }
    const int n = model_.state_size();
    integrate(integ, events, nullptr, nullptr, nullptr, -static_cast<double>(markers) * tau_rev);
    std::vector<double> previous(integ.y(), integ.y() + n);
    StateRange range;
    for (long k = markers - 1; k >= 0; --k) {
      range.reset(n);
      range.add(integ.y());
      integrate(integ, events, nullptr, nullptr, &range, -static_cast<double>(k) * tau_rev);
      if (is_periodic(previous, integ.y(), range, opt_, opt_.transient_periodicity_tolerance, 1.0)) return;
      previous.assign(integ.y(), integ.y() + n);
    }
  }

  // The transient's start at transient_tolerance_factor times the tolerances (rtol at most 1e-4), up to the last
  // ln(100 factor) decay times before the record (tau = 0): an error made there is damped by at
  // least e^-k = 1 / (100 factor) by the record, so it stays below 1 % of the tolerance. Not with
  // the periodicity stop, whose marker test would read states of the looser integration.
  void run_loose_prefix(CvodeIntegrator& integ, EventTracker& events) {
    // measured: a looser rtol than 1e-4 makes the preset's contact chatter at 800 rpm / 500 N m
    constexpr double kLooseRtolCap = 1e-4;
    const double factor = std::min(opt_.transient_tolerance_factor, std::max(1.0, kLooseRtolCap / opt_.rtol));
    const double decay_tau = model_.decay_time_s() * wn_;
    if (!(factor > 1.0) || !std::isfinite(decay_tau)) return;
    const double tau_switch = -std::log(100.0 * factor) * decay_tau;
    if (!(tau_switch > tau_)) return;
    integ.scale_tolerances(factor);
    integrate(integ, events, nullptr, nullptr, nullptr, tau_switch);
    integ.scale_tolerances(1.0);
  }

  // Integrates to tau_end step by step; with a record, samples it and logs its events; with a
  // range, widens it by every step end.
  void integrate(CvodeIntegrator& integ, EventTracker& events, RecordSampler* rec, SimulationResult* res,
                 StateRange* range, double tau_end) {
    StepLoop loop(integ, events, opt_, stats_);
    loop.run(tau_, tau_end, rec_start_, res ? &res->events : nullptr, [&](double ta, double tb) {
      if (rec) rec->cover(ta, tb, *res);
      if (range) range->add(integ.y());
    });
  }

  GearPairModel model_;
  const SimulationOptions& opt_;
  double wn_, tau_ = 0, rec_start_ = 0;
  SolverStats stats_;
};

}  // namespace

SimulationResult simulate(const ModelConfig& config, const OperatingPoint& op, const SimulationOptions& options) {
  Run run(config, op, options);
  return run.run();
}

}  // namespace gearcore
