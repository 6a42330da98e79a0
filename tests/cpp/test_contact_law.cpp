// Contact force (MODEL.md §4-5): the damping laws, the backlash function and its limits, and the
// analytic Jacobian of the model against finite differences; the excitation the contact sees from
// the static TE at gear-shaft orders and gear-side runout, and where the torque ripple acts.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "gearcore/contact_law.hpp"
#include "gearcore/gear_pair_model.hpp"
#include "gearcore/model_config.hpp"

namespace {

using namespace gearcore;

// Constant stiffness, no static TE: b = 1, k = 1.
ModelConfig quiet_config() {
  ModelConfig c;
  c.mesh.stiffness_harmonics = 0;
  c.te.shaft_orders_rad = {0.0, 0.0, 0.0, 0.0};
  c.te.mesh_orders_rad = {0.0, 0.0, 0.0};
  return c;
}

// h(v) = D(v) v of the seed law, written out (eq 7, 14)
double seed_e(double v) { return 1.0 - 0.022 * std::pow(v, 0.36); }
double seed_h(double v) {
  const double e = seed_e(v);
  return 6.0 * (1.0 - e) / ((2.0 * e - 1.0) * (2.0 * e - 1.0) + 3.0);
}

TEST(ContactLaw, SeedRestitutionAndDampingCoefficient) {
  ContactLaw law{ContactConfig{}};
  EXPECT_EQ(law.kind(), ContactLawKind::hunt_crossley);
  EXPECT_TRUE(law.multiplicative());
  for (double v : {1e-3, 0.1, 1.0, 5.0, 20.0}) {
    EXPECT_NEAR(law.restitution(v), seed_e(v), 1e-15) << v;
    EXPECT_NEAR(law.damping_coefficient(v), seed_h(v) / v, 1e-14 * seed_h(v) / v) << v;
    // continuous mode: D(|rate|) rate, odd in the rate
    EXPECT_NEAR(law.continuous_product(v), seed_h(v), 1e-15) << v;
    EXPECT_NEAR(law.continuous_product(-v), -seed_h(v), 1e-15) << v;
  }
  // numbers by hand at 1 m/s: e = 0.978, D = 6 * 0.022 / (0.956^2 + 3) = 0.0337848... s/m
  EXPECT_NEAR(law.restitution(1.0), 0.978, 1e-15);
  EXPECT_NEAR(law.damping_coefficient(1.0), 0.132 / (0.956 * 0.956 + 3.0), 1e-15);
  EXPECT_EQ(law.continuous_product(0.0), 0.0);
  // v- is floored in the coefficient (impact mode): below 1e-3 m/s it is D(1e-3)
  EXPECT_DOUBLE_EQ(law.damping_coefficient(1e-6), law.damping_coefficient(1e-3));
  EXPECT_DOUBLE_EQ(law.damping_coefficient(-0.5), law.damping_coefficient(0.5));
}

TEST(ContactLaw, ContinuousProductDerivativeMatchesFiniteDifference) {
  ContactLaw law{ContactConfig{}};
  for (double v : {1e-3, 0.01, 0.3, 2.0, 8.0}) {
    for (double sgn : {1.0, -1.0}) {
      const double rate = sgn * v, h = 1e-6 * v;
      const double fd = (law.continuous_product(rate + h) - law.continuous_product(rate - h)) / (2.0 * h);
      EXPECT_NEAR(law.continuous_product_derivative(rate), fd, 1e-6 * std::fabs(fd)) << rate;
    }
  }
}

// Below contact.rate_regularization_m_per_s (default 1e-5 m/s) the continuous-mode product
// h(|v|) sign(v), whose slope is infinite at 0, is continued linearly; 0 restores the exact law.
TEST(ContactLaw, RateRegularizationOfTheContinuousProduct) {
  ContactConfig cc;
  const double vr = cc.rate_regularization_m_per_s;
  EXPECT_EQ(vr, 1e-5);
  ContactLaw law(cc);
  for (double f : {0.1, 0.5, 0.999}) {
    EXPECT_NEAR(law.continuous_product(f * vr), f * seed_h(vr), 1e-15 * seed_h(vr)) << f;
    EXPECT_NEAR(law.continuous_product(-f * vr), -f * seed_h(vr), 1e-15 * seed_h(vr)) << f;
    EXPECT_NEAR(law.continuous_product_derivative(f * vr), seed_h(vr) / vr, 1e-12 * seed_h(vr) / vr);
  }
  // continuous at the threshold, the exact law above it
  EXPECT_NEAR(law.continuous_product(vr * (1.0 - 1e-12)), law.continuous_product(vr * (1.0 + 1e-12)), 1e-11 * seed_h(vr));
  EXPECT_NEAR(law.continuous_product(2.0 * vr), seed_h(2.0 * vr), 1e-18);
  cc.rate_regularization_m_per_s = 0.0;
  ContactLaw exact(cc);
  EXPECT_NEAR(exact.continuous_product(1e-8), seed_h(1e-8), 1e-20);
  EXPECT_GT(exact.continuous_product(1e-8), 1e-8 * seed_h(vr) / vr);  // the exact law is steeper near 0
  // the impact-mode coefficient is not regularized (it has its own floor)
  EXPECT_EQ(law.damping_coefficient(0.5), exact.damping_coefficient(0.5));
}

TEST(ContactLaw, OtherLawsUseTheirOwnRestitutionForms) {
  ContactConfig cc;
  cc.restitution = 0.7;
  const double e = 0.7, v = 0.4;
  cc.law = ContactLawKind::lankarani_nikravesh;
  EXPECT_NEAR(ContactLaw(cc).damping_coefficient(v), 3.0 * (1 - e * e) / 4.0 / v, 1e-14);
  EXPECT_EQ(ContactLaw(cc).restitution(3.0), 0.7);
  cc.law = ContactLawKind::flores;
  EXPECT_NEAR(ContactLaw(cc).damping_coefficient(v), 8.0 * (1 - e) / (5.0 * e) / v, 1e-14);
  cc.law = ContactLawKind::gonthier;
  EXPECT_NEAR(ContactLaw(cc).damping_coefficient(v), (1 - e * e) / e / v, 1e-14);
  EXPECT_NEAR(ContactLaw(cc).continuous_product(-v), -(1 - e * e) / e, 1e-14);
  cc.law = ContactLawKind::kelvin_voigt;
  ContactLaw kv(cc);
  EXPECT_FALSE(kv.multiplicative());
  EXPECT_EQ(kv.damping_coefficient(v), 0.0);
  // the linear spring-dashpot with ratio zeta rebounds with e = exp(-zeta pi / sqrt(1 - zeta^2))
  const double z = kv.kelvin_voigt_damping_ratio();
  EXPECT_GT(z, 0.0);
  EXPECT_NEAR(std::exp(-z * M_PI / std::sqrt(1.0 - z * z)), e, 1e-14);
}

// n = 1 with the damping switched off (a = 0: e = 1, D = 0) is a linear spring: F = k0 B k delta.
TEST(ContactForce, LinearExponentIsLinearInPenetration) {
  ModelConfig c = quiet_config();
  c.mesh.exponent = 1.0;
  c.contact.restitution_velocity_coefficient = 0.0;
  GearPairModel m(c, OperatingPoint{1000.0, 5000.0});
  const Excitation ex = m.excitation(0.37);
  ASSERT_EQ(ex.stiffness, 1.0);
  ASSERT_EQ(ex.gap, 1.0);
  for (double d : {1e-4, 0.01, 0.3}) {
    for (double rate : {0.0, 0.5, -0.5}) {
      const double y1[2] = {1.0 + d, rate}, y2[2] = {1.0 + 2.0 * d, rate};
      const double f1 = m.contact_force(ex, y1), f2 = m.contact_force(ex, y2);
      EXPECT_NEAR(f1, d, 1e-15) << d;
      EXPECT_NEAR(f2 / f1, 2.0, 1e-12) << d;
    }
  }
  // in newtons: k0 times the penetration in metres
  const double y[2] = {1.05, 0.0};
  EXPECT_NEAR(m.mesh_force_N(0.37, y), c.mesh.stiffness_N_per_m * 0.05 * c.mesh.half_backlash_m, 1e-6);

  // with the stiffness series on, the force is k(t) delta
  c.mesh.stiffness_harmonics = 10;
  GearPairModel mk(c, OperatingPoint{1000.0, 5000.0});
  for (double tau : {0.0, 1.3, 7.7}) {
    const Excitation e2 = mk.excitation(tau);
    const double yy[2] = {1.2, 0.1};
    EXPECT_NEAR(mk.contact_force(e2, yy), 0.2 * e2.stiffness, 1e-15);
  }
}

TEST(ContactForce, HertzianExponentWithoutDamping) {
  ModelConfig c = quiet_config();
  c.contact.restitution_velocity_coefficient = 0.0;
  GearPairModel m(c, OperatingPoint{1000.0, 5000.0});
  const Excitation ex = m.excitation(0.0);
  for (double d : {1e-6, 0.02, 0.5, 2.0}) {
    const double y[2] = {1.0 + d, 0.3};
    EXPECT_NEAR(m.contact_force(ex, y), std::pow(d, 1.5), 1e-15 * std::max(1.0, std::pow(d, 1.5)));
  }
  c.mesh.exponent = 1.3;
  GearPairModel m13(c, OperatingPoint{1000.0, 5000.0});
  const double y[2] = {1.4, 0.0};
  EXPECT_NEAR(m13.contact_force(ex, y), std::pow(0.4, 1.3), 1e-15);
}

// The seed's law in mode continuous: F = k delta^n max(0, 1 + h(|rate|) sign(rate)), rate in m/s.
TEST(ContactForce, HuntCrossleyContinuousProduct) {
  ModelConfig c = quiet_config();
  GearPairModel m(c, OperatingPoint{1000.0, 5000.0});
  const Excitation ex = m.excitation(0.0);
  const double scale = c.mesh.half_backlash_m * m.natural_frequency_rad_s();
  for (double rate : {0.02, 0.2, -0.2, 1.0, -1.0}) {
    const double y[2] = {1.1, rate};
    const double v = std::fabs(rate) * scale;
    const double expect = std::pow(0.1, 1.5) * (1.0 + (rate > 0 ? 1 : -1) * seed_h(v));
    EXPECT_NEAR(m.contact_force(ex, y), expect, 1e-14) << rate;
    EXPECT_NEAR(m.penetration_rate_m_per_s(0.0, y, Flank::drive), rate * scale, 1e-15);
  }
}

TEST(ContactForce, NoForceInsideTheGap) {
  ModelConfig c = quiet_config();
  GearPairModel m(c, OperatingPoint{1000.0, 5000.0});
  const Excitation ex = m.excitation(0.0);
  for (double x : {-0.999999, -0.5, 0.0, 0.3, 0.999999, 1.0, -1.0}) {
    for (double v : {-3.0, 0.0, 3.0}) {
      const double y[2] = {x, v};
      Flank f = Flank::drive;
      EXPECT_EQ(m.contact_force(ex, y, &f), 0.0) << x;
      EXPECT_EQ(f, Flank::none);
      EXPECT_EQ(m.mesh_force_N(0.0, y), 0.0);
    }
  }
  // with the preset's static TE the gap is b(t) = 1 + Rb1 e_s(t) / B (eq 27): the boundary moves
  GearPairModel p(ModelConfig{}, OperatingPoint{1000.0, 5000.0});
  for (double tau : {0.0, 3.1, 40.0}) {
    const Excitation e2 = p.excitation(tau);
    EXPECT_GT(std::fabs(e2.gap - 1.0), 1e-3);
    const double inside[2] = {e2.gap * (1.0 - 1e-9), 0.0}, outside[2] = {e2.gap + 1e-6, 0.0};
    const double back_in[2] = {-e2.gap * (1.0 - 1e-9), 0.0}, back_out[2] = {-e2.gap - 1e-6, 0.0};
    EXPECT_EQ(p.contact_force(e2, inside), 0.0);
    EXPECT_EQ(p.contact_force(e2, back_in), 0.0);
    EXPECT_GT(p.contact_force(e2, outside), 0.0);
    EXPECT_LT(p.contact_force(e2, back_out), 0.0);
  }
}

// max(0, 1 + D delta_dot): a contact that opens fast never pulls. Laws whose damping can exceed the
// elastic force: Kelvin-Voigt, Flores and Gonthier with a low e, and impact mode with a small v-.
TEST(ContactForce, NeverAdhesive) {
  struct Case {
    const char* name;
    ContactLawKind law;
    DampingVelocity mode;
    double e;
    double impact_v;
  };
  const Case cases[] = {
      {"kelvin_voigt", ContactLawKind::kelvin_voigt, DampingVelocity::continuous, 0.1, 0.0},
      {"flores", ContactLawKind::flores, DampingVelocity::continuous, 0.1, 0.0},
      {"gonthier", ContactLawKind::gonthier, DampingVelocity::continuous, 0.1, 0.0},
      {"hunt_crossley impact", ContactLawKind::hunt_crossley, DampingVelocity::impact, 0.8, 1e-3},
      {"lankarani_nikravesh impact", ContactLawKind::lankarani_nikravesh, DampingVelocity::impact, 0.3, 0.01},
  };
  for (const auto& cs : cases) {
    ModelConfig c = quiet_config();
    c.contact.law = cs.law;
    c.contact.damping_velocity = cs.mode;
    c.contact.restitution = cs.e;
    GearPairModel m(c, OperatingPoint{1000.0, 5000.0});
    if (cs.impact_v > 0) {
      m.set_impact_velocity(Flank::drive, cs.impact_v);
      m.set_impact_velocity(Flank::back, cs.impact_v);
    }
    const Excitation ex = m.excitation(0.0);
    // drive flank opening fast (penetration rate -5, i.e. about -28 m/s)
    const double yd[2] = {1.01, -5.0};
    Flank f;
    EXPECT_EQ(m.contact_force(ex, yd, &f), 0.0) << cs.name;
    EXPECT_EQ(f, Flank::drive);
    // back flank opening fast: x rising away from -b
    const double yb[2] = {-1.01, 5.0};
    EXPECT_EQ(m.contact_force(ex, yb, &f), 0.0) << cs.name;
    EXPECT_EQ(f, Flank::back);
    // the sign holds over a sweep of penetrations and rates
    int clamped = 0;
    for (double d = 1e-4; d < 1.0; d *= 3.0) {
      for (double r = -10.0; r <= 10.0; r += 0.25) {
        const double y1[2] = {1.0 + d, r}, y2[2] = {-1.0 - d, -r};
        const double f1 = m.contact_force(ex, y1), f2 = m.contact_force(ex, y2);
        EXPECT_GE(f1, 0.0) << cs.name << " d " << d << " rate " << r;
        EXPECT_LE(f2, 0.0) << cs.name << " d " << d << " rate " << r;
        EXPECT_EQ(f2, -f1);  // back flank: the same law with the opposite sign
        clamped += f1 == 0.0;
      }
    }
    EXPECT_GT(clamped, 0) << cs.name << ": the clamp was never reached, the test does not test it";
  }
}

// The back flank mirrors the drive flank: f(-x) = -f(x) with the rates mirrored (no TE).
TEST(ContactForce, BackFlankHasTheOppositeSign) {
  for (double n : {1.0, 1.5}) {
    ModelConfig c = quiet_config();
    c.mesh.exponent = n;
    GearPairModel m(c, OperatingPoint{1000.0, 5000.0});
    const Excitation ex = m.excitation(0.0);
    for (double d : {1e-3, 0.1, 0.7}) {
      for (double r : {-0.5, 0.0, 0.5}) {
        const double yd[2] = {1.0 + d, r}, yb[2] = {-1.0 - d, -r};
        Flank fd, fb;
        const double Fd = m.contact_force(ex, yd, &fd), Fb = m.contact_force(ex, yb, &fb);
        EXPECT_EQ(fd, Flank::drive);
        EXPECT_EQ(fb, Flank::back);
        EXPECT_GT(Fd, 0.0);
        EXPECT_LT(Fb, 0.0);
        EXPECT_EQ(Fb, -Fd);
        EXPECT_NEAR(m.penetration_rate_m_per_s(0.0, yb, Flank::back), m.penetration_rate_m_per_s(0.0, yd, Flank::drive),
                    1e-15);
      }
    }
  }
}

// The analytic Jacobian (used with BDF + Newton) against central differences of the right-hand side.
TEST(ContactForce, JacobianMatchesFiniteDifferences) {
  struct Case {
    const char* name;
    bool shaft;
    ContactLawKind law;
    double x, v;
  };
  const Case cases[] = {
      {"hc drive", false, ContactLawKind::hunt_crossley, 1.2, 0.3},
      {"hc back", false, ContactLawKind::hunt_crossley, -1.3, 0.4},
      {"hc gap", false, ContactLawKind::hunt_crossley, 0.2, 0.4},
      {"kv drive", false, ContactLawKind::kelvin_voigt, 1.2, 0.05},
      {"hc drive shaft", true, ContactLawKind::hunt_crossley, 1.2, -0.1},
      {"hc back shaft", true, ContactLawKind::hunt_crossley, -1.25, 0.1},
  };
  for (const auto& cs : cases) {
    ModelConfig c;  // preset: TE and stiffness series on
    c.contact.law = cs.law;
    if (cs.shaft) c.effects.shaft_compliance = ShaftComplianceConfig{3000.0, 2.0, 0.05};
    GearPairModel m(c, OperatingPoint{1500.0, 5000.0});
    const int n = m.state_size();
    ASSERT_EQ(n, cs.shaft ? 4 : 2);
    const double tau = 2.345;
    std::vector<double> y = {cs.x, cs.v, 0.01, -0.02};
    y.resize(n);
    std::vector<double> J(n * n), yp(y), ym(y), fp(n), fm(n);
    m.jacobian(tau, y.data(), J.data());
    for (int j = 0; j < n; ++j) {
      const double h = 1e-7;
      yp = y;
      ym = y;
      yp[j] += h;
      ym[j] -= h;
      m.rhs(tau, yp.data(), fp.data());
      m.rhs(tau, ym.data(), fm.data());
      for (int i = 0; i < n; ++i) {
        const double fd = (fp[i] - fm[i]) / (2.0 * h);
        EXPECT_NEAR(J[i + j * n], fd, 1e-6 * std::max(1.0, std::fabs(fd))) << cs.name << " d f" << i << "/d y" << j;
      }
    }
  }
}

}  // namespace

