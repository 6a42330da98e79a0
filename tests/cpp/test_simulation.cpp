// simulate(): event location, the limits with closed forms (free flight, the linear forced
// oscillator, static deflection, a single impact against the restitution law), and the sanity of
// the record (DF independent of the sample rate and the tolerance, the stiff-shaft limit).
//
// Time convention (simulation.cpp): tau = wn t is 0 at the record start. A given initial_state is
// the state at a marker a whole number of revolutions before the record; with
// max_transient_revolutions = 0 that is exactly one revolution, tau0 = -tau_rev, and
// result.transient_s = tau_rev / wn. Event times are measured from the record start, so the time
// from the initial state to an event is event.time_s + transient_s.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "gearcore/errors.hpp"
#include "gearcore/gear_pair_model.hpp"
#include "gearcore/quasi_static.hpp"
#include "gearcore/simulation.hpp"
#include "gearcore/small_nvector.hpp"

#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.hpp>

namespace {

using namespace gearcore;

constexpr double kPi = 3.14159265358979323846;

// Constant stiffness (Nh = 0), no static TE: b = 1, k = 1.
ModelConfig quiet_config() {
  ModelConfig c;
  c.mesh.stiffness_harmonics = 0;
  c.te.shaft_orders_rad = {0.0, 0.0, 0.0, 0.0};
  c.te.mesh_orders_rad = {0.0, 0.0, 0.0};
  return c;
}

double preset_wn() { return compute_geometry(ModelConfig{}).natural_frequency_rad_s; }

struct Timed {
  SimulationResult r;
  double ms;
};

Timed timed_simulate(const ModelConfig& c, const OperatingPoint& op, const SimulationOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  Timed t{simulate(c, op, o), 0.0};
  t.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return t;
}

// Options for a run from a given state: one revolution before the record, one record, no re-record.
SimulationOptions from_state(std::vector<double> y0) {
  SimulationOptions o;
  o.max_transient_revolutions = 0;
  o.max_extra_revolutions = 0;
  o.samples_per_mesh = 4;
  o.initial_state = std::move(y0);
  return o;
}

const ContactEvent* first_event(const SimulationResult& r, Flank f, bool entry, double after_s = -1e300) {
  for (const auto& e : r.events)
    if (e.flank == f && e.entry == entry && e.time_s > after_s) return &e;
  return nullptr;
}

// Least-squares fit x(t) = C + a sin(w t + p0) + b cos(w t + p0); returns {C, amplitude, phase lag}
// with x = C + amplitude sin(w t + p0 - lag).
struct SineFit {
  double mean, amplitude, lag, max_residual;
};
SineFit fit_sine(const std::vector<double>& t, const std::vector<double>& x, double w, double p0) {
  const int n = static_cast<int>(t.size());
  Eigen::MatrixXd A(n, 3);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) {
    A(i, 0) = 1.0;
    A(i, 1) = std::sin(w * t[i] + p0);
    A(i, 2) = std::cos(w * t[i] + p0);
    b(i) = x[i];
  }
  const Eigen::Vector3d p = A.colPivHouseholderQr().solve(b);
  // a sin + b cos = R sin(. - lag) with R cos(lag) = a, -R sin(lag) = b
  return {p(0), std::hypot(p(1), p(2)), std::atan2(-p(2), p(1)), (A * p - b).cwiseAbs().maxCoeff()};
}

// ---------------------------------------------------------------------------------------------
// 3. Event location on crossings with known times
// ---------------------------------------------------------------------------------------------

// Free flight in the gap (torque 0, xi = 0, no TE, Nh = 0): x = x0 + v0 (tau - tau0), so the drive
// flank is reached after (b - x0) / v0. The crossing falls 0.4 revolutions into the record.
TEST(EventLocation, FreeFlightReachesTheDriveFlankAtTheKnownTime) {
  ModelConfig c = quiet_config();
  c.mesh.damping_ratio = 0.0;
  const double wn = preset_wn(), rpm = 3000.0, tau_rev = wn * 60.0 / rpm;
  const double x0 = -0.5, v0 = 1.5 / (1.4 * tau_rev);
  const Timed t = timed_simulate(c, OperatingPoint{rpm, 0.0}, from_state({x0, v0}));
  const SimulationResult& r = t.r;
  ASSERT_NEAR(r.transient_s, tau_rev / wn, 1e-15);
  // the first sample, at the record start, is the uniform motion after one revolution
  EXPECT_NEAR(r.x[0], x0 + v0 * tau_rev, 1e-12);
  EXPECT_NEAR(r.dx_dtau[0], v0, 1e-15);
  EXPECT_EQ(r.contact[0], 0);
  const ContactEvent* e = first_event(r, Flank::drive, true);
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e, &r.events.front());
  const double expected_s = (1.0 - x0) / v0 / wn;
  const double rel = std::fabs(e->time_s + r.transient_s - expected_s) / expected_s;
  std::printf("free flight: entry at %.15g s after the initial state, expected %.15g (rel err %.2e), %.1f ms\n",
              e->time_s + r.transient_s, expected_s, rel, t.ms);
  EXPECT_LT(rel, 1e-10);
  EXPECT_NEAR(e->time_s, 0.4 * tau_rev / wn, 1e-10 * expected_s);
  // the rate at the crossing is the flight velocity in m/s
  EXPECT_NEAR(e->penetration_rate_m_per_s, v0 * c.mesh.half_backlash_m * wn, 1e-12);
  // the samples before it are in the gap, the ones right after it on the drive flank
  for (std::size_t i = 0; i < r.time_s.size() && r.time_s[i] < e->time_s; ++i) {
    EXPECT_NEAR(r.x[i], x0 + v0 * (tau_rev + r.time_s[i] * wn), 1e-11);
    EXPECT_EQ(r.contact[i], 0);
  }
}

TEST(EventLocation, FreeFlightReachesTheBackFlankAtTheKnownTime) {
  ModelConfig c = quiet_config();
  c.mesh.damping_ratio = 0.0;
  const double wn = preset_wn(), rpm = 2000.0, tau_rev = wn * 60.0 / rpm;
  const double x0 = 0.8, v0 = -1.8 / (1.25 * tau_rev);
  const SimulationResult r = simulate(c, OperatingPoint{rpm, 0.0}, from_state({x0, v0}));
  const ContactEvent* e = first_event(r, Flank::back, true);
  ASSERT_NE(e, nullptr);
  const double expected_s = (1.0 + x0) / (-v0) / wn;
  std::printf("back flank: rel err %.2e\n", std::fabs(e->time_s + r.transient_s - expected_s) / expected_s);
  EXPECT_NEAR(e->time_s + r.transient_s, expected_s, 1e-10 * expected_s);
  EXPECT_NEAR(e->penetration_rate_m_per_s, -v0 * c.mesh.half_backlash_m * wn, 1e-12);
  EXPECT_EQ(r.back_impacts, 1);
  EXPECT_EQ(r.events.front().flank, Flank::back);
}

