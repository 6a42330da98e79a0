// simulate_runup(): the speed profile's kinematics, a constant profile against the steady record,
// the train's inertia torque against its closed form (rigid and with shaft compliance), bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <vector>

#include "gearcore/errors.hpp"
#include "gearcore/gear_geometry.hpp"
#include "gearcore/runup.hpp"
#include "gearcore/simulation.hpp"
#include "gearcore/speed_profile.hpp"
#include "linear_config.hpp"

namespace {

using namespace gearcore;

constexpr double kPi = 3.14159265358979323846;

using testing_configs::linear_quiet_config;

TEST(SpeedProfile, AngleIsTheExactIntegralOfThePiecewiseLinearSpeed) {
  const SpeedProfile p({0.0, 1.0, 3.0}, {600.0, 1200.0, 300.0});
  const double w = 2.0 * kPi / 60.0;
  // angle at t = 2: 1 s from 600 to 1200 rpm, then 1 s from 1200 rpm at -450 rpm/s
  const double expected = w * (0.5 * (600.0 + 1200.0) * 1.0 + 1200.0 * 1.0 - 0.5 * 450.0 * 1.0);
  const SpeedProfile::State s = p.at(2.0);
  EXPECT_NEAR(s.angle_rad, expected, 1e-12 * expected);
  EXPECT_NEAR(s.omega_rad_s, w * 750.0, 1e-12);
  EXPECT_NEAR(s.alpha_rad_s2, -w * 450.0, 1e-12);
  // constant outside the knots, angle continuous
  EXPECT_NEAR(p.at(-0.5).angle_rad, -0.5 * w * 600.0, 1e-12);
  EXPECT_EQ(p.at(-0.5).alpha_rad_s2, 0.0);
  EXPECT_NEAR(p.at(4.0).angle_rad, p.at(3.0).angle_rad + w * 300.0, 1e-9);
  EXPECT_DOUBLE_EQ(p.max_rpm(), 1200.0);
  EXPECT_DOUBLE_EQ(p.min_rpm(), 300.0);
}

TEST(SpeedProfile, BadKnotsAreErrorsNamingTheKnot) {
  EXPECT_THROW(SpeedProfile({0.0}, {600.0}), ConfigError);
  EXPECT_THROW(SpeedProfile({0.0, 1.0}, {600.0}), ConfigError);
  EXPECT_THROW(SpeedProfile({0.5, 1.0}, {600.0, 700.0}), ConfigError);
  EXPECT_THROW(SpeedProfile({0.0, 1.0, 1.0}, {600.0, 700.0, 800.0}), ConfigError);
  EXPECT_THROW(SpeedProfile({0.0, 1.0}, {600.0, -1.0}), ConfigError);
  EXPECT_THROW(SpeedProfile({0.0, std::nan("")}, {600.0, 700.0}), ConfigError);
  EXPECT_THROW(SpeedProfile::linear(300.0, 2500.0, 0.0), ConfigError);
  try {
    SpeedProfile({0.0, 1.0}, {600.0, 0.0});
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("rpm[1]"), std::string::npos) << e.what();
  }
}

TEST(Runup, BadOptionsAreConfigErrors) {
  RunupOptions o;
  o.rtol = 0.0;
  EXPECT_THROW(validate(o), ConfigError);
  o = RunupOptions{};
  o.samples_per_mesh = 0;
  EXPECT_THROW(validate(o), ConfigError);
  o = RunupOptions{};
  o.max_samples = 10;
  EXPECT_THROW(simulate_runup(ModelConfig{}, SpeedProfile::linear(300.0, 2500.0, 1.0), 5000.0, o), ConfigError);
  EXPECT_THROW(simulate_runup(ModelConfig{}, SpeedProfile::linear(300.0, 2500.0, 1.0), -1.0), ConfigError);
}

