#pragma once
// Involute spur-gear geometry of MODEL.md §2: radii, contact ratio, equivalent mass.
#include "gearcore/model_config.hpp"

namespace gearcore {

struct GearGeometry {
  double pitch_radius_m[2];
  double base_radius_m[2];
  double tip_radius_m[2];
  double contact_ratio;           // transverse contact ratio (ICR)
  double equivalent_mass_kg;      // the quoted one if given, else derived
  double derived_equivalent_mass_kg;  // 1 / (Rb1^2/I1 + Rb2^2/I2)
  double natural_frequency_rad_s;     // sqrt(k0/me)
};

GearGeometry compute_geometry(const ModelConfig& config);

// Transverse contact ratio of a standard involute pair with addendum h_a* m on both gears.
double contact_ratio(int z1, int z2, double module_m, double pressure_angle_rad, double addendum_coefficient);

}  // namespace gearcore