// Viscous damping acting in the gap (mesh.viscous = always): x'' = -2 xi x', so
// x = x0 + v0 (1 - exp(-2 xi tau)) / (2 xi) and the flank is reached at
// tau* = -ln(1 - 2 xi (b - x0) / v0) / (2 xi). With mesh_only the flight is uniform again.
TEST(EventLocation, DampedFlightAndMeshOnlyViscousMode) {
  const double wn = preset_wn(), rpm = 3000.0, tau_rev = wn * 60.0 / rpm;
  const double xi = 1e-3, x0 = -0.5, v0 = 0.006;  // 2 xi (b - x0) / v0 = 1/2
  ModelConfig c = quiet_config();
  c.mesh.damping_ratio = xi;
  SimulationOptions o = from_state({x0, v0});
  o.rtol = 1e-12;
  o.atol = 1e-14;
  const SimulationResult r = simulate(c, OperatingPoint{rpm, 0.0}, o);
  const ContactEvent* e = first_event(r, Flank::drive, true);
  ASSERT_NE(e, nullptr);
  const double tau_star = -std::log(1.0 - 2.0 * xi * (1.0 - x0) / v0) / (2.0 * xi);
  ASSERT_GT(tau_star, tau_rev);
  const double rel = std::fabs((e->time_s + r.transient_s) * wn - tau_star) / tau_star;
  std::printf("damped flight: tau* %.12g, rel err %.2e\n", tau_star, rel);
  EXPECT_LT(rel, 1e-9);
  // the rate at entry has decayed to v0 exp(-2 xi tau*) = v0 / 2
  EXPECT_NEAR(e->penetration_rate_m_per_s / (c.mesh.half_backlash_m * wn), 0.5 * v0, 1e-9 * v0);

  c.mesh.viscous = ViscousMode::mesh_only;
  const double v1 = 1.5 / (1.3 * tau_rev);
  const SimulationResult r2 = simulate(c, OperatingPoint{rpm, 0.0}, from_state({x0, v1}));
  const ContactEvent* e2 = first_event(r2, Flank::drive, true);
  ASSERT_NE(e2, nullptr);
  EXPECT_NEAR((e2->time_s + r2.transient_s) * wn, 1.5 / v1, 1e-10 * 1.5 / v1);
}

