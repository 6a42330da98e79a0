// simulate(state_jacobian = true): final_state_jacobian, the variational equations' Phi = d y(t) /
// d y(t0) over a segment from a given state, against the linear oscillator's transition matrix
// exp(A t) and against central differences of final_state over initial_state (Richardson-extrapolated,
// at tighter tolerances) on segments without contact loss, with drive-flank separations (n = 1 and
// the seed's 1.5), in impact mode (the damping reset at each entry) and with shaft compliance (n = 4).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "gearcore/errors.hpp"
#include "gearcore/gear_pair_model.hpp"
#include "gearcore/simulation.hpp"
#include "linear_config.hpp"

namespace {

using namespace gearcore;

// One segment of `mesh_periods` mesh periods from y0 at a marker, at tolerance rtol (atol = rtol / 100).
SimulationOptions segment(const std::vector<double>& y0, int mesh_periods, double rtol, bool jacobian,
                          double jacobian_rtol = 1e-10) {
  SimulationOptions o;
  o.initial_state = y0;
  o.record_from_initial_state = true;
  o.record_mesh_periods = mesh_periods;
  o.max_extra_revolutions = 0;
  o.rtol = rtol;
  o.atol = rtol * 1e-2;
  o.state_jacobian = jacobian;
  o.state_jacobian_rtol = jacobian_rtol;
  return o;
}

using Matrix = std::vector<double>;  // n x n row-major

// Central differences of final_state over initial_state, steps h and h / 2 Richardson-extrapolated
// (error O(h^4)); steps relative to each state's range over the orbit.
Matrix central_differences(const ModelConfig& c, const OperatingPoint& op, const std::vector<double>& y0,
                           const std::vector<double>& scale, int mesh_periods, double h) {
  const int n = static_cast<int>(y0.size());
  auto column = [&](int j, double step) {
    std::vector<double> yp = y0, ym = y0;
    yp[j] += step;
    ym[j] -= step;
    const auto a = simulate(c, op, segment(yp, mesh_periods, 1e-13, false)).final_state;
    const auto b = simulate(c, op, segment(ym, mesh_periods, 1e-13, false)).final_state;
    std::vector<double> d(n);
    for (int i = 0; i < n; ++i) d[i] = (a[i] - b[i]) / (2.0 * step);
    return d;
  };
  Matrix out(n * n);
  for (int j = 0; j < n; ++j) {
    const double step = h * scale[j];
    const auto d1 = column(j, step), d2 = column(j, 0.5 * step);
    for (int i = 0; i < n; ++i) out[i * n + j] = d2[i] + (d2[i] - d1[i]) / 3.0;
  }
  return out;
}

double relative_difference(const Matrix& a, const Matrix& b) {
  double diff = 0.0, size = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    diff = std::max(diff, std::fabs(a[k] - b[k]));
    size = std::max(size, std::fabs(b[k]));
  }
  return diff / size;
}

struct Case {
  ModelConfig config;
  OperatingPoint op;
  std::vector<double> y0, scale;
};

// The steady state at a marker and each state's range over a revolution (the twist's from a
// revolution of segment ends).
Case settled(const ModelConfig& c, const OperatingPoint& op) {
  const SimulationResult r = simulate(c, op);
  Case k{c, op, r.final_state, {}};
  const auto [xlo, xhi] = std::minmax_element(r.x.begin(), r.x.end());
  const auto [vlo, vhi] = std::minmax_element(r.dx_dtau.begin(), r.dx_dtau.end());
  k.scale = {std::max(*xhi - *xlo, 1e-2), std::max(*vhi - *vlo, 1e-2)};
  for (std::size_t j = 2; j < k.y0.size(); ++j) k.scale.push_back(std::max(1e-2, 0.1 * std::fabs(k.y0[j])));
  return k;
}

// Phi of a 4-mesh-period segment against central differences; returns the segment's events. The
// differences' own floor: Richardson from steps 2e-4 and 1e-4 of the range and from 1e-4 and 5e-5
// differ by 1-4e-6 of |Phi| on the issue's case (the map's noise at rtol 1e-13 over the step),
// while Phi at rtol 1e-12 and at 1e-14 agree to 9e-7.
long expect_matches_differences(const Case& k, const char* name, double limit = 5e-6) {
  constexpr int kMeshPeriods = 4;
  const SimulationResult r = simulate(k.config, k.op, segment(k.y0, kMeshPeriods, 1e-12, true));
  const int n = static_cast<int>(k.y0.size());
  EXPECT_EQ(r.final_state_jacobian.size(), static_cast<std::size_t>(n * n)) << name;
  const Matrix fd = central_differences(k.config, k.op, k.y0, k.scale, kMeshPeriods, 2e-4);
  const double err = relative_difference(r.final_state_jacobian, fd);
  std::printf("%s: %zu contact events in the segment, |Phi - central differences| / |Phi| = %.2e\n", name,
              r.events.size(), err);
  EXPECT_LT(err, limit) << name;
  return static_cast<long>(r.events.size());
}

