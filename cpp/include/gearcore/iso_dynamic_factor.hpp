#pragma once
// ISO 6336 simplified dynamic factor as the seed states it (eqs 29-32).
namespace gearcore {

struct IsoDynamicFactor {
  double kv;             // dynamic factor
  double v_max_m_per_s;  // validity limit of the pitch-line speed (eq 30)
  bool valid;            // v <= v_max and 6 <= C <= 12
};

// Kv at pitch-line velocity v (m/s) for accuracy class C.
IsoDynamicFactor iso_dynamic_factor(double pitch_line_velocity_m_per_s, double accuracy_class);
// Eq 31: C from teeth, module (mm) and single pitch deviation f_pt (um); the class is round(C).
double iso_accuracy_class(int teeth, double module_mm, double single_pitch_deviation_um);
// Eq 32 limits.
bool iso_class_formula_valid(int teeth, double module_mm);

}  // namespace gearcore
