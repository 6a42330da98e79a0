#include "gearcore/iso_dynamic_factor.hpp"

#include <cmath>

#include "gearcore/errors.hpp"

namespace gearcore {

IsoDynamicFactor iso_dynamic_factor(double v, double C) {
  if (!std::isfinite(v) || v < 0) throw ConfigError("pitch_line_velocity_m_per_s: expected a finite number >= 0, got " + format_number(v));
  if (!std::isfinite(C) || C < 5.0) throw ConfigError("accuracy_class: expected a finite class > 5, got " + format_number(C));
  const double Bq = 0.25 * std::pow(C - 5.0, 0.667);
  const double A = 50.0 + 56.0 * (1.0 - Bq);
  IsoDynamicFactor r;
  r.kv = std::pow(A / (A + std::sqrt(200.0 * v)), -Bq);
  r.v_max_m_per_s = std::pow(A + (14.0 - C), 2) / 200.0;
  r.valid = v <= r.v_max_m_per_s && C >= 6.0 && C <= 12.0;
  return r;
}

double iso_accuracy_class(int z, double m, double fpt) {
  if (z <= 0) throw ConfigError("teeth: expected an integer > 0, got " + std::to_string(z));
  if (!(m > 0) || !std::isfinite(m)) throw ConfigError("module_mm: expected a finite number > 0, got " + format_number(m));
  if (!(fpt > 0) || !std::isfinite(fpt))
    throw ConfigError("single_pitch_deviation_um: expected a finite number > 0, got " + format_number(fpt));
  return -0.5048 * std::log(z) - 1.144 * std::log(m) + 2.852 * std::log(fpt) + 3.32;
}

bool iso_class_formula_valid(int z, double m) { return z >= 6 && z <= 1200 && m >= 1.25 && m <= 50; }

}  // namespace gearcore
