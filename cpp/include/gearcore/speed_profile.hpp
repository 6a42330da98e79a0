#pragma once
// A prescribed pinion speed against time: piecewise linear through (time, speed) knots, constant
// before the first knot and after the last. The pinion angle is its exact integral (a quadratic
// on each piece), zero at the first knot: there the pinion passes its once-per-revolution marker.
#include <vector>

namespace gearcore {

class SpeedProfile {
 public:
  // Knots t_0 < t_1 < ... (s, at least two, t_0 = 0) and speeds > 0 (rpm); ConfigError otherwise.
  SpeedProfile(std::vector<double> time_s, std::vector<double> rpm);
  // From rpm_start to rpm_end in `seconds`, at constant acceleration.
  static SpeedProfile linear(double rpm_start, double rpm_end, double seconds);

  struct State {
    double angle_rad;      // pinion angle from the marker at t = 0
    double omega_rad_s;    // pinion speed
    double alpha_rad_s2;   // pinion acceleration (right-hand limit at a knot)
  };
  State at(double t_s) const;

  const std::vector<double>& knot_times_s() const { return t_; }
  const std::vector<double>& knot_rpm() const { return rpm_; }
  double duration_s() const { return t_.back(); }
  double min_rpm() const;
  double max_rpm() const;
  double start_rpm() const { return rpm_.front(); }

 private:
  std::vector<double> t_, rpm_;
  std::vector<double> angle_at_knot_;  // rad
};

}  // namespace gearcore