// A profile at one constant speed is a steady point: after the settle, every sample agrees with
// the steady record at the same pinion angle to the integration's tolerance.
TEST(Runup, ConstantProfileReproducesTheSteadyRecord) {
  const ModelConfig c;  // the preset: TE orders, stiffness harmonics, Hunt-Crossley
  const double rpm = 800.0, torque = 5000.0, t_rev = 60.0 / rpm;
  SimulationOptions so;
  so.samples_per_mesh = 16;
  so.rtol = 1e-10;
  so.atol = 1e-12;
  const SimulationResult steady = simulate(c, {rpm, torque}, so);
  RunupOptions ro;
  ro.samples_per_mesh = 16;
  ro.rtol = 1e-10;
  ro.atol = 1e-12;
  ro.settle_time_constants = 40.0;
  const RunupResult ramp = simulate_runup(c, SpeedProfile({0.0, 2.0 * t_rev}, {rpm, rpm}), torque, ro);
  ASSERT_NEAR(ramp.sample_interval_s, steady.time_s[1] - steady.time_s[0], 1e-15);
  const std::size_t n = steady.x.size();
  ASSERT_GE(ramp.x.size(), 2 * n);
  double worst = 0.0, range = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    worst = std::max(worst, std::fabs(ramp.x[n + i] - steady.x[i]));
    range = std::max(range, std::fabs(steady.x[i] - steady.x[0]));
  }
  std::printf("constant profile at %g rpm: max |x_ramp - x_steady| = %.3e (range of x %.3e), %ld steps\n", rpm, worst,
              range, ramp.stats.steps);
  EXPECT_LT(worst, 1e-6 * range);
  EXPECT_NEAR(ramp.pinion_angle_rad[n], 2.0 * kPi, 1e-9);
  EXPECT_NEAR(ramp.speed_rpm[n], rpm, 1e-12 * rpm);
}

// A linear mesh under a steady acceleration alpha settles to the quasi-static mesh force of the
// accelerated train, SMF + (I2 / Rb2^2) Rb1 alpha: the gear's inertia torque comes through the
// mesh, whether the drive is the pinion (rigid) or a motor behind a shaft. With the quoted me the
// inertias are scaled alike (me_quoted / me_derived), as in the mesh equation itself.
TEST(Runup, InertiaTorqueOfTheTrainLoadsTheMesh) {
  for (bool shaft : {false, true}) {
    ModelConfig c = linear_quiet_config();
    c.mesh.damping_ratio = 0.2;  // the start transient dies within the ramp
    if (shaft) {
      ShaftComplianceConfig s;
      s.frequency_hz = 900.0;
      s.inertia_ratio = 3.0;
      s.damping_ratio = 0.2;
      c.effects.shaft_compliance = s;
    }
    const GearGeometry g = compute_geometry(c);
    const double rb1 = g.base_radius_m[0], rb2 = g.base_radius_m[1];
    const double me_derived = 1.0 / (rb1 * rb1 / c.gear.inertia_kgm2[0] + rb2 * rb2 / c.gear.inertia_kgm2[1]);
    const double scale = *c.mesh.equivalent_mass_kg / me_derived;
    const double m2 = scale * c.gear.inertia_kgm2[1] / (rb2 * rb2);
    for (double direction : {1.0, -1.0}) {
      // 1000 <-> 3000 rpm in 0.05 s: alpha = 4189 rad/s^2, the inertia force ~ 4 kN
      const double r0 = direction > 0 ? 1000.0 : 3000.0, r1 = direction > 0 ? 3000.0 : 1000.0, T = 0.05;
      const double alpha = (r1 - r0) * 2.0 * kPi / 60.0 / T;
      RunupOptions o;
      o.samples_per_mesh = 8;
      const RunupResult r = simulate_runup(c, SpeedProfile::linear(r0, r1, T), 5000.0, o);
      const double expected = r.smf_N + m2 * rb1 * alpha;
      // mean over the second half of the ramp (the settle transient has gone)
      double sum = 0.0;
      std::size_t count = 0;
      for (std::size_t i = 0; i < r.time_s.size(); ++i)
        if (r.time_s[i] > 0.5 * T && r.time_s[i] < T) { sum += r.dmf_N[i]; ++count; }
      const double mean = sum / static_cast<double>(count);
      std::printf("%s, %s: mean DMF %.6f N, SMF + m2 Rb1 alpha = %.6f N (inertia share %.1f N)\n",
                  shaft ? "shaft compliance" : "rigid", direction > 0 ? "run-up" : "coast-down", mean, expected,
                  m2 * rb1 * alpha);
      EXPECT_NEAR(mean, expected, 1e-4 * std::fabs(m2 * rb1 * alpha));
      EXPECT_EQ(r.separations, 0);
    }
  }
}

