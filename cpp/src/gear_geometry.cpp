#include "gearcore/gear_geometry.hpp"

#include <cmath>

namespace gearcore {

double contact_ratio(int z1, int z2, double module_m, double pressure_angle_rad, double addendum_coefficient) {
  const double r1 = module_m * z1 / 2.0, r2 = module_m * z2 / 2.0;
  const double rb1 = r1 * std::cos(pressure_angle_rad), rb2 = r2 * std::cos(pressure_angle_rad);
  const double ra1 = r1 + addendum_coefficient * module_m, ra2 = r2 + addendum_coefficient * module_m;
  const double path = std::sqrt(ra1 * ra1 - rb1 * rb1) + std::sqrt(ra2 * ra2 - rb2 * rb2) -
                      (r1 + r2) * std::sin(pressure_angle_rad);
  return path / (M_PI * module_m * std::cos(pressure_angle_rad));
}

GearGeometry compute_geometry(const ModelConfig& c) {
  GearGeometry g{};
  const double m = c.gear.module_mm * 1e-3;
  const double alpha = c.gear.pressure_angle_deg * M_PI / 180.0;
  for (int i = 0; i < 2; ++i) {
    g.pitch_radius_m[i] = m * c.gear.teeth[i] / 2.0;
    g.base_radius_m[i] = g.pitch_radius_m[i] * std::cos(alpha);
    g.tip_radius_m[i] = g.pitch_radius_m[i] + c.gear.addendum_coefficient * m;
  }
  g.contact_ratio = contact_ratio(c.gear.teeth[0], c.gear.teeth[1], m, alpha, c.gear.addendum_coefficient);
  const double rb1 = g.base_radius_m[0], rb2 = g.base_radius_m[1];
  g.derived_equivalent_mass_kg = 1.0 / (rb1 * rb1 / c.gear.inertia_kgm2[0] + rb2 * rb2 / c.gear.inertia_kgm2[1]);
  g.equivalent_mass_kg = c.mesh.equivalent_mass_kg ? *c.mesh.equivalent_mass_kg : g.derived_equivalent_mass_kg;
  g.natural_frequency_rad_s = std::sqrt(c.mesh.stiffness_N_per_m / g.equivalent_mass_kg);
  return g;
}

}  // namespace gearcore