namespace {

// ---------------------------------------------------------------------------------------------
// Static TE at gear-shaft orders and runout on the gear, read back from the gap b = 1 + Rb1 e / B.

constexpr double kPi = 3.14159265358979323846;

ModelConfig quiet_pair(int z1, int z2) {
  ModelConfig c = quiet_config();
  c.gear.teeth = {z1, z2};
  return c;
}

// The static TE (rad on the pinion) and its time derivative (rad/s) at time t, from the model.
struct Te { double e, de; };
Te model_te(const ModelConfig& c, double t, double rpm = 900.0) {
  const GearPairModel m(c, OperatingPoint{rpm, 5000.0});
  const double wn = m.natural_frequency_rad_s(), scale = m.base_radius_pinion_m() / m.half_backlash_m();
  const Excitation ex = m.excitation(t * wn);
  if (c.te.combine == TeCombine::gap) return {(ex.gap - 1.0) / scale, ex.gap_rate * wn / scale};
  return {ex.shift / scale, ex.shift_rate * wn / scale};
}

}  // namespace

// sum h_k sin(k theta2 + phi_k), theta2 = theta2_0 + 2 pi f1 (z1 / z2) t, written out here.
TEST(GearSideTe, GearOrdersFollowTheGearsAngle) {
  ModelConfig c = quiet_pair(15, 30);
  c.te.gear_orders_rad = {3e-5, -1e-5, 2e-6};
  c.te.gear_phases_rad = {0.3, -1.1, 2.0};
  c.te.gear_angle_at_marker_rad = 0.7;
  const double f1 = 900.0 / 60.0, f2 = f1 * 15.0 / 30.0;
  for (auto combine : {TeCombine::gap, TeCombine::shift}) {
    c.te.combine = combine;
    for (double t : {0.0, 0.0123, 0.05, 0.1311, 0.4}) {
      double e = 0.0, de = 0.0;
      for (int k = 1; k <= 3; ++k) {
        const double a = k * (0.7 + 2.0 * kPi * f2 * t) + c.te.gear_phases_rad[k - 1];
        e += c.te.gear_orders_rad[k - 1] * std::sin(a);
        de += c.te.gear_orders_rad[k - 1] * k * 2.0 * kPi * f2 * std::cos(a);
      }
      const Te te = model_te(c, t);
      EXPECT_NEAR(te.e, e, 1e-17 + 1e-12 * std::fabs(e)) << t;
      EXPECT_NEAR(te.de, de, 1e-14 + 1e-11 * std::fabs(de)) << t;
    }
  }
  // phases default to 0
  ModelConfig d = quiet_pair(15, 30);
  d.te.gear_orders_rad = {3e-5};
  EXPECT_NEAR(model_te(d, 0.02).e, 3e-5 * std::sin(2.0 * kPi * f2 * 0.02), 1e-17);
}

