#include "gearcore/gear_geometry.hpp"

#include <cmath>

#include "gearcore/errors.hpp"

namespace gearcore {

double involute(double a) { return std::tan(a) - a; }

double inverse_involute(double inv) {
  if (!(inv > 0.0) || !std::isfinite(inv))
    throw ConfigError("inverse involute: expected inv(alpha_w) > 0, got " + format_number(inv) +
                      " (gear.profile_shift: x1 + x2 too negative for a pressure angle > 0)");
  // Newton on tan(a) - a - inv (convex, increasing): from above it converges monotonically.
  double a = std::min(std::cbrt(3.0 * inv), 1.5);
  while (involute(a) < inv) a = 0.5 * (a + M_PI / 2.0);
  for (int i = 0; i < 100; ++i) {
    const double t = std::tan(a);
    const double step = (t - a - inv) / (t * t);
    a -= step;
    if (std::fabs(step) <= 1e-16 * a) break;
  }
  return a;
}

double operating_pressure_angle(int z1, int z2, double alpha, double x1, double x2) {
  // Without a net shift alpha_w = alpha exactly (no round trip through the involute).
  if (x1 + x2 == 0.0) return alpha;
  return inverse_involute(involute(alpha) + 2.0 * std::tan(alpha) * (x1 + x2) / (z1 + z2));
}

namespace {

// The operating centre distance; the reference one (r1 + r2, bit-for-bit as before) without net shift.
double centre_distance(int z1, int z2, double m, double alpha, double alpha_w) {
  const double a = m * z1 / 2.0 + m * z2 / 2.0;
  return alpha_w == alpha ? a : a * std::cos(alpha) / std::cos(alpha_w);
}

}  // namespace

double contact_ratio(int z1, int z2, double module_m, double pressure_angle_rad, double addendum_coefficient,
                     double x1, double x2) {
  const double r1 = module_m * z1 / 2.0, r2 = module_m * z2 / 2.0;
  const double rb1 = r1 * std::cos(pressure_angle_rad), rb2 = r2 * std::cos(pressure_angle_rad);
  const double ra1 = r1 + (addendum_coefficient + x1) * module_m, ra2 = r2 + (addendum_coefficient + x2) * module_m;
  const double alpha_w = operating_pressure_angle(z1, z2, pressure_angle_rad, x1, x2);
  const double aw = centre_distance(z1, z2, module_m, pressure_angle_rad, alpha_w);
  const double path = std::sqrt(ra1 * ra1 - rb1 * rb1) + std::sqrt(ra2 * ra2 - rb2 * rb2) - aw * std::sin(alpha_w);
  return path / (M_PI * module_m * std::cos(pressure_angle_rad));
}

GearGeometry compute_geometry(const ModelConfig& c) {
  GearGeometry g{};
  const double m = c.gear.module_mm * 1e-3;
  const double alpha = c.gear.pressure_angle_deg * M_PI / 180.0;
  const auto& x = c.gear.profile_shift;
  for (int i = 0; i < 2; ++i) {
    g.pitch_radius_m[i] = m * c.gear.teeth[i] / 2.0;
    g.base_radius_m[i] = g.pitch_radius_m[i] * std::cos(alpha);
    g.tip_radius_m[i] = g.pitch_radius_m[i] + (c.gear.addendum_coefficient + x[i]) * m;
  }
  g.operating_pressure_angle_rad = operating_pressure_angle(c.gear.teeth[0], c.gear.teeth[1], alpha, x[0], x[1]);
  g.operating_centre_distance_m =
      centre_distance(c.gear.teeth[0], c.gear.teeth[1], m, alpha, g.operating_pressure_angle_rad);
  g.contact_ratio = contact_ratio(c.gear.teeth[0], c.gear.teeth[1], m, alpha, c.gear.addendum_coefficient, x[0], x[1]);
  const double rb1 = g.base_radius_m[0], rb2 = g.base_radius_m[1];
  g.derived_equivalent_mass_kg = 1.0 / (rb1 * rb1 / c.gear.inertia_kgm2[0] + rb2 * rb2 / c.gear.inertia_kgm2[1]);
  g.equivalent_mass_kg = c.mesh.equivalent_mass_kg ? *c.mesh.equivalent_mass_kg : g.derived_equivalent_mass_kg;
  g.natural_frequency_rad_s = std::sqrt(c.mesh.stiffness_N_per_m / g.equivalent_mass_kg);
  return g;
}

}  // namespace gearcore
