#include "gearcore/mesh_stiffness.hpp"

#include <cmath>

namespace gearcore {

MeshStiffnessSeries::MeshStiffnessSeries(double eps, int harmonics, double transition) {
  for (int r = 1; r <= harmonics; ++r) {
    const double arg = 2.0 * M_PI * r * (eps - 1.0);
    double a = std::sqrt(std::max(0.0, 2.0 - 2.0 * std::cos(arg))) / (M_PI * r * eps);
    if (transition > 0.0) a *= std::sin(M_PI * r * transition) / (M_PI * r * transition);
    double phi = std::atan2(1.0 - std::cos(arg), std::sin(arg));
    if (a < 0.0) {  // sinc < 0 past its first zero: keep a_r >= 0, turn the phase by pi
      a = -a;
      phi += phi > 0.0 ? -M_PI : M_PI;
    }
    amplitude_.push_back(a);
    phase_.push_back(phi);
    // a cos(r th - phi) = a cos(phi) cos(r th) + a sin(phi) sin(r th)
    cos_coef_.push_back(a * std::cos(phi));
    sin_coef_.push_back(a * std::sin(phi));
  }
}

double MeshStiffnessSeries::at_angle(double theta_m) const {
  const int n = harmonics();
  std::vector<double> c(n > 0 ? n : 1), s(n > 0 ? n : 1);
  harmonic_table(std::cos(theta_m), std::sin(theta_m), n, c.data(), s.data());
  return evaluate(c.data(), s.data(), n);
}

double MeshStiffnessSeries::rectangular_wave(double eps, double theta_m) {
  double frac = std::fmod(theta_m / (2.0 * M_PI), 1.0);
  if (frac < 0) frac += 1.0;
  const double pairs = frac < (eps - 1.0) ? 2.0 : 1.0;
  return pairs / eps;  // k0 = eps * k_tp
}

double MeshStiffnessSeries::smoothed_wave(double eps, double d, double theta_m) {
  if (d <= 0.0) return rectangular_wave(eps, theta_m);
  double f = std::fmod(theta_m / (2.0 * M_PI), 1.0);
  if (f < 0) f += 1.0;
  if (f > 1.0 - 0.5 * d) f -= 1.0;  // the ramp about 0 spans [-d/2, d/2]
  double pairs;
  if (f < 0.5 * d) pairs = 1.5 + f / d;                                    // 1 -> 2 about 0
  else if (f < eps - 1.0 - 0.5 * d) pairs = 2.0;
  else if (f < eps - 1.0 + 0.5 * d) pairs = 1.5 - (f - (eps - 1.0)) / d;  // 2 -> 1 about eps - 1
  else pairs = 1.0;
  return pairs / eps;
}

}  // namespace gearcore