// On 15/30 the gear's order 2 is the pinion's order 1: h sin(2 theta2 + phi) = h sin(theta1 + phi + 2 theta2_0),
// computed through the pinion's own TE table.
TEST(GearSideTe, GearOrderTwoOfA15To30PairIsPinionOrderOne) {
  ModelConfig g = quiet_pair(15, 30);
  g.te.gear_orders_rad = {0.0, 4e-5};
  g.te.gear_phases_rad = {0.0, 0.25};
  g.te.gear_angle_at_marker_rad = -0.4;
  ModelConfig p = quiet_pair(15, 30);
  p.te.shaft_orders_rad = {0.0, 4e-5, 0.0, 0.0};
  p.te.shaft_phases_rad = {0.25 + 2.0 * -0.4, 0.0, 0.0};
  for (double t : {0.0, 0.01, 0.077, 0.3}) {
    EXPECT_NEAR(model_te(g, t).e, model_te(p, t).e, 1e-17) << t;
    EXPECT_NEAR(model_te(g, t).de, model_te(p, t).de, 1e-14) << t;
  }
  // only k z1 / z2 integer orders repeat with the pinion
  EXPECT_TRUE(GearPairModel(g, OperatingPoint{900.0, 5000.0}).revolution_periodic());
  g.te.gear_orders_rad = {1e-6, 4e-5};
  EXPECT_FALSE(GearPairModel(g, OperatingPoint{900.0, 5000.0}).revolution_periodic());
}

