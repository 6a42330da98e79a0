#pragma once

namespace gearcore {

// A steady operating point: pinion speed and pinion (drive) torque.
struct OperatingPoint {
  double rpm = 1000.0;
  double torque_Nm = 5000.0;
};

// An operating point's coordinate a sensitivity is taken with respect to (SimulationOptions).
enum class OperatingParameter { none, rpm, torque };

// The ranges validate() accepts. The upper bounds are far beyond any gear pair (a pinion at a million
// rpm, a hundred million N*m) and keep a mistyped value from reaching CVODE as a numerical failure.
inline constexpr double kMaxRpm = 1e6;
inline constexpr double kMaxTorqueNm = 1e8;

// Throws ConfigError naming the field and its range unless 0 < rpm <= kMaxRpm and
// 0 <= torque_Nm <= kMaxTorqueNm. The core integrates zero load (free flight in the backlash, the
// closed-form checks of the GoogleTest suite); its dynamic factor DMF/SMF is +inf there, which is
// why gearcore.simulate, the public Python entry, refuses zero load.
void validate(const OperatingPoint& op);

}  // namespace gearcore
