#pragma once
// Involute spur-gear geometry of MODEL.md §2: radii, contact ratio, equivalent mass; with profile
// shift x1, x2 the operating pressure angle and centre distance of a backlash-free pair.
#include "gearcore/model_config.hpp"

namespace gearcore {

struct GearGeometry {
  double pitch_radius_m[2];       // reference pitch radii m z / 2
  double base_radius_m[2];
  double tip_radius_m[2];         // r + m (h_a* + x)
  double operating_pressure_angle_rad;  // alpha_w; = alpha without shift
  double operating_centre_distance_m;   // a_w = a cos(alpha) / cos(alpha_w)
  double contact_ratio;           // transverse contact ratio (ICR)
  double equivalent_mass_kg;      // the quoted one if given, else derived
  double derived_equivalent_mass_kg;  // 1 / (Rb1^2/I1 + Rb2^2/I2)
  double natural_frequency_rad_s;     // sqrt(k0/me)
};

GearGeometry compute_geometry(const ModelConfig& config);

// inv(a) = tan(a) - a and its inverse on (0, pi/2); the inverse throws ConfigError for inv <= 0.
double involute(double angle_rad);
double inverse_involute(double inv);

// Operating pressure angle of a backlash-free pair: inv(alpha_w) = inv(alpha) + 2 tan(alpha) (x1+x2)/(z1+z2).
double operating_pressure_angle(int z1, int z2, double pressure_angle_rad, double x1, double x2);

// Transverse contact ratio of an involute pair with addendum (h_a* + x_i) m on gear i, meshing at the
// operating pressure angle and centre distance that the profile shifts give:
// eps = [sqrt(ra1^2 - rb1^2) + sqrt(ra2^2 - rb2^2) - a_w sin(alpha_w)] / (pi m cos(alpha)).
double contact_ratio(int z1, int z2, double module_m, double pressure_angle_rad, double addendum_coefficient,
                     double x1 = 0.0, double x2 = 0.0);

}  // namespace gearcore
