// The numbers of the seed paper that any implementation must reproduce (docs/model.md §3, §9, §10).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "gearcore/errors.hpp"
#include "gearcore/gear_geometry.hpp"
#include "gearcore/gear_pair_model.hpp"
#include "gearcore/iso_dynamic_factor.hpp"
#include "gearcore/model_config.hpp"

namespace {

using namespace gearcore;

constexpr double kPi = 3.14159265358979323846;

TEST(SeedChecks, BaseRadiusAndContactRatio) {
  const GearGeometry g = compute_geometry(ModelConfig{});
  // Rb = m z cos(alpha) / 2
  EXPECT_NEAR(g.base_radius_m[0], 4e-3 * 61 * std::cos(20.0 * kPi / 180.0) / 2.0, 1e-15);
  EXPECT_NEAR(g.base_radius_m[0], 0.114642, 5e-7);
  EXPECT_NEAR(g.pitch_radius_m[0], 0.122, 1e-15);
  EXPECT_NEAR(g.tip_radius_m[1], 0.126, 1e-15);
  EXPECT_NEAR(g.contact_ratio, 1.7873, 5e-5);
  std::printf("contact ratio %.6f\n", g.contact_ratio);
}

TEST(SeedChecks, EquivalentMassFromTable2) {
  const GearGeometry g = compute_geometry(ModelConfig{});
  std::printf("derived me %.6f kg (Table 2: 4.1130), quoted 4.1167\n", g.derived_equivalent_mass_kg);
  EXPECT_NEAR(g.derived_equivalent_mass_kg, 4.1130, 5e-5);
  EXPECT_EQ(g.equivalent_mass_kg, 4.1167);  // the preset uses the quoted one
  ModelConfig derived;
  derived.mesh.equivalent_mass_kg.reset();
  EXPECT_EQ(compute_geometry(derived).equivalent_mass_kg, g.derived_equivalent_mass_kg);
}

TEST(SeedChecks, NaturalFrequencyWithQuotedMassAndStiffness) {
  const GearGeometry g = compute_geometry(ModelConfig{});
  const double fn = g.natural_frequency_rad_s / (2.0 * kPi);
  std::printf("fn %.4f Hz (paper 2473.8), wn %.1f rad/s\n", fn, g.natural_frequency_rad_s);
  EXPECT_NEAR(fn, 2473.8, 0.05);
  EXPECT_NEAR(g.natural_frequency_rad_s, 15543.0, 0.5);
  GearPairModel m(ModelConfig{}, OperatingPoint{1000.0, 5000.0});
  EXPECT_EQ(m.natural_frequency_rad_s(), g.natural_frequency_rad_s);
}

// N = fm / fn with fm = z1 rpm / 60: the resonance region 0.85 < N <= 1.15 is 2068.2 ... 2798.2 rpm.
TEST(SeedChecks, SpeedRegionBounds) {
  const GearGeometry g = compute_geometry(ModelConfig{});
  const double fn = g.natural_frequency_rad_s / (2.0 * kPi);
  const double lo = 0.85 * fn * 60.0 / 61.0, hi = 1.15 * fn * 60.0 / 61.0;
  std::printf("region bounds %.4f and %.4f rpm (paper 2068.2, 2798.2)\n", lo, hi);
  EXPECT_NEAR(lo, 2068.2, 0.05);
  EXPECT_NEAR(hi, 2798.2, 0.05);
  // the model's mesh frequency at those speeds gives N = 0.85 and 1.15
  for (auto [rpm, N] : {std::pair{2068.2, 0.85}, std::pair{2798.2, 1.15}}) {
    GearPairModel m(ModelConfig{}, OperatingPoint{rpm, 5000.0});
    EXPECT_NEAR(m.mesh_frequency_hz(), 61.0 * rpm / 60.0, 1e-9);
    EXPECT_NEAR(m.mesh_frequency_hz() / fn, N, 3e-5);
    EXPECT_NEAR(m.shaft_frequency_hz(), rpm / 60.0, 1e-12);
  }
}

// F0 = T1 / (Rb1 k0 B): 0.119539 at 5000 N*m (the paper writes 0.11953).
TEST(SeedChecks, DimensionlessStaticLoad) {
  GearPairModel m(ModelConfig{}, OperatingPoint{600.0, 5000.0});
  const double rb1 = 4e-3 * 61 * std::cos(20.0 * kPi / 180.0) / 2.0;
  const double by_hand = 5000.0 / rb1 / (9.9455e8 * 0.7337e-3 / 2.0);
  std::printf("F0 %.7f (paper 0.11953)\n", m.static_load());
  EXPECT_NEAR(m.static_load(), by_hand, 1e-15);
  EXPECT_NEAR(m.static_load(), 0.11953, 1e-5);
  EXPECT_NEAR(m.static_mesh_force_N(), 5000.0 / rb1, 1e-9);
  EXPECT_NEAR(m.force_scale_N(), 9.9455e8 * 0.7337e-3 / 2.0, 1e-6);
  EXPECT_NEAR(GearPairModel(ModelConfig{}, OperatingPoint{600.0, 500.0}).static_load(), 0.1 * by_hand, 1e-15);
}

// Eq 31: C = -0.5048 ln z - 1.144 ln m + 2.852 ln f_pt + 3.32 = 7.886 for z = 61, m = 4, f_pt = 17.9.
TEST(SeedChecks, IsoAccuracyClass) {
  const double C = iso_accuracy_class(61, 4.0, 17.9);
  std::printf("ISO accuracy class C = %.5f (paper 7.886)\n", C);
  EXPECT_NEAR(C, 7.886, 5e-4);
  EXPECT_EQ(std::lround(C), 8);
  EXPECT_NEAR(C, -0.5048 * std::log(61.0) - 1.144 * std::log(4.0) + 2.852 * std::log(17.9) + 3.32, 1e-14);
  EXPECT_TRUE(iso_class_formula_valid(61, 4.0));
  EXPECT_FALSE(iso_class_formula_valid(5, 4.0));
  EXPECT_FALSE(iso_class_formula_valid(1201, 4.0));
  EXPECT_FALSE(iso_class_formula_valid(61, 1.0));
  EXPECT_FALSE(iso_class_formula_valid(61, 51.0));
  EXPECT_THROW(iso_accuracy_class(0, 4.0, 17.9), ConfigError);
  EXPECT_THROW(iso_accuracy_class(61, -4.0, 17.9), ConfigError);
  EXPECT_THROW(iso_accuracy_class(61, 4.0, 0.0), ConfigError);
}

// Eqs 29-30 at a few points, against the formula evaluated here and against numbers computed
// separately (Python, double precision) and pasted in.
TEST(SeedChecks, IsoDynamicFactor) {
  struct P {
    double C, v, kv, vmax;
  };
  const P pts[] = {
      {6.0, 1.0, 1.0363942589154214, 50.0},
      {6.0, 50.0, 1.2019277170567415, 50.0},
      {8.0, 10.0, 1.2694041870230297, 34.335659900643684},
      {7.886, 25.0, 1.388649809601349, 35.049619436397556},
      {10.0, 10.0, 1.466291131869896, 23.833839912527573},
      {12.0, 1.0, 1.234143965889314, 16.095140496081495},
      {12.0, 50.0, 2.589068617366309, 16.095140496081495},
  };
  for (const auto& p : pts) {
    const double Bq = 0.25 * std::pow(p.C - 5.0, 0.667);
    const double A = 50.0 + 56.0 * (1.0 - Bq);
    const double kv = std::pow(A / (A + std::sqrt(200.0 * p.v)), -Bq);
    const double vmax = (A + (14.0 - p.C)) * (A + (14.0 - p.C)) / 200.0;
    const IsoDynamicFactor r = iso_dynamic_factor(p.v, p.C);
    EXPECT_NEAR(r.kv, kv, 1e-14) << "C " << p.C << " v " << p.v;
    EXPECT_NEAR(r.kv, p.kv, 1e-12) << "C " << p.C << " v " << p.v;
    EXPECT_NEAR(r.v_max_m_per_s, vmax, 1e-12);
    EXPECT_NEAR(r.v_max_m_per_s, p.vmax, 1e-11);
    EXPECT_EQ(r.valid, p.v <= p.vmax) << "C " << p.C << " v " << p.v;
  }
  // Fig. 4: Kv = 1 at rest, rising with speed and with the class number
  EXPECT_DOUBLE_EQ(iso_dynamic_factor(0.0, 8.0).kv, 1.0);
  for (double v = 1.0; v <= 50.0; v += 7.0) {
    EXPECT_GT(iso_dynamic_factor(v + 1.0, 8.0).kv, iso_dynamic_factor(v, 8.0).kv);
    EXPECT_GT(iso_dynamic_factor(v, 9.0).kv, iso_dynamic_factor(v, 8.0).kv);
  }
  EXPECT_FALSE(iso_dynamic_factor(1.0, 5.5).valid);   // C < 6
  EXPECT_FALSE(iso_dynamic_factor(1.0, 12.5).valid);  // C > 12
  EXPECT_THROW(iso_dynamic_factor(-1.0, 8.0), ConfigError);
  EXPECT_THROW(iso_dynamic_factor(1.0, 4.0), ConfigError);
  // the seed's gear at 3000 rpm: pitch-line velocity pi d n / 60 = 38.3 m/s, beyond v_max of class 7.886
  const double v3000 = kPi * 0.244 * 3000.0 / 60.0;
  EXPECT_NEAR(v3000, 38.33, 0.01);
  EXPECT_FALSE(iso_dynamic_factor(v3000, 7.886).valid);
  EXPECT_TRUE(iso_dynamic_factor(kPi * 0.244 * 2000.0 / 60.0, 7.886).valid);
}

}  // namespace
