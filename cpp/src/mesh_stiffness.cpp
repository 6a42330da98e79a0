#include "gearcore/mesh_stiffness.hpp"

#include <cmath>

namespace gearcore {

MeshStiffnessSeries::MeshStiffnessSeries(double eps, int harmonics) {
  for (int r = 1; r <= harmonics; ++r) {
    const double arg = 2.0 * M_PI * r * (eps - 1.0);
    const double a = std::sqrt(std::max(0.0, 2.0 - 2.0 * std::cos(arg))) / (M_PI * r * eps);
    const double phi = std::atan2(1.0 - std::cos(arg), std::sin(arg));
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
  return evaluate(c.data(), s.data());
}

double MeshStiffnessSeries::rectangular_wave(double eps, double theta_m) {
  double frac = std::fmod(theta_m / (2.0 * M_PI), 1.0);
  if (frac < 0) frac += 1.0;
  const double pairs = frac < (eps - 1.0) ? 2.0 : 1.0;
  return pairs / eps;  // k0 = eps * k_tp
}

}  // namespace gearcore