ModelConfig issue_case(double exponent) {
  ModelConfig c;  // the chen2014 preset
  c.mesh.exponent = exponent;
  c.mesh.damping_ratio = 0.03;
  return c;
}

TEST(StateJacobian, LinearOscillatorIsItsTransitionMatrix) {
  // constant stiffness, no static TE, e = 1 (D = 0), contact never lost: x'' + 2 xi x' + (x - 1) = F0
  const ModelConfig c = testing_configs::linear_quiet_config();
  const double xi = c.mesh.damping_ratio;
  const OperatingPoint op{1000.0, 5000.0};
  const GearPairModel m(c, op);
  // a start off equilibrium, so that the state moves while staying in contact
  const std::vector<double> y0 = {1.0 + m.static_load() * 1.2, 0.05 * m.static_load()};
  for (int periods : {1, 3, 7}) {
    const SimulationResult r = simulate(c, op, segment(y0, periods, 1e-13, true, 1e-12));
    ASSERT_TRUE(r.events.empty());
    const double t = periods * m.natural_frequency_rad_s() / m.mesh_frequency_hz();
    // exp(A t), A = [[0, 1], [-1, -2 xi]]
    const double wd = std::sqrt(1.0 - xi * xi), e = std::exp(-xi * t), cs = std::cos(wd * t), sn = std::sin(wd * t);
    const Matrix exact = {e * (cs + xi / wd * sn), e * sn / wd, -e * sn / wd, e * (cs - xi / wd * sn)};
    const double err = relative_difference(r.final_state_jacobian, exact);
    std::printf("linear oscillator over %d mesh periods: |Phi - exp(A t)| / |Phi| = %.2e\n", periods, err);
    EXPECT_LT(err, 1e-7);
  }
}

TEST(StateJacobian, MatchesCentralDifferencesWithoutContactLoss) {
  const Case k = settled(issue_case(1.0), OperatingPoint{1800.0, 500.0});
  EXPECT_EQ(expect_matches_differences(k, "n = 1.0, 1800 rpm, 500 N m"), 0);
}

TEST(StateJacobian, MatchesCentralDifferencesAcrossSeparations) {
  const Case k1 = settled(issue_case(1.0), OperatingPoint{800.0, 500.0});
  EXPECT_GT(expect_matches_differences(k1, "n = 1.0, 800 rpm, 500 N m"), 0);
  const Case k15 = settled(issue_case(1.5), OperatingPoint{1338.0, 500.0});
  EXPECT_GT(expect_matches_differences(k15, "n = 1.5, 1338 rpm, 500 N m"), 0);
}

TEST(StateJacobian, ImpactModeCarriesTheDampingReset) {
  // D(v-) of each episode is set from the entry velocity: a state-dependent reset whose
  // sensitivity dD/dy0 enters Phi after each entry
  ModelConfig c = issue_case(1.5);
  c.contact.damping_velocity = DampingVelocity::impact;
  const Case k = settled(c, OperatingPoint{1338.0, 500.0});
  EXPECT_GT(expect_matches_differences(k, "impact mode, n = 1.5, 1338 rpm, 500 N m"), 0);
}

TEST(StateJacobian, ShaftComplianceHasFourStates) {
  ModelConfig c = issue_case(1.0);
  c.effects.shaft_compliance = ShaftComplianceConfig{};
  c.effects.shaft_compliance->frequency_hz = 900.0;
  c.effects.shaft_compliance->inertia_ratio = 2.0;
  c.effects.shaft_compliance->damping_ratio = 0.05;
  const Case k = settled(c, OperatingPoint{800.0, 500.0});
  ASSERT_EQ(k.y0.size(), 4u);
  expect_matches_differences(k, "shaft compliance, n = 1.0, 800 rpm, 500 N m");
}

