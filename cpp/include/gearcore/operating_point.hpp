#pragma once

namespace gearcore {

// A steady operating point: pinion speed and pinion (drive) torque.
struct OperatingPoint {
  double rpm = 1000.0;
  double torque_Nm = 5000.0;
};

// Throws ConfigError unless rpm > 0 and torque >= 0, both finite.
void validate(const OperatingPoint& op);

}  // namespace gearcore