// The mesh phase follows the integrated angle: a tooth fault of tooth j meets the mesh at pinion
// angle 2 pi j / z1 (mod 2 pi) whatever the speed, so the force dips at those angles along a ramp.
TEST(Runup, ToothFaultFollowsThePinionAngle) {
  ModelConfig c = linear_quiet_config();
  ToothFaultConfig f;
  f.tooth = 10;
  f.depth = 0.5;
  f.width_mesh_periods = 1.0;
  f.window = FaultWindow::rectangular;
  c.effects.tooth_fault = f;
  RunupOptions o;
  o.samples_per_mesh = 32;
  const RunupResult r = simulate_runup(c, SpeedProfile::linear(300.0, 600.0, 0.5), 5000.0, o);
  const double z1 = c.gear.teeth[0];
  // within the window the stiffness halves and the (quasi-static, N << 1) deflection doubles
  int inside = 0, outside = 0;
  double x_in = 0.0, x_out = 0.0;
  for (std::size_t i = 0; i < r.x.size(); ++i) {
    const double s = std::fmod(r.pinion_angle_rad[i] / (2.0 * kPi) * z1 - f.tooth, z1);
    const double u = s < 0 ? s + z1 : s;
    if (r.time_s[i] < 0.1) continue;
    if (u > 0.2 && u < 0.8) { x_in += r.x[i] - 1.0; ++inside; }
    if (u > 2.0 && u < z1 - 1.0) { x_out += r.x[i] - 1.0; ++outside; }
  }
  ASSERT_GT(inside, 0);
  const double ratio = (x_in / inside) / (x_out / outside);
  std::printf("tooth fault on a ramp: deflection inside / outside the window = %.4f (expected ~2)\n", ratio);
  EXPECT_NEAR(ratio, 2.0, 0.1);
}

}  // namespace

namespace {

// The record's grid: t_k = k dt from 0 to the profile's end, strictly increasing, the end included
// when it falls on the grid, the speed and angle those of the profile.
TEST(Runup, RecordCoversTheProfileOnItsGrid) {
  for (double seconds : {0.05, 0.0731}) {
    RunupOptions o;
    o.samples_per_mesh = 4;
    const SpeedProfile p = SpeedProfile::linear(2000.0, 1000.0, seconds);
    const RunupResult r = simulate_runup(ModelConfig{}, p, 5000.0, o);
    ASSERT_GE(r.time_s.size(), 2u);
    EXPECT_EQ(r.time_s.front(), 0.0);
    for (std::size_t i = 1; i < r.time_s.size(); ++i) ASSERT_GT(r.time_s[i], r.time_s[i - 1]) << i;
    EXPECT_LE(r.time_s.back(), seconds);
    EXPECT_GT(r.time_s.back(), seconds - r.sample_interval_s * (1 + 1e-9));
    const std::size_t k = r.time_s.size() / 2;
    EXPECT_NEAR(r.speed_rpm[k], 2000.0 - 1000.0 * r.time_s[k] / seconds, 1e-9);
    EXPECT_NEAR(r.pinion_angle_rad[k], p.at(r.time_s[k]).angle_rad, 1e-12);
  }
}

}  // namespace
