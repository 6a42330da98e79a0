#include "gearcore/operating_point.hpp"

#include <string>

#include "gearcore/errors.hpp"

namespace gearcore {

void validate(const OperatingPoint& op) {
  // the negated comparisons also reject NaN
  if (!(op.rpm > 0.0 && op.rpm <= kMaxRpm))
    throw ConfigError("rpm: expected a pinion speed in (0, " + format_number(kMaxRpm) + "] rpm, got " +
                      format_number(op.rpm));
  if (!(op.torque_Nm >= 0.0 && op.torque_Nm <= kMaxTorqueNm))
    throw ConfigError("torque: expected a pinion torque in [0, " + format_number(kMaxTorqueNm) + "] N*m, got " +
                      format_number(op.torque_Nm));
}

}  // namespace gearcore