// Runout on the gear of a z1 = z2 pair is runout on the pinion with the phase moved by order * theta2_0;
// orders above 64 (kept apart from the table) too.
TEST(GearSideTe, GearRunoutWithEqualTeethIsPinionRunoutWithShiftedPhase) {
  for (int z : {61, 150}) {
    for (int order : {1, 3, 64, 70}) {
      if (order > std::max(64, z / 2)) continue;
      const double a = 0.9, phase = 0.4;
      ModelConfig g = quiet_pair(z, z), p = quiet_pair(z, z);
      g.te.gear_angle_at_marker_rad = a;
      g.effects.runout = RunoutConfig{order, 2e-5, phase, Shaft::gear};
      p.effects.runout = RunoutConfig{order, 2e-5, phase + order * a, Shaft::pinion};
      for (double t : {0.0, 0.003, 0.0171, 0.2}) {
        const Te tg = model_te(g, t), tp = model_te(p, t);
        // the two angles round differently: |d(angle)| ~ 1e-15 of order (theta2_0 + 2 pi f1 t)
        const double tol = 2e-5 * 1e-15 * order * (1.0 + 2.0 * kPi * 15.0 * t);
        EXPECT_NEAR(tg.e, tp.e, tol) << z << " " << order << " " << t;
        EXPECT_NEAR(tg.de, tp.de, 1e-12 * std::fabs(tp.de) + 1e-15) << z << " " << order << " " << t;
      }
      EXPECT_TRUE(GearPairModel(g, OperatingPoint{900.0, 5000.0}).revolution_periodic());
    }
  }
  // on 15/30 the gear's order 1 is half a pinion order: not periodic in a pinion revolution
  ModelConfig h = quiet_pair(15, 30);
  h.effects.runout = RunoutConfig{1, 1e-5, 0.0, Shaft::gear};
  EXPECT_FALSE(GearPairModel(h, OperatingPoint{900.0, 5000.0}).revolution_periodic());
  EXPECT_NEAR(model_te(h, 0.05).e, 1e-5 * std::sin(2.0 * kPi * 7.5 * 0.05), 1e-17);
}

