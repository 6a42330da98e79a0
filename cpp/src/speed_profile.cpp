#include "gearcore/speed_profile.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "gearcore/errors.hpp"
#include "gearcore/operating_point.hpp"

namespace gearcore {

namespace {
constexpr double kRpmToRadS = 2.0 * M_PI / 60.0;
}

SpeedProfile::SpeedProfile(std::vector<double> time_s, std::vector<double> rpm) : t_(std::move(time_s)), rpm_(std::move(rpm)) {
  if (t_.size() != rpm_.size())
    throw ConfigError("speed profile: expected as many speeds as times, got " + std::to_string(rpm_.size()) +
                      " speeds for " + std::to_string(t_.size()) + " times");
  if (t_.size() < 2) throw ConfigError("speed profile: expected at least two (time, speed) knots");
  if (t_[0] != 0.0) throw ConfigError("speed profile: expected the first time to be 0 s, got " + format_number(t_[0]));
  for (std::size_t i = 0; i < t_.size(); ++i) {
    if (!std::isfinite(t_[i]) || (i > 0 && !(t_[i] > t_[i - 1])))
      throw ConfigError("speed profile: time[" + std::to_string(i) + "] = " + format_number(t_[i]) +
                        " s; expected finite, strictly increasing times");
    if (!(rpm_[i] > 0.0 && rpm_[i] <= kMaxRpm))
      throw ConfigError("speed profile: rpm[" + std::to_string(i) + "] = " + format_number(rpm_[i]) +
                        "; expected a pinion speed in (0, " + format_number(kMaxRpm) + "] rpm");
  }
  angle_at_knot_.assign(t_.size(), 0.0);
  for (std::size_t i = 1; i < t_.size(); ++i)
    angle_at_knot_[i] = angle_at_knot_[i - 1] + 0.5 * (rpm_[i - 1] + rpm_[i]) * kRpmToRadS * (t_[i] - t_[i - 1]);
}

SpeedProfile SpeedProfile::linear(double rpm_start, double rpm_end, double seconds) {
  if (!(seconds > 0.0 && std::isfinite(seconds)))
    throw ConfigError("seconds: expected a ramp duration > 0 s, got " + format_number(seconds));
  return SpeedProfile({0.0, seconds}, {rpm_start, rpm_end});
}

SpeedProfile::State SpeedProfile::at(double t) const {
  if (t <= t_.front()) {
    const double w = rpm_.front() * kRpmToRadS;
    return {w * (t - t_.front()), w, 0.0};
  }
  if (t >= t_.back()) {
    const double w = rpm_.back() * kRpmToRadS;
    return {angle_at_knot_.back() + w * (t - t_.back()), w, 0.0};
  }
  // the piece [t_i, t_i+1) holding t
  const std::size_t i = static_cast<std::size_t>(std::upper_bound(t_.begin(), t_.end(), t) - t_.begin()) - 1;
  const double w0 = rpm_[i] * kRpmToRadS, w1 = rpm_[i + 1] * kRpmToRadS;
  const double alpha = (w1 - w0) / (t_[i + 1] - t_[i]);
  const double s = t - t_[i];
  return {angle_at_knot_[i] + w0 * s + 0.5 * alpha * s * s, w0 + alpha * s, alpha};
}

double SpeedProfile::min_rpm() const { return *std::min_element(rpm_.begin(), rpm_.end()); }
double SpeedProfile::max_rpm() const { return *std::max_element(rpm_.begin(), rpm_.end()); }

}  // namespace gearcore