// d final_state / d p against central differences in p (Richardson from steps h and h / 2), the
// segment at fixed mesh periods (its ends move in time with the speed). The differences' floor is
// ~1e-5 here: dP/dp h is only 1e-5 of the state at h = 0.08 rpm (1e-10 noise at rtol 1e-13 over
// that); so the column is also checked against itself at rtol 1e-14 (returned in *converged).
double parameter_error(const Case& k, OperatingParameter p, int start_mesh_period, double h, const char* name,
                       double* converged) {
  SimulationOptions o = segment(k.y0, 4, 1e-12, true);
  o.start_mesh_period = start_mesh_period;
  o.parameter_sensitivity = p;
  const SimulationResult r = simulate(k.config, k.op, o);
  SimulationOptions tight = o;
  tight.rtol = 1e-14;
  tight.atol = 1e-16;
  tight.state_jacobian_rtol = 1e-13;
  *converged = relative_difference(r.final_state_parameter_derivative,
                                   simulate(k.config, k.op, tight).final_state_parameter_derivative);
  const int n = static_cast<int>(k.y0.size());
  EXPECT_EQ(r.final_state_parameter_derivative.size(), static_cast<std::size_t>(n));
  auto at = [&](double dp) {
    OperatingPoint op = k.op;
    (p == OperatingParameter::rpm ? op.rpm : op.torque_Nm) += dp;
    SimulationOptions plain = segment(k.y0, 4, 1e-13, false);
    plain.start_mesh_period = start_mesh_period;
    return simulate(k.config, op, plain).final_state;
  };
  auto central = [&](double step) {
    const auto a = at(step), b = at(-step);
    std::vector<double> d(n);
    for (int i = 0; i < n; ++i) d[i] = (a[i] - b[i]) / (2.0 * step);
    return d;
  };
  const auto d1 = central(h), d2 = central(0.5 * h);
  Matrix fd(n);
  for (int i = 0; i < n; ++i) fd[i] = d2[i] + (d2[i] - d1[i]) / 3.0;
  const double err = relative_difference(r.final_state_parameter_derivative, fd);
  std::printf("%s: %zu contact events, |dP/dp - central differences| / |dP/dp| = %.2e, against rtol 1e-14 %.2e\n",
              name, r.events.size(), err, *converged);
  return err;
}

TEST(StateJacobian, ParameterColumnMatchesDifferencesInSpeedAndTorque) {
  const Case k = settled(issue_case(1.0), OperatingPoint{800.0, 500.0});
  double converged = 0;
  // late in the revolution, where the segment's start has moved furthest with the speed
  EXPECT_LT(parameter_error(k, OperatingParameter::rpm, 40, 0.08, "d/d rpm, 800 rpm, mesh periods 40-44", &converged), 5e-5);
  EXPECT_LT(converged, 5e-6);
  EXPECT_LT(parameter_error(k, OperatingParameter::torque, 0, 0.5, "d/d torque, 800 rpm, mesh periods 0-4", &converged),
            1e-5);
  EXPECT_LT(converged, 5e-6);
  const Case s = settled(issue_case(1.0), OperatingPoint{1800.0, 500.0});
  EXPECT_LT(parameter_error(s, OperatingParameter::rpm, 12, 0.08, "d/d rpm, 1800 rpm, mesh periods 12-16", &converged),
            5e-5);
  EXPECT_LT(converged, 5e-6);
  ModelConfig impact = issue_case(1.5);
  impact.contact.damping_velocity = DampingVelocity::impact;
  SimulationOptions o = segment(k.y0, 4, 1e-10, true);
  o.parameter_sensitivity = OperatingParameter::rpm;
  EXPECT_THROW(simulate(impact, k.op, o), ConfigError);
  o.state_jacobian = false;
  EXPECT_THROW(simulate(k.config, k.op, o), ConfigError);
}

TEST(StateJacobian, RefusedWhereTheFlowHasNone) {
  const Case k = settled(issue_case(1.0), OperatingPoint{800.0, 500.0});
  SimulationOptions o = segment(k.y0, 4, 1e-10, true);
  o.record_from_initial_state = false;
  o.record_mesh_periods = 0;
  EXPECT_THROW(simulate(k.config, k.op, o), ConfigError);
  ModelConfig mesh_only = k.config;
  mesh_only.mesh.viscous = ViscousMode::mesh_only;
  try {
    simulate(mesh_only, k.op, segment(k.y0, 4, 1e-10, true));
    ADD_FAILURE() << "mesh_only viscous mode: expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("state_jacobian"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("mesh_only"), std::string::npos) << e.what();
  }
  ModelConfig exact_law = k.config;
  exact_law.contact.rate_regularization_m_per_s = 0.0;
  EXPECT_THROW(simulate(exact_law, k.op, segment(k.y0, 4, 1e-10, true)), ConfigError);
  EXPECT_THROW(simulate(k.config, k.op, segment(k.y0, 4, 1e-10, true, -1.0)), ConfigError);
}

TEST(StateJacobian, LeavesTheStateAsItWas) {
  // the state's error weights are scaled so that its steps are those of the plain integration
  // when Phi is outside the error test
  const Case k = settled(issue_case(1.0), OperatingPoint{800.0, 500.0});
  const SimulationResult plain = simulate(k.config, k.op, segment(k.y0, 4, 1e-10, false));
  const SimulationResult with = simulate(k.config, k.op, segment(k.y0, 4, 1e-10, true, 0.0));
  for (std::size_t i = 0; i < plain.final_state.size(); ++i)
    EXPECT_NEAR(with.final_state[i], plain.final_state[i], 1e-9 * std::max(1.0, std::fabs(plain.final_state[i])));
  EXPECT_NEAR(static_cast<double>(with.stats.steps), static_cast<double>(plain.stats.steps), 0.01 * static_cast<double>(plain.stats.steps));
  EXPECT_TRUE(plain.final_state_jacobian.empty());
}

}  // namespace
