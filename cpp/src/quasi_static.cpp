#include "gearcore/quasi_static.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "gearcore/errors.hpp"

namespace gearcore {

double speed_ratio(const GearPairModel& model) {
  return model.mesh_frequency_hz() / (model.natural_frequency_rad_s() / (2.0 * M_PI));
}

bool quasi_static_applies(const GearPairModel& model, const SimulationOptions& options) {
  return speed_ratio(model) < options.quasi_static_speed_ratio && model.state_size() == 2 &&
         model.static_load() > 0.0 && model.revolution_periodic();
}

namespace {

// The state of the quasi-static solution at one instant and its contact force DMF/(k0 B).
struct QuasiStaticPoint {
  double x, v, force;
  Flank flank;
};

class QuasiStaticSolver {
 public:
  QuasiStaticSolver(const GearPairModel& model, double h) : model_(model), h_(h) {}

  // x'' = accel(x, v): the drive-flank position where the balance holds for the given v and x''.
  double balance(const Excitation& ex, double v, double accel, double tau) const {
    auto g = [&](double x) {
      const double y[2] = {x, v};
      double yd[2];
      model_.rhs(ex, y, yd);
      return yd[1] - accel;
    };
    double lo = ex.shift + ex.gap, hi = lo + std::max(1e-3, 2.0 * std::pow(model_.static_load(), 0.5));
    if (!(g(lo) > 0.0)) {
      throw SolverError("quasi-static path: the drive-flank contact would open at t = " +
                            format_number(tau / model_.natural_frequency_rad_s()) +
                            " s (no static equilibrium in contact); set quasi_static_speed_ratio = 0 for the dynamic path",
                        tau / model_.natural_frequency_rad_s());
    }
    for (int i = 0; g(hi) > 0.0; ++i) {
      hi = lo + 2.0 * (hi - lo);
      if (i > 60) throw SolverError("quasi-static path: no force balance found", tau / model_.natural_frequency_rad_s());
    }
    for (int i = 0; i < 200 && hi - lo > 4.0 * std::numeric_limits<double>::epsilon() * std::fabs(hi); ++i) {
      const double mid = 0.5 * (lo + hi);
      (g(mid) > 0.0 ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  }

  // Static position (no inertia, no damping) at tau: the zeroth order in N.
  double static_x(double tau) const {
    const Excitation ex = model_.excitation(tau);
    return balance(ex, ex.shift_rate + ex.gap_rate, 0.0, tau);
  }

  // First order: x' and x'' of the static solution by central differences, then the balance.
  QuasiStaticPoint at(double tau) const {
    const double xm = static_x(tau - h_), x0 = static_x(tau), xp = static_x(tau + h_);
    const double v = (xp - xm) / (2.0 * h_), a = (xp - 2.0 * x0 + xm) / (h_ * h_);
    const Excitation ex = model_.excitation(tau);
    QuasiStaticPoint p;
    p.v = v;
    p.x = balance(ex, v, a, tau);
    const double y[2] = {p.x, p.v};
    p.force = std::fabs(model_.contact_force(ex, y, &p.flank));
    return p;
  }

 private:
  const GearPairModel& model_;
  double h_;
};

// Maximum of the force over [0, tau_record): a grid of 64 points per mesh period, refined by a
// parabola through the largest point and its neighbours.
std::pair<double, double> force_maximum(const QuasiStaticSolver& qs, double tau_mesh, double tau_record) {
  const double dt = tau_mesh / 64.0;
  const long n = static_cast<long>(std::ceil(tau_record / dt));
  std::vector<double> f(n);
  long jbest = 0;
  for (long j = 0; j < n; ++j) {
    f[j] = qs.at(static_cast<double>(j) * dt).force;
    if (f[j] > f[jbest]) jbest = j;
  }
  double t_best = static_cast<double>(jbest) * dt, f_best = f[jbest];
  const double fl = f[(jbest + n - 1) % n], fr = f[(jbest + 1) % n];  // the record is periodic
  const double curv = fl - 2.0 * f_best + fr;
  if (curv < 0.0) {
    const double t = t_best + 0.5 * dt * (fl - fr) / curv;
    const double ft = qs.at(t).force;
    if (ft > f_best) { f_best = ft; t_best = t; }
  }
  return {std::fmod(t_best + tau_record, tau_record), f_best};
}

}  // namespace

SimulationResult simulate_quasi_static(const GearPairModel& model, const SimulationOptions& opt) {
  const double wn = model.natural_frequency_rad_s();
  const double tau_mesh = wn / model.mesh_frequency_hz(), tau_record = opt.revolutions * wn / model.shaft_frequency_hz();
  const QuasiStaticSolver qs(model, 1e-3 * tau_mesh);
  SimulationResult res;
  const long n = opt.sample_interval_s > 0 ? static_cast<long>(std::ceil(tau_record / (opt.sample_interval_s * wn) - 1e-9))
                                           : static_cast<long>(opt.revolutions) * model.pinion_teeth() * opt.samples_per_mesh;
  const double dtau = opt.sample_interval_s > 0 ? opt.sample_interval_s * wn : tau_mesh / opt.samples_per_mesh;
  res.time_s.resize(n);
  res.x.resize(n);
  res.dx_dtau.resize(n);
  res.contact.resize(n);
  res.dmf_N.resize(n);
  res.dte_m.resize(n);
  res.dte_rad.resize(n);
  const double B = model.half_backlash_m(), rb1 = model.base_radius_pinion_m();
  for (long k = 0; k < n; ++k) {
    const double tau_k = static_cast<double>(k) * dtau;
    const QuasiStaticPoint p = qs.at(tau_k);
    res.time_s[k] = tau_k / wn;
    res.x[k] = p.x;
    res.dx_dtau[k] = p.v;
    res.contact[k] = static_cast<std::int8_t>(p.flank);
    res.dmf_N[k] = p.force * model.force_scale_N();
    res.dte_m[k] = p.x * B;
    res.dte_rad[k] = p.x * B / rb1;
  }
  const auto [t_max, f_max] = force_maximum(qs, tau_mesh, tau_record);
  res.smf_N = model.static_mesh_force_N();
  res.max_dmf_N = f_max * model.force_scale_N();
  res.max_dmf_time_s = t_max / wn;
  res.df = res.max_dmf_N / res.smf_N;
  res.revolutions = opt.revolutions;
  res.samples_per_mesh = opt.samples_per_mesh;
  res.mesh_frequency_hz = model.mesh_frequency_hz();
  res.shaft_frequency_hz = model.shaft_frequency_hz();
  res.natural_frequency_hz = wn / (2.0 * M_PI);
  res.periodic = true;  // by construction: the excitation repeats every revolution
  res.periodicity_residual = 0.0;
  res.quasi_static = true;
  const QuasiStaticPoint end = qs.at(tau_record);
  res.final_state = {end.x, end.v};
  return res;
}

}  // namespace gearcore
