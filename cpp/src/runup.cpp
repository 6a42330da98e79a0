#include "gearcore/runup.hpp"

#include <cvode/cvode.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "gearcore/cvode_integrator.hpp"
#include "gearcore/errors.hpp"
#include "gearcore/event_tracker.hpp"
#include "gearcore/step_loop.hpp"

namespace gearcore {

void validate(const RunupOptions& o) {
  auto bad = [](const std::string& key, const std::string& expected, double v) {
    throw ConfigError(key + ": expected " + expected + ", got " + format_number(v));
  };
  if (!(o.sample_interval_s >= 0 && std::isfinite(o.sample_interval_s)))
    bad("sample_interval_s", "a finite interval >= 0 s (0: use samples_per_mesh)", o.sample_interval_s);
  if (o.samples_per_mesh < 1 || o.samples_per_mesh > 100000) bad("samples_per_mesh", "an integer in 1..100000", o.samples_per_mesh);
  if (!(o.rtol > 0 && o.rtol < 1)) bad("rtol", "a relative tolerance in (0, 1)", o.rtol);
  if (!(o.atol > 0 && std::isfinite(o.atol))) bad("atol", "a finite absolute tolerance > 0", o.atol);
  if (!(o.velocity_atol_factor > 0 && std::isfinite(o.velocity_atol_factor)))
    bad("velocity_atol_factor", "a finite number > 0", o.velocity_atol_factor);
  if (!(o.max_step_mesh_periods >= 0 && std::isfinite(o.max_step_mesh_periods)))
    bad("max_step_mesh_periods", "a finite number >= 0", o.max_step_mesh_periods);
  if (!(o.settle_time_constants >= 0 && std::isfinite(o.settle_time_constants)))
    bad("settle_time_constants", "a finite number >= 0", o.settle_time_constants);
  if (o.min_settle_mesh_periods < 0) bad("min_settle_mesh_periods", "an integer >= 0", o.min_settle_mesh_periods);
  if (o.max_settle_revolutions < 0) bad("max_settle_revolutions", "an integer >= 0", o.max_settle_revolutions);
  if (o.max_steps < 1) bad("max_steps", "an integer >= 1", static_cast<double>(o.max_steps));
  if (o.max_events_per_mesh_period < 2) bad("max_events_per_mesh_period", "an integer >= 2", o.max_events_per_mesh_period);
  if (o.max_samples < 2) bad("max_samples", "an integer >= 2", static_cast<double>(o.max_samples));
}

namespace {

// The integrator and the event tracker read their settings from SimulationOptions.
SimulationOptions solver_options(const RunupOptions& o) {
  SimulationOptions s;
  s.rtol = o.rtol;
  s.atol = o.atol;
  s.velocity_atol_factor = o.velocity_atol_factor;
  s.method = o.method;
  s.nonlinear = o.nonlinear;
  s.kink_roots = o.kink_roots;
  s.restart_at_events = o.restart_at_events;
  s.small_vector = o.small_vector;
  s.max_step_mesh_periods = o.max_step_mesh_periods;
  s.max_events_per_mesh_period = o.max_events_per_mesh_period;
  s.max_steps = o.max_steps;
  return s;
}

class Ramp {
 public:
  Ramp(const ModelConfig& config, const SpeedProfile& profile, double torque_Nm, const RunupOptions& opt)
      : profile_(profile),
        model_(config, OperatingPoint{profile.max_rpm(), torque_Nm}, profile),
        opt_(opt),
        sopt_(solver_options(opt)),
        wn_(model_.natural_frequency_rad_s()),
        torque_Nm_(torque_Nm) {
    validate(opt);
    dt_ = opt.sample_interval_s > 0 ? opt.sample_interval_s : 1.0 / (model_.mesh_frequency_hz() * opt.samples_per_mesh);
    // the grid t_k = k dt up to the profile's end, counted in the arithmetic the sampler uses
    double n = std::floor(profile.duration_s() / dt_ + 1e-9) + 1.0;
    while (n > 1.0 && (n - 1.0) * dt_ * wn_ > profile.duration_s() * wn_) n -= 1.0;
    if (n > static_cast<double>(opt.max_samples))
      throw ConfigError("the record would hold " + format_number(n) + " samples (" + format_number(profile.duration_s()) +
                        " s at " + format_number(dt_) + " s a sample), more than max_samples = " +
                        std::to_string(opt.max_samples) + "; expected a longer sample_interval_s or fewer samples_per_mesh");
    n_samples_ = static_cast<long>(n);
  }