// A constant static TE h0 (shaft order 0) gives a constant boundary: b = 1 + Rb1 h0 / B in the
// gap reading (eq 27), or both flanks shifted by s = Rb1 h0 / B with b = 1 in the shift reading.
// With Rb1 h0 / B = -0.2 the drive flank is at 0.8 in both; the back flank at -0.8 (gap) or -1.2 (shift).
TEST(EventLocation, ConstantStaticTeMovesTheBoundary) {
  const double wn = preset_wn(), rpm = 3000.0, tau_rev = wn * 60.0 / rpm;
  const double h0 = -0.2 * ModelConfig{}.mesh.half_backlash_m / compute_geometry(ModelConfig{}).base_radius_m[0];
  for (TeCombine mode : {TeCombine::gap, TeCombine::shift}) {
    ModelConfig c = quiet_config();
    c.mesh.damping_ratio = 0.0;
    c.te.combine = mode;
    c.te.shaft_orders_rad[0] = h0;
    const double drive_at = 0.8, back_at = mode == TeCombine::gap ? -0.8 : -1.2;
    // towards the drive flank
    {
      const double x0 = 0.0, v0 = (drive_at - x0) / (1.3 * tau_rev);
      const SimulationResult r = simulate(c, OperatingPoint{rpm, 0.0}, from_state({x0, v0}));
      const ContactEvent* e = first_event(r, Flank::drive, true);
      ASSERT_NE(e, nullptr) << to_string(mode);
      EXPECT_NEAR((e->time_s + r.transient_s) * wn, 1.3 * tau_rev, 1e-10 * tau_rev) << to_string(mode);
    }
    // towards the back flank
    {
      const double x0 = 0.0, v0 = (back_at - x0) / (1.3 * tau_rev);
      const SimulationResult r = simulate(c, OperatingPoint{rpm, 0.0}, from_state({x0, v0}));
      const ContactEvent* e = first_event(r, Flank::back, true);
      ASSERT_NE(e, nullptr) << to_string(mode);
      EXPECT_NEAR((e->time_s + r.transient_s) * wn, 1.3 * tau_rev, 1e-10 * tau_rev) << to_string(mode);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// 4. The linear limit: n = 1, Nh = 0, no TE, damping product off (a = 0), contact never lost:
// u = x - 1 obeys u'' + 2 xi u' + u = F0 (1 + sigma sin(Omega tau)), whose steady response is
// x = 1 + F0 + F0 sigma H sin(Omega tau - lag), H = 1/sqrt((1 - Omega^2)^2 + (2 xi Omega)^2),
// lag = atan2(2 xi Omega, 1 - Omega^2).
// ---------------------------------------------------------------------------------------------

ModelConfig linear_config() {
  ModelConfig c = quiet_config();
  c.mesh.exponent = 1.0;
  c.contact.restitution_velocity_coefficient = 0.0;  // e = 1, D = 0: no Hunt-Crossley product
  return c;
}

TEST(LinearLimit, LoadFluctuationAtMeshFrequencyMatchesClosedForm) {
  const double wn = preset_wn(), xi = 0.07, sigma = 0.2;
  for (double rpm : {1000.0, 2000.0}) {
    ModelConfig c = linear_config();
    c.load.fluctuation = sigma;
    SimulationOptions o;
    o.rtol = 1e-10;
    o.atol = 1e-12;
    o.samples_per_mesh = 16;
    const Timed t = timed_simulate(c, OperatingPoint{rpm, 5000.0}, o);
    const SimulationResult& r = t.r;
    const GearPairModel m(c, OperatingPoint{rpm, 5000.0});
    const double F0 = m.static_load(), W = 2.0 * kPi * m.mesh_frequency_hz(), Om = W / wn;
    const double H = 1.0 / std::hypot(1.0 - Om * Om, 2.0 * xi * Om), lag = std::atan2(2.0 * xi * Om, 1.0 - Om * Om);
    const SineFit f = fit_sine(r.time_s, r.x, W, 0.0);
    const double amp = F0 * sigma * H;
    const double e_amp = std::fabs(f.amplitude - amp) / amp, e_lag = std::fabs(f.lag - lag) / lag;
    std::printf("linear, sigma at %g rpm (Omega %.4f): amplitude rel err %.2e, phase rel err %.2e, mean rel err %.2e, "
                "fit residual %.2e, %.1f ms\n",
                rpm, Om, e_amp, e_lag, std::fabs(f.mean - 1.0 - F0) / F0, f.max_residual, t.ms);
    EXPECT_LT(e_amp, 1e-6);
    EXPECT_LT(e_lag, 1e-6);
    EXPECT_NEAR(f.mean, 1.0 + F0, 1e-6 * F0);
    EXPECT_LT(f.max_residual, 1e-6 * amp);  // nothing but the one sinusoid
    // the premise: contact is never lost
    EXPECT_EQ(r.separations, 0);
    EXPECT_GT(*std::min_element(r.x.begin(), r.x.end()), 1.0);
    EXPECT_TRUE(r.periodic);
    // the force is k0 B (x - 1) and DF is its peak over the mean
    EXPECT_NEAR(r.df, 1.0 + sigma * H, 1e-6);
  }
}

// A drive-torque ripple T1 a sin(w t + p) at a fixed frequency acts on the pinion only: on the mesh
// coordinate it is g1 F0 a sin(...), g1 = (Rb1^2/I1) / (Rb1^2/I1 + Rb2^2/I2).
TEST(LinearLimit, TorqueRippleAtFixedFrequencyMatchesClosedForm) {
  const double wn = preset_wn(), xi = 0.07, a = 0.3, p = 0.4, fr = 737.0, rpm = 1500.0;
  ModelConfig c = linear_config();
  TorqueRippleConfig tr;
  tr.frequency_hz = fr;
  tr.amplitude = a;
  tr.phase_rad = p;
  c.effects.torque_ripple = tr;
  SimulationOptions o;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  o.samples_per_mesh = 16;
  const Timed t = timed_simulate(c, OperatingPoint{rpm, 5000.0}, o);
  const SimulationResult& r = t.r;
  const GearPairModel m(c, OperatingPoint{rpm, 5000.0});
  EXPECT_FALSE(m.revolution_periodic());
  const double rb1 = compute_geometry(c).base_radius_m[0], rb2 = compute_geometry(c).base_radius_m[1];
  const double c1 = rb1 * rb1 / c.gear.inertia_kgm2[0], c2 = rb2 * rb2 / c.gear.inertia_kgm2[1], g1 = c1 / (c1 + c2);
  const double Om = 2.0 * kPi * fr / wn;
  const double H = 1.0 / std::hypot(1.0 - Om * Om, 2.0 * xi * Om), lag = std::atan2(2.0 * xi * Om, 1.0 - Om * Om);
  const SineFit f = fit_sine(r.time_s, r.x, 2.0 * kPi * fr, p);
  const double amp = g1 * m.static_load() * a * H;
  const double e_amp = std::fabs(f.amplitude - amp) / amp, e_lag = std::fabs(f.lag - lag) / lag;
  std::printf("linear, torque ripple %g Hz: amplitude rel err %.2e, phase rel err %.2e, %.1f ms\n", fr, e_amp, e_lag, t.ms);
  EXPECT_LT(e_amp, 1e-6);
  EXPECT_LT(e_lag, 1e-6);
  EXPECT_NEAR(f.mean, 1.0 + m.static_load(), 1e-6 * m.static_load());
  EXPECT_EQ(r.separations, 0);
}

// ---------------------------------------------------------------------------------------------
// 5. Static deflection under constant stiffness: x -> b + F0^(1/n), reached from a displaced start.
// ---------------------------------------------------------------------------------------------

TEST(StaticDeflection, SettlesAtBPlusF0ToThePowerOneOverN) {
  for (double n : {1.0, 1.5}) {
    ModelConfig c = quiet_config();
    c.mesh.exponent = n;
    const OperatingPoint op{3000.0, 5000.0};
    const GearPairModel m(c, op);
    const double F0 = m.static_load(), xs = 1.0 + std::pow(F0, 1.0 / n);
    // the model's static state is that point, and the right-hand side vanishes there
    const std::vector<double> y = m.static_state(0.0);
    EXPECT_NEAR(y[0], xs, 1e-14);
    EXPECT_EQ(y[1], 0.0);
    double yd[2];
    m.rhs(0.0, y.data(), yd);
    EXPECT_NEAR(yd[1], 0.0, 1e-15);
    // start from half the deflection at rest and let the transient die out (30 decay times)
    SimulationOptions o;
    o.transient_time_constants = 30.0;
    o.max_extra_revolutions = 0;
    o.samples_per_mesh = 2;
    o.initial_state = {1.0 + 0.5 * std::pow(F0, 1.0 / n), 0.0};
    const Timed t = timed_simulate(c, op, o);
    double worst = 0.0;
    for (double x : t.r.x) worst = std::max(worst, std::fabs(x - xs));
    std::printf("static deflection n = %.1f: x_s = %.12f, max |x - x_s| over the record %.2e, DF - 1 = %.2e, %.1f ms\n",
                n, xs, worst, t.r.df - 1.0, t.ms);
    EXPECT_LT(worst, 1e-8);
    EXPECT_NEAR(t.r.final_state[0], xs, 1e-8);
    EXPECT_NEAR(t.r.df, 1.0, 1e-6);
    EXPECT_EQ(t.r.separations, 0);
  }
}

TEST(StaticDeflection, ShaftComplianceStaticStateIsAnEquilibrium) {
  ModelConfig c = quiet_config();
  c.effects.shaft_compliance = ShaftComplianceConfig{800.0, 2.0, 0.05};
  const GearPairModel m(c, OperatingPoint{1000.0, 5000.0});
  ASSERT_EQ(m.state_size(), 4);
  const std::vector<double> y = m.static_state(0.0);
  EXPECT_NEAR(y[0], 1.0 + std::pow(m.static_load(), 1.0 / 1.5), 1e-14);
  double yd[4];
  m.rhs(0.0, y.data(), yd);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(yd[i], 0.0, 1e-14) << i;
  EXPECT_GT(y[2], 0.0);  // the shaft is twisted by the drive torque
}

// ---------------------------------------------------------------------------------------------
// 6. One impact from free flight against the restitution law e(v-) = 1 - 0.022 v^0.36.
// Constant stiffness, torque 0, xi = 0. The run starts inside the gap moving towards the drive
// flank at v0; the speed is chosen so that one revolution of flight takes 1/v0 in tau (the
// excitations are all off, the speed only sets the time scale of the record), the record starts
// at x = 0.5 and the impact falls half a revolution into it. e is measured from the penetration
// rates of the drive entry and exit events.
//
// Measured (n = 1.5 and n = 1.0 alike: for F = k delta^n (1 + D(v-) delta_dot) the restitution
// depends on D v- only):
//  - damping_velocity = impact (v- held at the entry rate): |e/e_law - 1| = 1.1e-7 (0.01 m/s),
//    8.2e-7 (0.1), 9.8e-6 (1), 5.7e-5 (5 m/s); the bound asserted is 1e-4.
//  - damping_velocity = continuous (the preset's reading, v- = |delta_dot(t)|): the contact
//    dissipates more, since |delta_dot| < v- during the contact and D ~ v^(p-1). To first order in
//    1 - e the loss grows by 3/(2+p) = 1.2712 (p = 0.36), independently of n; measured
//    (1-e)/(1-e_law) = 1.2712, 1.2711, 1.2708, 1.2699 and e/e_law - 1 = -0.11 %, -0.26 %, -0.61 %,
//    -1.10 % at 0.01, 0.1, 1, 5 m/s. Asserted: the ratio within 0.3 % of 3/(2+p), |e/e_law - 1| < 1.2 %.
// ---------------------------------------------------------------------------------------------

struct Impact {
  double v_in, v_out, e_measured, e_law, ms;
};

Impact single_impact(double n, DampingVelocity mode, double v_mps) {
  ModelConfig c = quiet_config();
  c.mesh.damping_ratio = 0.0;
  c.mesh.exponent = n;
  c.contact.damping_velocity = mode;
  const double wn = preset_wn(), scale = c.mesh.half_backlash_m * wn;
  const double v0 = v_mps / scale;  // dimensionless
  const double tau_rev = 1.0 / v0, rpm = 60.0 * wn / tau_rev;
  SimulationOptions o = from_state({-0.5, v0});
  o.samples_per_mesh = 1;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  // Hertz contact time ~ 3.2 v0^(-1/5) in tau: cover it with margin
  const double contact_tau = 3.3 * std::pow(v0, -0.2);
  o.revolutions = static_cast<int>(std::ceil(0.5 + 1.5 * contact_tau / tau_rev)) + 1;
  const Timed t = timed_simulate(c, OperatingPoint{rpm, 0.0}, o);
  const ContactEvent* in = first_event(t.r, Flank::drive, true);
  EXPECT_NE(in, nullptr);
  if (!in) return {0, 0, 0, 0, t.ms};
  EXPECT_NEAR(in->time_s * wn, 0.5 * tau_rev, 1e-9 * tau_rev);
  EXPECT_NEAR(in->penetration_rate_m_per_s, v_mps, 1e-12 * v_mps);
  const ContactEvent* out = first_event(t.r, Flank::drive, false, in->time_s);
  EXPECT_NE(out, nullptr);
  if (!out) return {0, 0, 0, 0, t.ms};
  const double v_in = in->penetration_rate_m_per_s, v_out = out->penetration_rate_m_per_s;
  EXPECT_GT(v_in, 0.0);
  EXPECT_LT(v_out, 0.0);
  return {v_in, v_out, -v_out / v_in, 1.0 - 0.022 * std::pow(v_in, 0.36), t.ms};
}

TEST(SingleImpact, ImpactModeReproducesTheRestitutionLaw) {
  for (double n : {1.5, 1.0}) {
    for (double v : {0.01, 0.1, 1.0, 5.0}) {
      const Impact im = single_impact(n, DampingVelocity::impact, v);
      const double err = im.e_measured / im.e_law - 1.0;
      std::printf("impact mode n = %.1f, v- = %g m/s: e = %.8f, law %.8f, rel err %+.2e, (1-e) rel err %+.2e, %.1f ms\n",
                  n, v, im.e_measured, im.e_law, err, (1.0 - im.e_measured) / (1.0 - im.e_law) - 1.0, im.ms);
      EXPECT_LT(std::fabs(err), 1e-4) << "n " << n << " v " << v;
      EXPECT_LT(std::fabs((1.0 - im.e_measured) / (1.0 - im.e_law) - 1.0), 2e-3) << "n " << n << " v " << v;
    }
  }
}

TEST(SingleImpact, ContinuousModeDissipatesThreeOverTwoPlusPMore) {
  const double p = 0.36, ratio_theory = 3.0 / (2.0 + p);
  for (double n : {1.5, 1.0}) {
    for (double v : {0.01, 0.1, 1.0, 5.0}) {
      const Impact im = single_impact(n, DampingVelocity::continuous, v);
      const double err = im.e_measured / im.e_law - 1.0;
      const double ratio = (1.0 - im.e_measured) / (1.0 - im.e_law);
      std::printf("continuous mode n = %.1f, v- = %g m/s: e = %.8f, law %.8f, rel err %+.3e, (1-e)/(1-e_law) = %.5f "
                  "(theory %.5f), %.1f ms\n",
                  n, v, im.e_measured, im.e_law, err, ratio, ratio_theory, im.ms);
      EXPECT_LT(std::fabs(err), 1.2e-2) << "n " << n << " v " << v;
      EXPECT_LT(err, 0.0);  // always more dissipative than the law
      EXPECT_NEAR(ratio, ratio_theory, 3e-3 * ratio_theory) << "n " << n << " v " << v;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// 9. Sanity of the record at the preset
// ---------------------------------------------------------------------------------------------

TEST(SimulationSanity, RecordLayoutAndConsistencyAtThePreset) {
  const OperatingPoint op{1000.0, 5000.0};  // drive-side separations once per mesh period here
  SimulationOptions o;
  o.samples_per_mesh = 16;
  const Timed t = timed_simulate(ModelConfig{}, op, o);
  const SimulationResult& r = t.r;
  const GearPairModel m(ModelConfig{}, op);
  const double wn = m.natural_frequency_rad_s(), B = m.half_backlash_m(), rb1 = m.base_radius_pinion_m();
  const std::size_t n = 61 * 16;
  ASSERT_EQ(r.time_s.size(), n);
  ASSERT_EQ(r.x.size(), n);
  ASSERT_EQ(r.dmf_N.size(), n);
  ASSERT_EQ(r.contact.size(), n);
  ASSERT_EQ(r.dte_rad.size(), n);
  EXPECT_EQ(r.time_s[0], 0.0);
  const double dt = 1.0 / (m.mesh_frequency_hz() * 16);
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_NEAR(r.time_s[i], static_cast<double>(i) * dt, 1e-12);
    EXPECT_NEAR(r.dte_m[i], r.x[i] * B, 1e-18);
    EXPECT_NEAR(r.dte_rad[i], r.x[i] * B / rb1, 1e-17);
    const double y[2] = {r.x[i], r.dx_dtau[i]};
    const double tau = r.time_s[i] * wn;
    EXPECT_EQ(r.contact[i], static_cast<int>(m.flank(tau, y)));
    EXPECT_NEAR(r.dmf_N[i], m.mesh_force_N(tau, y), 1e-9 * r.smf_N);
  }
  EXPECT_NEAR(r.smf_N, 5000.0 / rb1, 1e-9);
  EXPECT_NEAR(r.mesh_frequency_hz, 61.0 * 1000.0 / 60.0, 1e-9);
  EXPECT_NEAR(r.natural_frequency_hz, wn / (2.0 * kPi), 1e-9);
  // transient: 20 decay times 1 / (xi wn)
  EXPECT_NEAR(r.transient_s, 20.0 / (0.07 * wn), 1e-12);
  // periodic, and the final state is the state at the record start
  EXPECT_TRUE(r.periodic);
  EXPECT_LE(r.periodicity_residual, o.periodicity_tolerance);
  double xr = 0.0, vr = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    xr = std::max(xr, std::fabs(r.x[i] - r.x[0]));
    vr = std::max(vr, std::fabs(r.dx_dtau[i] - r.dx_dtau[0]));
  }
  EXPECT_NEAR(r.final_state[0], r.x[0], 1e-6 * xr);
  EXPECT_NEAR(r.final_state[1], r.dx_dtau[0], 1e-6 * vr);
  // events: inside the record, in time order, alternating entry and exit on the drive flank
  ASSERT_FALSE(r.events.empty());
  int exits = 0;
  for (std::size_t i = 0; i < r.events.size(); ++i) {
    const auto& e = r.events[i];
    EXPECT_GE(e.time_s, 0.0);
    EXPECT_LE(e.time_s, 1.0 / m.shaft_frequency_hz() + 1e-12);
    if (i > 0) {
      EXPECT_GE(e.time_s, r.events[i - 1].time_s);
    }
    EXPECT_EQ(e.flank, Flank::drive);
    if (i > 0) {
      EXPECT_NE(e.entry, r.events[i - 1].entry);
    }
    exits += !e.entry;
    // at an exit the flank opens, at an entry it closes
    EXPECT_EQ(e.entry, e.penetration_rate_m_per_s > 0.0);
  }
  EXPECT_EQ(r.separations, exits);
  EXPECT_EQ(r.separations, 61);  // one loss of contact per mesh period at this speed
  EXPECT_EQ(r.back_impacts, 0);
  // DF is the peak of the continuous force: never below the largest sample
  EXPECT_GE(r.max_dmf_N, *std::max_element(r.dmf_N.begin(), r.dmf_N.end()) * (1.0 - 1e-12));
  EXPECT_NEAR(r.df, r.max_dmf_N / r.smf_N, 1e-12);
  std::printf("preset 1000 rpm: DF %.8f, %d separations, %ld steps, %.1f ms\n", r.df, r.separations, r.stats.steps, t.ms);
}

// The peak search looks inside a step only where the force rises out of its start and falls into its
// end (docs/model.md §9): no sample of a dense record (4096 per mesh period, ~1e-3 of a natural
// period apart) may exceed that maximum, at a point with separations (1000 rpm) and one without.
TEST(SimulationSanity, NoDenseSampleExceedsTheDf) {
  for (const double rpm : {1000.0, 2500.0}) {
    SimulationOptions o;
    o.samples_per_mesh = 4096;
    const SimulationResult r = simulate(ModelConfig{}, OperatingPoint{rpm, 5000.0}, o);
    const double sampled = *std::max_element(r.dmf_N.begin(), r.dmf_N.end());
    std::printf("%.0f rpm: DF %.12f, max of %zu samples %.12f\n", rpm, r.df, r.dmf_N.size(), sampled / r.smf_N);
    EXPECT_GE(r.max_dmf_N, sampled * (1.0 - 1e-12));
    EXPECT_LT(r.max_dmf_N - sampled, 1e-5 * r.max_dmf_N);  // and the samples come close to it
  }
}

// DF is the maximum of the continuous force (docs/model.md §9): the same with 8 or 64 samples per mesh
// period at 600 rpm, while the largest of 32 samples falls about 5 % short.
TEST(SimulationSanity, DfDoesNotDependOnTheSampleRate) {
  const OperatingPoint op{600.0, 5000.0};
  SimulationOptions o8, o32, o64;
  o8.samples_per_mesh = 8;
  o32.samples_per_mesh = 32;
  o64.samples_per_mesh = 64;
  const Timed a = timed_simulate(ModelConfig{}, op, o8), b = timed_simulate(ModelConfig{}, op, o64);
  const SimulationResult c = simulate(ModelConfig{}, op, o32);
  const double rel = std::fabs(a.r.df - b.r.df) / b.r.df;
  const double sampled32 = *std::max_element(c.dmf_N.begin(), c.dmf_N.end()) / c.smf_N;
  std::printf("600 rpm: DF %.10f (8 samples/mesh) vs %.10f (64), rel diff %.2e; max of 32 samples %.6f (%.2f %% low); "
              "%.1f + %.1f ms\n",
              a.r.df, b.r.df, rel, sampled32, 100.0 * (1.0 - sampled32 / c.df), a.ms, b.ms);
  EXPECT_LT(rel, 1e-5);
  EXPECT_NEAR(c.df, b.r.df, 1e-5 * b.r.df);
  EXPECT_GT(1.0 - sampled32 / c.df, 0.03);
  EXPECT_LT(1.0 - sampled32 / c.df, 0.08);
  EXPECT_GT(b.r.df, 1.5);  // a real dynamic overload at this speed (the seed's Fig. 6 region)
  EXPECT_TRUE(a.r.periodic);
}

TEST(SimulationSanity, DfConvergesWithTheTolerance) {
  const OperatingPoint op{600.0, 5000.0};
  SimulationOptions loose, tight;
  tight.rtol = 1e-10;
  tight.atol = 1e-12;
  const Timed a = timed_simulate(ModelConfig{}, op, loose), b = timed_simulate(ModelConfig{}, op, tight);
  const double rel = std::fabs(a.r.df - b.r.df) / b.r.df;
  std::printf("600 rpm: DF %.12f (rtol 1e-8) vs %.12f (rtol 1e-10), rel diff %.2e; %.1f + %.1f ms\n", a.r.df, b.r.df, rel,
              a.ms, b.ms);
  EXPECT_LT(rel, 1e-6);
  // BDF + Newton with the analytic Jacobian reaches the same answer
  SimulationOptions bdf;
  bdf.method = IntegratorMethod::bdf;
  bdf.nonlinear = NonlinearSolverKind::newton;
  const SimulationResult c = simulate(ModelConfig{}, op, bdf);
  EXPECT_NEAR(c.df, b.r.df, 1e-6 * b.r.df);
  EXPECT_GT(c.stats.jac_evals, 0);
}

// A very stiff drive shaft (2e5 Hz against fn = 2.5 kHz) makes the motor move with the pinion: the
// 4-state model must meet the 1-DOF model with the motor inertia lumped onto the pinion,
// I1' = I1 (1 + ratio), both with the equivalent mass derived from the inertias.
//
// The mesh damping ratio xi is relative to the equivalent mass of the model it is in
// (c = 2 xi sqrt(k0 me)). The 4-state model keeps me of pinion and gear (4.1130 kg) while the
// lumped model's me is larger (5.4973 kg for ratio 1), so the same physical damping needs
// xi' = xi sqrt(me / me'). With that the DF agree to 2.6e-5 (and the difference falls as 1/fs^2:
// 4.4e-4, 1.1e-4, 2.6e-5, 6.7e-6 at 0.5, 1, 2, 4 x 1e5 Hz); with the same xi in both they differ by
// 1.3 %, the lumped model then being more damped.
TEST(SimulationSanity, StiffShaftMeetsTheLumpedInertiaModel) {
  const OperatingPoint op{1500.0, 5000.0};
  const double ratio = 1.0;
  ModelConfig shaft;
  shaft.mesh.equivalent_mass_kg.reset();
  shaft.effects.shaft_compliance = ShaftComplianceConfig{2e5, ratio, 0.02};
  ModelConfig lumped;
  lumped.mesh.equivalent_mass_kg.reset();
  lumped.gear.inertia_kgm2[0] *= 1.0 + ratio;
  const double me = compute_geometry(shaft).equivalent_mass_kg, me_lumped = compute_geometry(lumped).equivalent_mass_kg;
  EXPECT_NEAR(me, 4.1130, 5e-5);
  ModelConfig lumped_same_c = lumped;
  lumped_same_c.mesh.damping_ratio = shaft.mesh.damping_ratio * std::sqrt(me / me_lumped);

  SimulationOptions stiff;
  stiff.method = IntegratorMethod::bdf;
  stiff.nonlinear = NonlinearSolverKind::newton;
  // The twist states are ~1e-5 here, so the default atol keeps the periodicity residual ~3e-4 and
  // the record would be repeated 8 times in vain: record once.
  stiff.max_extra_revolutions = 0;
  SimulationOptions plain;
  plain.max_extra_revolutions = 0;
  const Timed a = timed_simulate(shaft, op, stiff);
  const Timed b = timed_simulate(lumped_same_c, op, plain);
  const Timed c = timed_simulate(lumped, op, plain);
  const double rel = std::fabs(a.r.df - b.r.df) / b.r.df;
  std::printf("stiff shaft: DF %.8f (4 states, %.0f ms), lumped same damping coefficient %.8f (rel diff %.2e), "
              "lumped same xi %.8f (rel diff %.2e); me %.4f vs %.4f kg\n",
              a.r.df, a.ms, b.r.df, rel, c.r.df, std::fabs(a.r.df - c.r.df) / c.r.df, me, me_lumped);
  EXPECT_LT(rel, 1e-4);
  EXPECT_LT(c.r.df, b.r.df);  // more physical damping, lower DF
  EXPECT_EQ(a.r.separations, b.r.separations);
  ASSERT_EQ(a.r.final_state.size(), 4u);
  ASSERT_EQ(a.r.x.size(), b.r.x.size());
  // the DTE records agree as well
  double dx = 0.0, range = 0.0;
  for (std::size_t i = 0; i < a.r.x.size(); ++i) {
    dx = std::max(dx, std::fabs(a.r.dte_m[i] - b.r.dte_m[i]));
    range = std::max(range, std::fabs(b.r.dte_m[i] - b.r.dte_m[0]));
  }
  EXPECT_LT(dx, 1e-3 * range);
}

// No damping (xi = 0, decay time infinite) with transient_time_constants = 0: the transient is
// min_transient_mesh_periods (0 * inf must not become a NaN start time).
TEST(SimulationDefects, UndampedModelWithZeroTransientTimeConstants) {
  ModelConfig c = quiet_config();
  c.mesh.damping_ratio = 0.0;
  SimulationOptions o;
  o.transient_time_constants = 0.0;
  o.max_extra_revolutions = 0;
  o.samples_per_mesh = 2;
  const OperatingPoint op{3000.0, 5000.0};
  const double t_mesh = 60.0 / (61.0 * 3000.0);
  double transient = std::numeric_limits<double>::quiet_NaN();
  std::string error;
  try {
    transient = simulate(c, op, o).transient_s;
  } catch (const std::exception& e) {
    error = e.what();
  }
  EXPECT_EQ(error, "") << "simulate() threw for valid inputs (xi = 0, transient_time_constants = 0)";
  EXPECT_NEAR(transient, o.min_transient_mesh_periods * t_mesh, 1e-12)
      << "expected the transient of min_transient_mesh_periods mesh periods";
}

// ---------------------------------------------------------------------------------------------
// The fixed-size N_Vector (small_nvector.hpp) against SUNDIALS' serial vector: every operation
// CVODE uses, on the same data, must give the same bits (aliasing and the special cases of
// N_VLinearSum included), and whole simulations must agree exactly.
// ---------------------------------------------------------------------------------------------
struct VectorPair {
  N_Vector small, serial;
};

class SmallVectorOps : public ::testing::TestWithParam<int> {
 protected:
  sundials::Context ctx;
  std::vector<VectorPair> made;
  VectorPair make(double seed) {
    const int n = GetParam();
    VectorPair p{make_small_vector(n, ctx), N_VNew_Serial(n, ctx)};
    for (int i = 0; i < n; ++i) {
      const double v = std::sin(seed * (i + 1) * 1.7) * std::pow(10.0, (i % 3) - 1);
      N_VGetArrayPointer(p.small)[i] = N_VGetArrayPointer(p.serial)[i] = v;
    }
    made.push_back(p);
    return p;
  }
  void TearDown() override {
    for (auto& p : made) { N_VDestroy(p.small); N_VDestroy(p.serial); }
  }
  void expect_same(const VectorPair& p, const std::string& what) {
    for (int i = 0; i < GetParam(); ++i)
      EXPECT_EQ(N_VGetArrayPointer(p.small)[i], N_VGetArrayPointer(p.serial)[i]) << what << " element " << i;
  }
};

TEST_P(SmallVectorOps, EveryOperationRoundsLikeTheSerialVector) {
  VectorPair x = make(0.3), y = make(1.1), z = make(2.9), w = make(0.7);
  EXPECT_EQ(N_VGetVectorID(x.small), SUNDIALS_NVEC_SERIAL);
  EXPECT_EQ(N_VGetLength(x.small), GetParam());
  const double coef[] = {1.0, -1.0, 0.37, -2.5, 0.0};
  for (double a : coef)
    for (double b : coef) {
      N_VLinearSum(a, x.small, b, y.small, z.small);
      N_VLinearSum(a, x.serial, b, y.serial, z.serial);
      expect_same(z, "linear sum a " + std::to_string(a) + " b " + std::to_string(b));
      N_VLinearSum(a, x.small, b, z.small, z.small);  // z aliases y
      N_VLinearSum(a, x.serial, b, z.serial, z.serial);
      expect_same(z, "linear sum into y");
      N_VLinearSum(a, z.small, b, y.small, z.small);  // z aliases x
      N_VLinearSum(a, z.serial, b, y.serial, z.serial);
      expect_same(z, "linear sum into x");
    }
  N_VScale(0.3, x.small, z.small); N_VScale(0.3, x.serial, z.serial); expect_same(z, "scale");
  N_VProd(x.small, y.small, z.small); N_VProd(x.serial, y.serial, z.serial); expect_same(z, "prod");
  N_VDiv(x.small, y.small, z.small); N_VDiv(x.serial, y.serial, z.serial); expect_same(z, "div");
  N_VAbs(x.small, z.small); N_VAbs(x.serial, z.serial); expect_same(z, "abs");
  N_VInv(y.small, z.small); N_VInv(y.serial, z.serial); expect_same(z, "inv");
  N_VAddConst(x.small, 0.1, z.small); N_VAddConst(x.serial, 0.1, z.serial); expect_same(z, "addconst");
  N_VCompare(0.2, x.small, z.small); N_VCompare(0.2, x.serial, z.serial); expect_same(z, "compare");
  EXPECT_EQ(N_VDotProd(x.small, y.small), N_VDotProd(x.serial, y.serial));
  EXPECT_EQ(N_VMaxNorm(x.small), N_VMaxNorm(x.serial));
  EXPECT_EQ(N_VWrmsNorm(x.small, w.small), N_VWrmsNorm(x.serial, w.serial));
  EXPECT_EQ(N_VWrmsNormMask(x.small, w.small, y.small), N_VWrmsNormMask(x.serial, w.serial, y.serial));
  EXPECT_EQ(N_VWL2Norm(x.small, w.small), N_VWL2Norm(x.serial, w.serial));
  EXPECT_EQ(N_VL1Norm(x.small), N_VL1Norm(x.serial));
  EXPECT_EQ(N_VMin(x.small), N_VMin(x.serial));
  EXPECT_EQ(N_VWSqrSumLocal(x.small, w.small), N_VWSqrSumLocal(x.serial, w.serial));
  EXPECT_EQ(N_VInvTest(x.small, z.small), N_VInvTest(x.serial, z.serial));
  expect_same(z, "invtest");
  // fused: the serial vector has them off, so N_VLinearCombination & co. take the generic fall-backs
  double c[] = {1.0, -0.7, 2.3};
  N_Vector Xs[] = {x.small, z.small, y.small}, Xr[] = {x.serial, z.serial, y.serial};  // z among the inputs
  N_VLinearCombination(3, c, Xs, z.small);
  N_VLinearCombination(3, c, Xr, z.serial);
  expect_same(z, "linear combination with z an input");
  N_Vector Ys[] = {y.small, z.small}, Yr[] = {y.serial, z.serial};
  N_VScaleAddMulti(2, c + 1, x.small, Ys, Ys);
  N_VScaleAddMulti(2, c + 1, x.serial, Yr, Yr);
  expect_same(y, "scale add multi (y)");
  expect_same(z, "scale add multi (z)");
  N_VScaleVectorArray(2, c, Ys, Ys);
  N_VScaleVectorArray(2, c, Yr, Yr);
  expect_same(y, "scale vector array");
  N_Vector clone = N_VClone(x.small);
  ASSERT_NE(clone, nullptr);
  EXPECT_EQ(N_VGetLength(clone), GetParam());
  N_VConst(4.5, clone);
  EXPECT_EQ(N_VGetArrayPointer(clone)[GetParam() - 1], 4.5);
  N_VDestroy(clone);
}

INSTANTIATE_TEST_SUITE_P(Lengths, SmallVectorOps, ::testing::Values(2, 4, 6, 8, 20, 24));

void expect_same_simulation(const ModelConfig& c, const OperatingPoint& op, SimulationOptions o) {
  o.small_vector = true;
  const SimulationResult a = simulate(c, op, o);
  o.small_vector = false;
  const SimulationResult b = simulate(c, op, o);
  EXPECT_EQ(a.df, b.df);
  EXPECT_EQ(a.stats.steps, b.stats.steps);
  EXPECT_EQ(a.stats.rhs_evals, b.stats.rhs_evals);
  ASSERT_EQ(a.x.size(), b.x.size());
  for (std::size_t i = 0; i < a.x.size(); ++i) ASSERT_EQ(a.x[i], b.x[i]) << i;
  EXPECT_EQ(a.events.size(), b.events.size());
}

TEST(SmallVector, SimulationsAgreeExactlyWithTheSerialVector) {
  SimulationOptions o;
  o.samples_per_mesh = 4;
  o.rtol = 1e-7;
  o.atol = 1e-9;
  expect_same_simulation(ModelConfig{}, {1000.0, 5000.0}, o);  // Adams, fixed point, separations
  ModelConfig shaft;
  shaft.mesh.equivalent_mass_kg.reset();
  shaft.effects.shaft_compliance = ShaftComplianceConfig{2e5, 1.0, 0.02};
  o.method = IntegratorMethod::bdf;  // four states, dense Newton
  o.nonlinear = NonlinearSolverKind::newton;
  o.max_extra_revolutions = 0;
  expect_same_simulation(shaft, {1500.0, 5000.0}, o);
}

// ---------------------------------------------------------------------------------------------
// Quasi-static slow roll (quasi_static.hpp) against the dynamic solution, and its cost.
// ---------------------------------------------------------------------------------------------
TEST(QuasiStatic, AgreesWithTheDynamicSolutionAtLowSpeed) {
  // 20 rpm: N = 0.0082; measured DF difference 4.6e-4 (bench/results.md, "Slow roll").
  const OperatingPoint op{20.0, 5000.0};
  SimulationOptions o;
  o.samples_per_mesh = 4;
  o.rtol = 1e-6;  // cheap: the difference looked for is 1e3 times larger
  o.atol = 1e-8;
  o.quasi_static_speed_ratio = 0.5;
  const SimulationResult qs = simulate(ModelConfig{}, op, o);
  o.quasi_static_speed_ratio = 0.0;
  const SimulationResult dyn = simulate(ModelConfig{}, op, o);
  ASSERT_TRUE(qs.quasi_static);
  ASSERT_FALSE(dyn.quasi_static);
  std::printf("20 rpm: DF quasi-static %.9f, dynamic %.9f (rel diff %.2e, %ld steps)\n", qs.df, dyn.df,
              qs.df / dyn.df - 1.0, dyn.stats.steps);
  EXPECT_NEAR(qs.df / dyn.df - 1.0, 0.0, 1e-3);
  ASSERT_EQ(qs.x.size(), dyn.x.size());
  double range = 0.0, worst = 0.0;
  for (std::size_t i = 0; i < qs.x.size(); ++i) {
    range = std::max(range, std::fabs(dyn.x[i] - dyn.x[0]));
    worst = std::max(worst, std::fabs(qs.x[i] - dyn.x[i]));
    EXPECT_EQ(qs.contact[i], dyn.contact[i]);
  }
  EXPECT_LT(worst, 2e-2 * range) << "x: quasi-static vs dynamic, worst " << worst << " of a range " << range;
  EXPECT_EQ(qs.time_s, dyn.time_s);
}

TEST(QuasiStatic, OneRpmTakesTheQuasiStaticPath) {
  const GearPairModel m(ModelConfig{}, {1.0, 5000.0});
  EXPECT_LT(speed_ratio(m), SimulationOptions{}.quasi_static_speed_ratio);
  const SimulationResult r = simulate(ModelConfig{}, {1.0, 5000.0});
  EXPECT_TRUE(r.quasi_static);
  EXPECT_EQ(r.stats.steps, 0);
  // N = 4e-4: the static limit DF -> 1 (no load fluctuation in the preset) within O(N)
  EXPECT_GT(r.df, 1.0);
  EXPECT_LT(r.df, 1.001);
  EXPECT_EQ(r.separations, 0);
  EXPECT_TRUE(r.periodic);
  // zero load has no static contact: the dynamic path
  EXPECT_FALSE(quasi_static_applies(GearPairModel(ModelConfig{}, {1.0, 0.0}), SimulationOptions{}));
}

// The transient stop: without mesh damping the decay time is infinite and the fixed count is
// max_transient_revolutions (20); the contact law's damping still settles the orbit, and the
// periodicity test at the markers ends the transient once the state repeats.
TEST(TransientStop, EndsAtTheFirstRepeatingMarkerWithTheSameDf) {
  ModelConfig c;
  c.mesh.damping_ratio = 0.0;
  const OperatingPoint op{2000.0, 5000.0};
  SimulationOptions o;
  o.samples_per_mesh = 4;
  o.transient_periodicity_tolerance = 0.0;
  const Timed full = timed_simulate(c, op, o);
  o.transient_periodicity_tolerance = 1e-8;
  const Timed stop = timed_simulate(c, op, o);
  const double t_rev = 60.0 / op.rpm;
  std::printf("transient stop: %.3f s (%ld steps, %.0f ms) instead of %.3f s (%ld steps, %.0f ms); DF rel diff %.2e\n",
              stop.r.transient_s, stop.r.stats.steps, stop.ms, full.r.transient_s, full.r.stats.steps, full.ms,
              stop.r.df / full.r.df - 1.0);
  EXPECT_NEAR(full.r.transient_s, 20 * t_rev, 1e-12);
  EXPECT_LT(stop.r.transient_s, 0.5 * full.r.transient_s);
  EXPECT_GE(stop.r.transient_s, 2 * t_rev - 1e-12);
  const double revs = stop.r.transient_s / t_rev;
  EXPECT_NEAR(revs, std::round(revs), 1e-9) << "the record starts at a marker";
  EXPECT_TRUE(stop.r.periodic);
  EXPECT_NEAR(stop.r.df / full.r.df - 1.0, 0.0, 1e-7);
  EXPECT_EQ(stop.r.separations, full.r.separations);
  ASSERT_EQ(stop.r.x.size(), full.r.x.size());
  for (std::size_t i = 0; i < stop.r.x.size(); ++i) EXPECT_NEAR(stop.r.x[i], full.r.x[i], 1e-6) << i;
  // a sweep chaining the periodic state: the planned transient is 20 revolutions (a whole number,
  // so its first marker is the start itself) and it ends at the first comparison
  o.initial_state = stop.r.final_state;
  const SimulationResult chained = simulate(c, op, o);
  EXPECT_NEAR(chained.transient_s, t_rev, 1e-12);
  EXPECT_NEAR(chained.df / full.r.df - 1.0, 0.0, 1e-7);
}

}  // namespace

// record_from_initial_state: no transient, the record's first sample is the given state, and the
// same revolution integrated after the default one-revolution transient gives the same final state.
TEST(InitialState, RecordFromTheGivenStateSkipsTheTransient) {
  ModelConfig c;
  const OperatingPoint op{1000.0, 5000.0};
  SimulationOptions o;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  const SimulationResult settled = simulate(c, op, o);
  o.initial_state = settled.final_state;
  o.record_from_initial_state = true;
  o.max_extra_revolutions = 0;
  const SimulationResult r = simulate(c, op, o);
  EXPECT_EQ(r.transient_s, 0.0);
  EXPECT_NEAR(r.x.front(), settled.final_state[0], 1e-12 * std::fabs(settled.final_state[0]));
  EXPECT_NEAR(r.dx_dtau.front(), settled.final_state[1], 1e-9 * std::fabs(settled.final_state[1]));
  EXPECT_NEAR(r.df, settled.df, 1e-8 * settled.df);  // both lie on the periodic orbit
  SimulationOptions bad;
  bad.record_from_initial_state = true;
  EXPECT_THROW(simulate(c, op, bad), ConfigError);
}

// start_mesh_period / record_mesh_periods: two segments (mesh periods 0..k and k..z1) chained end
// to start give the state one revolution later, and the segments' samples are the revolution's.
TEST(InitialState, SegmentsOfMeshPeriodsChainToTheRevolution) {
  ModelConfig c;
  const OperatingPoint op{1000.0, 5000.0};
  SimulationOptions o;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  o.samples_per_mesh = 8;
  const SimulationResult settled = simulate(c, op, o);
  o.initial_state = settled.final_state;
  o.record_from_initial_state = true;
  o.max_extra_revolutions = 0;
  const SimulationResult rev = simulate(c, op, o);
  const int z1 = static_cast<int>(rev.x.size()) / o.samples_per_mesh, k = 25;
  SimulationOptions first = o, second = o;
  first.record_mesh_periods = k;
  const SimulationResult a = simulate(c, op, first);
  ASSERT_EQ(a.x.size(), static_cast<std::size_t>(k * o.samples_per_mesh));
  second.initial_state = a.final_state;
  second.start_mesh_period = k;
  second.record_mesh_periods = z1 - k;
  const SimulationResult b = simulate(c, op, second);
  ASSERT_EQ(b.x.size(), static_cast<std::size_t>((z1 - k) * o.samples_per_mesh));
  for (std::size_t i = 0; i < rev.final_state.size(); ++i)
    EXPECT_NEAR(b.final_state[i], rev.final_state[i], 1e-8 * (1.0 + std::fabs(rev.final_state[i]))) << i;
  EXPECT_NEAR(a.x[3], rev.x[3], 1e-9);  // the stop time changes CVODE's steps, not the trajectory
  EXPECT_NEAR(b.x[5], rev.x[k * o.samples_per_mesh + 5], 1e-8);
  EXPECT_NEAR(std::max(a.df, b.df), rev.df, 1e-8 * rev.df);
  SimulationOptions bad = o;
  bad.record_from_initial_state = false;
  bad.record_mesh_periods = 3;
  EXPECT_THROW(simulate(c, op, bad), ConfigError);
  bad = o;
  bad.start_mesh_period = -1;
  EXPECT_THROW(simulate(c, op, bad), ConfigError);
}

// The transient's start at 1000x the tolerances (transient_tolerance_factor): its errors are damped
// by e^-11.5 before the record, so DF stays within a small fraction of rtol of the transient at
// the full tolerance, with fewer steps (2500 rpm: 43 % of the simulated time is transient).
TEST(TransientTolerance, LooseStartKeepsDfWithFewerSteps) {
  const ModelConfig c;
  const OperatingPoint op{2500.0, 5000.0};
  SimulationOptions o;
  o.samples_per_mesh = 4;
  o.transient_tolerance_factor = 1.0;
  const SimulationResult full = simulate(c, op, o);
  o.transient_tolerance_factor = 1000.0;
  const SimulationResult loose = simulate(c, op, o);
  std::printf("loose transient start: %ld steps instead of %ld; DF rel diff %.2e\n", loose.stats.steps, full.stats.steps,
              loose.df / full.df - 1.0);
  EXPECT_NEAR(loose.df / full.df - 1.0, 0.0, 1e-8);  // measured 3e-10 at rtol 1e-8
  EXPECT_LT(static_cast<double>(loose.stats.steps), 0.95 * static_cast<double>(full.stats.steps));  // measured -11 %
  EXPECT_NEAR(loose.transient_s, full.transient_s, 1e-15);
  EXPECT_EQ(loose.separations, full.separations);
  // the idle flank's kink root is dead: without contact events, every root return is a kink
  EXPECT_EQ(loose.stats.contact_events, 0);
  EXPECT_EQ(loose.stats.root_returns, loose.stats.kink_roots);
  EXPECT_GT(loose.stats.kink_roots, 100);
  for (double bad_factor : {0.5, 2e6, std::nan("")}) {
    SimulationOptions bad;
    bad.transient_tolerance_factor = bad_factor;
    try {
      simulate(c, op, bad);
      ADD_FAILURE() << "no error for transient_tolerance_factor " << bad_factor;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("transient_tolerance_factor"), std::string::npos) << e.what();
    }
  }
}