// ---------------------------------------------------------------------------------------------
// Torque ripple on the pinion or on the motor behind the shaft, against Newton's law in physical
// units: a torque dT on inertia I turns it at dT / I; x = Rb1 theta1 - Rb2 theta2 and the twist
// y = Rb1 (theta0 - theta1), both over B and per wn^2.

namespace {

ModelConfig rippled(std::optional<RippleLocation> where, bool shaft) {
  ModelConfig c;
  c.mesh.equivalent_mass_kg.reset();  // derived: the dimensionless inertias are the physical ones
  if (shaft) c.effects.shaft_compliance = ShaftComplianceConfig{650.0, 1.7, 0.02};
  TorqueRippleConfig r;
  r.order = 2.0;
  r.amplitude = 0.05;
  r.phase_rad = 0.3;
  r.location = where;
  c.effects.torque_ripple = r;
  return c;
}

// rhs(with ripple) - rhs(without) at one state and time
std::vector<double> ripple_acceleration(const ModelConfig& c, double tau) {
  ModelConfig quiet = c;
  quiet.effects.torque_ripple.reset();
  const OperatingPoint op{1300.0, 5000.0};
  const GearPairModel a(c, op), b(quiet, op);
  const std::vector<double> y = a.state_size() == 4 ? std::vector<double>{1.3, 0.02, 0.4, -0.01}
                                                    : std::vector<double>{1.3, 0.02};
  std::vector<double> ya(y.size()), yb(y.size());
  a.rhs(tau, y.data(), ya.data());
  b.rhs(tau, y.data(), yb.data());
  for (std::size_t i = 0; i < y.size(); ++i) ya[i] -= yb[i];
  return ya;
}

}  // namespace

