#pragma once
// Time-varying mesh stiffness of eq 22: the Fourier series of a rectangular wave between one
// and two tooth pairs in contact, k/k0 = 1 + sum_r a_r cos(r theta_m - phi_r), theta_m = 2 pi fm t.
// Double contact occupies 0 <= theta_m mod 2pi < 2 pi (eps - 1) of each mesh cycle.
// With a transition width d (mesh periods) each step becomes a linear ramp of width d centred on it:
// the rectangle convolved with a box of width d, so a_r is multiplied by sinc(pi r d) and phi_r stays.
#include <algorithm>
#include <cmath>
#include <vector>

namespace gearcore {

class MeshStiffnessSeries {
 public:
  MeshStiffnessSeries() = default;
  MeshStiffnessSeries(double contact_ratio, int harmonics, double transition_mesh_periods = 0.0);

  int harmonics() const { return static_cast<int>(amplitude_.size()); }
  double amplitude(int r) const { return amplitude_[r - 1]; }  // a_r, r = 1..Nh
  double phase(int r) const { return phase_[r - 1]; }          // phi_r

  // k/k0 given cos/sin of the mesh angle's multiples: cos_r[r-1] = cos(r theta_m), likewise sin, for
  // r = 1..available (harmonics beyond `available` are left out; pass at least harmonics()).
  double evaluate(const double* cos_r, const double* sin_r, int available) const {
    const std::size_t n = std::min(cos_coef_.size(), static_cast<std::size_t>(std::max(available, 0)));
    double k = 1.0;
    for (std::size_t i = 0; i < n; ++i) k += cos_coef_[i] * cos_r[i] + sin_coef_[i] * sin_r[i];
    return k;
  }
  // k/k0 at a mesh angle (convenience, slow path: uses the trig recurrence internally).
  double at_angle(double theta_m) const;

  // The ideal rectangular wave the series approximates (relative to k0), for tests and plots.
  static double rectangular_wave(double contact_ratio, double theta_m);
  // The trapezoid: ramps of width d mesh periods centred on theta_m / 2pi = 0 and eps - 1 (d <=
  // min(eps - 1, 2 - eps)); d = 0 is the rectangular wave.
  static double smoothed_wave(double contact_ratio, double transition_mesh_periods, double theta_m);

 private:
  std::vector<double> amplitude_, phase_, cos_coef_, sin_coef_;
};

// sin and cos of one angle in one libm call where glibc has it (the same bits as std::sin and
// std::cos; GCC merges the two itself only on some paths).
inline void sin_cos(double a, double& s, double& c) {
#if defined(__GLIBC__)
  ::sincos(a, &s, &c);
#else
  s = std::sin(a);
  c = std::cos(a);
#endif
}

// Fills c[r-1] = cos(r a), s[r-1] = sin(r a) for r = 1..n with the Chebyshev recurrence: one sincos
// call for any number of harmonics.
inline void harmonic_table(double cos_a, double sin_a, int n, double* c, double* s) {
  if (n <= 0) return;
  c[0] = cos_a;
  s[0] = sin_a;
  const double two_c = 2.0 * cos_a;
  double cm1 = 1.0, sm1 = 0.0;
  for (int r = 1; r < n; ++r) {
    c[r] = two_c * c[r - 1] - cm1;
    s[r] = two_c * s[r - 1] - sm1;
    cm1 = c[r - 1];
    sm1 = s[r - 1];
  }
}

}  // namespace gearcore