  RunupResult run() {
    RunupResult res;
    const double tau0 = -settle_time_s() * wn_;
    const std::vector<double> y0 = model_.static_state(tau0);
    CvodeIntegrator integ(model_, sopt_, tau0, y0);
    EventTracker events(model_, sopt_, integ, model_.flank(integ.excitation(tau0), y0.data()),
                        [this](double tau) { return where(tau); });
    buf_.resize(model_.state_size());
    allocate(res);
    tau_ = tau0;
    integrate(integ, events, nullptr, 0.0);
    // the acceleration jumps at every knot: the integration restarts there
    const auto& knots = profile_.knot_times_s();
    for (std::size_t i = 1; i < knots.size(); ++i) {
      integ.restart(tau_, events.tracked(), stats_);
      integrate(integ, events, &res, knots[i] * wn_);
    }
    integ.accumulate_stats(stats_);
    finish(res, tau0);
    return res;
  }

 private:
  double settle_time_s() const {
    const double f1 = profile_.start_rpm() / 60.0, fm = model_.pinion_teeth() * f1;
    double t = opt_.settle_time_constants > 0 ? opt_.settle_time_constants * model_.decay_time_s() : 0.0;
    t = std::max(t, opt_.min_settle_mesh_periods / fm);
    return std::min(t, opt_.max_settle_revolutions / f1);
  }

  std::string where(double tau) const {
    const double t = tau / wn_;
    const double rpm = profile_.at(t).omega_rad_s * 60.0 / (2.0 * M_PI);
    return "(speed profile at t = " + format_number(t) + " s, " + format_number(rpm) + " rpm, torque " +
           format_number(torque_Nm_) + " N*m)";
  }

  void allocate(RunupResult& res) const {
    const auto n = static_cast<std::size_t>(n_samples_);
    for (auto* v : {&res.time_s, &res.pinion_angle_rad, &res.speed_rpm, &res.x, &res.dx_dtau, &res.dmf_N}) v->assign(n, 0.0);
    res.contact.assign(n, 0);
  }

  void take_samples(CvodeIntegrator& integ, double ta, double tb, RunupResult& res) {
    while (next_ < n_samples_) {
      const double ts = static_cast<double>(next_) * dt_ * wn_;
      if (ts > tb) break;
      const double tq = std::max(ts, ta);
      integ.state_at(tq, buf_.data());
      Flank f;
      const double force = model_.contact_force(integ.excitation(tq), buf_.data(), &f, integ.context().memory);
      const auto k = static_cast<std::size_t>(next_);
      const SpeedProfile::State s = profile_.at(ts / wn_);
      res.time_s[k] = ts / wn_;
      res.pinion_angle_rad[k] = s.angle_rad;
      res.speed_rpm[k] = s.omega_rad_s * 60.0 / (2.0 * M_PI);
      res.x[k] = buf_[0];
      res.dx_dtau[k] = buf_[1];
      res.contact[k] = static_cast<std::int8_t>(f);
      res.dmf_N[k] = std::fabs(force) * model_.force_scale_N();
      ++next_;
    }
  }

  // To tau_end step by step; with a result, its samples and events.
  void integrate(CvodeIntegrator& integ, EventTracker& events, RunupResult* res, double tau_end) {
    StepLoop loop(integ, events, sopt_, stats_);
    loop.run(tau_, tau_end, 0.0, res ? &res->events : nullptr, [&](double ta, double tb) {
      if (res) take_samples(integ, ta, tb, *res);
    });
  }

  void finish(RunupResult& res, double tau0) const {
    const double B = model_.half_backlash_m(), rb1 = model_.base_radius_pinion_m();
    res.dte_m.resize(res.x.size());
    res.dte_rad.resize(res.x.size());
    for (std::size_t i = 0; i < res.x.size(); ++i) {
      res.dte_m[i] = res.x[i] * B;
      res.dte_rad[i] = res.x[i] * B / rb1;
    }
    res.smf_N = model_.static_mesh_force_N();
    const auto it = std::max_element(res.dmf_N.begin(), res.dmf_N.end());
    if (it != res.dmf_N.end()) {
      res.max_dmf_N = *it;
      res.max_dmf_time_s = res.time_s[static_cast<std::size_t>(it - res.dmf_N.begin())];
    }
    for (const auto& e : res.events) {
      if (e.flank == Flank::drive && !e.entry) res.separations++;
      if (e.flank == Flank::back && e.entry) res.back_impacts++;
    }
    res.natural_frequency_hz = wn_ / (2.0 * M_PI);
    res.settle_s = -tau0 / wn_;
    res.sample_interval_s = dt_;
    res.stats = stats_;
  }

  const SpeedProfile& profile_;
  GearPairModel model_;
  const RunupOptions& opt_;
  SimulationOptions sopt_;
  double wn_, torque_Nm_;
  double dt_ = 0, tau_ = 0;
  long n_samples_ = 0, next_ = 0;
  std::vector<double> buf_;
  SolverStats stats_;
};

}  // namespace

RunupResult simulate_runup(const ModelConfig& config, const SpeedProfile& profile, double torque_Nm,
                           const RunupOptions& options) {
  Ramp ramp(config, profile, torque_Nm, options);
  return ramp.run();
}

}  // namespace gearcore