TEST(TorqueRippleLocation, PinionAndMotorAgainstNewtonsLaw) {
  for (double tau : {0.0, 2.1, 13.7}) {
    const ModelConfig pin = rippled(RippleLocation::pinion, true);
    const GearPairModel m(pin, OperatingPoint{1300.0, 5000.0});
    const double wn = m.natural_frequency_rad_s(), t = tau / wn;
    const double dT = 5000.0 * 0.05 * std::sin(2.0 * 2.0 * kPi * (1300.0 / 60.0) * t + 0.3);
    const double I1 = pin.gear.inertia_kgm2[0], I0 = 1.7 * I1;
    const double per = m.base_radius_pinion_m() / (m.half_backlash_m() * wn * wn);
    const auto p = ripple_acceleration(pin, tau);
    EXPECT_NEAR(p[1], per * dT / I1, 1e-12 * per * 250.0 / I1) << tau;   // x'': the pinion turns
    EXPECT_NEAR(p[3], -per * dT / I1, 1e-12 * per * 250.0 / I1) << tau;  // y'': the shaft unwinds
    EXPECT_EQ(p[0], 0.0);
    EXPECT_EQ(p[2], 0.0);
    const auto mo = ripple_acceleration(rippled(RippleLocation::motor, true), tau);
    EXPECT_NEAR(mo[1], 0.0, 1e-15);                                      // the mesh feels it only via the shaft
    EXPECT_NEAR(mo[3], per * dT / I0, 1e-12 * per * 250.0 / I0) << tau;  // y'': the motor turns
    // no location: the motor behind a shaft (as before), the pinion without one
    EXPECT_EQ(ripple_acceleration(rippled(std::nullopt, true), tau), mo);
    const auto rigid = ripple_acceleration(rippled(std::nullopt, false), tau);
    EXPECT_EQ(ripple_acceleration(rippled(RippleLocation::pinion, false), tau), rigid);
    EXPECT_NEAR(rigid[1], per * dT / I1, 1e-12 * per * 250.0 / I1) << tau;
  }
}
