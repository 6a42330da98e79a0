// Time-varying mesh stiffness (MODEL.md §3): the series of eq 22 against the rectangular wave it
// stands for, computed independently here, and the trigonometric recurrence it is evaluated with.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "gearcore/gear_geometry.hpp"
#include "gearcore/mesh_stiffness.hpp"
#include "gearcore/model_config.hpp"

namespace {

using gearcore::MeshStiffnessSeries;

constexpr double kPi = 3.14159265358979323846;

// The preset's contact ratio, and two others that put the double-contact share elsewhere.
double preset_eps() { return gearcore::compute_geometry(gearcore::ModelConfig{}).contact_ratio; }

// The rectangular wave written out independently: two pairs (2/eps) on [0, eps - 1) of each mesh
// cycle, one pair (1/eps) on the rest, so that its mean is 1.
double rect(double eps, double theta) {
  double frac = theta / (2.0 * kPi) - std::floor(theta / (2.0 * kPi));
  return frac < eps - 1.0 ? 2.0 / eps : 1.0 / eps;
}

// Fourier coefficients c_r = (1/pi) int_0^2pi k cos(r th), s_r = (1/pi) int k sin(r th) by a
// composite midpoint rule with N points on each of the two plateaus (the quadrature is split at the
// jump so that each piece is smooth and the midpoint rule keeps its O(h^2) accuracy).
void fourier_by_quadrature(double eps, int r, int N, double* c, double* s) {
  const double jump = 2.0 * kPi * (eps - 1.0);
  const double pieces[2][2] = {{0.0, jump}, {jump, 2.0 * kPi}};
  double sc = 0.0, ss = 0.0;
  for (const auto& p : pieces) {
    const double h = (p[1] - p[0]) / N;
    for (int i = 0; i < N; ++i) {
      const double th = p[0] + (i + 0.5) * h;
      const double k = rect(eps, th);
      sc += k * std::cos(r * th) * h;
      ss += k * std::sin(r * th) * h;
    }
  }
  *c = sc / kPi;
  *s = ss / kPi;
}

double wrap_angle(double a) {  // to (-pi, pi]
  a = std::fmod(a, 2.0 * kPi);
  if (a > kPi) a -= 2.0 * kPi;
  if (a <= -kPi) a += 2.0 * kPi;
  return a;
}

TEST(MeshStiffness, PresetContactRatioIsTheSeedsValue) {
  EXPECT_NEAR(preset_eps(), 1.7873, 5e-5);
}

// a_r and phi_r of MODEL.md §3 are the Fourier amplitude and phase of the rectangular wave:
// k - 1 = sum a_r cos(r th - phi_r) = sum (a_r cos phi_r) cos(r th) + (a_r sin phi_r) sin(r th).
TEST(MeshStiffness, AmplitudesAndPhasesAreFourierCoefficientsOfTheRectangularWave) {
  const int N = 20000;  // per plateau
  for (double eps : {preset_eps(), 1.3, 1.95}) {
    const int nh = 30;
    MeshStiffnessSeries series(eps, nh);
    ASSERT_EQ(series.harmonics(), nh);
    double worst_a = 0.0, worst_phi = 0.0;
    for (int r = 1; r <= nh; ++r) {
      double c, s;
      fourier_by_quadrature(eps, r, N, &c, &s);
      const double a = std::hypot(c, s);
      const double phi = std::atan2(s, c);
      // midpoint error <= L h^2 max|f''| / 24 / pi with f'' ~ r^2 (2/eps): about 2e-8 r^2 / eps here
      const double tol_a = 1e-12 + 5e-8 * r * r / eps;
      EXPECT_NEAR(series.amplitude(r), a, tol_a) << "eps " << eps << " r " << r;
      worst_a = std::max(worst_a, std::fabs(series.amplitude(r) - a));
      if (a > 1e-6) {
        const double dphi = std::fabs(wrap_angle(series.phase(r) - phi));
        EXPECT_LT(dphi, tol_a / a) << "eps " << eps << " r " << r;
        worst_phi = std::max(worst_phi, dphi);
      }
    }
    std::printf("eps %.6f: max |a_r - quadrature| = %.3g, max |phi_r - quadrature| = %.3g rad (r <= %d)\n", eps,
                worst_a, worst_phi, nh);
    // and the mean of the wave is exactly the 1 the series starts from
    double mean = 0.0;
    for (int i = 0; i < 2 * N; ++i) mean += rect(eps, (i + 0.5) * kPi / N);
    EXPECT_NEAR(mean / (2 * N), 1.0, 1.0 / N);
  }
}

TEST(MeshStiffness, ClosedFormOfTheFirstHarmonic) {
  // r = 1 by hand: a_1 = 2 |sin(pi (eps-1))| / (pi eps), phi_1 = pi (eps - 1) for 0 < eps - 1 < 1
  const double eps = preset_eps();
  MeshStiffnessSeries series(eps, 1);
  EXPECT_NEAR(series.amplitude(1), 2.0 * std::sin(kPi * (eps - 1.0)) / (kPi * eps), 1e-15);
  EXPECT_NEAR(series.phase(1), kPi * (eps - 1.0), 1e-14);
}

// The fast evaluation (recurrence + cos/sin coefficients) equals the plain sum of a_r cos(r th - phi_r).
TEST(MeshStiffness, SeriesEqualsDirectSumAtSeveralPhases) {
  const double eps = preset_eps();
  for (int nh : {0, 1, 10, 64, 256}) {
    MeshStiffnessSeries series(eps, nh);
    double worst = 0.0;
    for (double th : {0.0, 1e-6, 0.3, 1.0, kPi - 1e-6, 2.0 * kPi * (eps - 1.0) * 0.5, 2.5, kPi, 4.0, 5.9, -1.2, 40.0 + 0.123}) {
      double direct = 1.0;
      for (int r = 1; r <= nh; ++r) direct += series.amplitude(r) * std::cos(r * th - series.phase(r));
      const double k = series.at_angle(th);
      EXPECT_NEAR(k, direct, 1e-12) << "Nh " << nh << " theta " << th;
      worst = std::max(worst, std::fabs(k - direct));
      // evaluate() with a table built by std::cos / std::sin gives the same
      std::vector<double> c(std::max(nh, 1)), s(std::max(nh, 1));
      for (int r = 1; r <= nh; ++r) {
        c[r - 1] = std::cos(r * th);
        s[r - 1] = std::sin(r * th);
      }
      EXPECT_NEAR(series.evaluate(c.data(), s.data(), nh), direct, 1e-12);
    }
    std::printf("Nh %3d: max |at_angle - direct sum| = %.3g\n", nh, worst);
  }
  // Nh = 0: constant stiffness k0
  EXPECT_EQ(MeshStiffnessSeries(eps, 0).at_angle(1.234), 1.0);
}

// With Nh = 256 the partial sum is close to the wave away from the jumps. The tail of the series
// is (1/(pi eps)) [T(th) - T(th - A)], A = 2 pi (eps - 1), T(x) = sum_{r>N} sin(r x)/r, and by Abel
// summation |T(x)| <= 1 / ((N + 1) |sin(x/2)|): that bound is the tolerance, and it is below 3e-3
// at the mid-plateau points checked here.
TEST(MeshStiffness, LargeSeriesApproachesTheRectangularWaveAtMidPlateau) {
  const int nh = 256;
  for (double eps : {preset_eps(), 1.3, 1.6}) {
    MeshStiffnessSeries series(eps, nh);
    const double A = 2.0 * kPi * (eps - 1.0);
    const double mids[] = {0.5 * A, 0.5 * (A + 2.0 * kPi), 0.5 * A + 2.0 * kPi * 3, 0.5 * (A + 2.0 * kPi) - 2.0 * kPi};
    for (double th : mids) {
      const double bound = (1.0 / (std::fabs(std::sin(0.5 * th))) + 1.0 / std::fabs(std::sin(0.5 * (th - A)))) /
                           (kPi * eps * (nh + 1));
      const double err = std::fabs(series.at_angle(th) - rect(eps, th));
      std::printf("eps %.4f theta %+.4f: |k_256 - wave| = %.3g (bound %.3g)\n", eps, th, err, bound);
      EXPECT_LE(err, bound) << "eps " << eps << " theta " << th;
      EXPECT_LT(err, 3e-3);
      // the class's own wave is the same wave
      EXPECT_EQ(MeshStiffnessSeries::rectangular_wave(eps, th), rect(eps, th));
    }
  }
  // rectangular_wave levels and edges for the preset
  const double eps = preset_eps();
  EXPECT_DOUBLE_EQ(MeshStiffnessSeries::rectangular_wave(eps, 0.0), 2.0 / eps);
  EXPECT_DOUBLE_EQ(MeshStiffnessSeries::rectangular_wave(eps, 2.0 * kPi * (eps - 1.0) + 1e-9), 1.0 / eps);
  EXPECT_DOUBLE_EQ(MeshStiffnessSeries::rectangular_wave(eps, -1e-9), 1.0 / eps);
  EXPECT_DOUBLE_EQ(MeshStiffnessSeries::rectangular_wave(eps, 2.0 * kPi * 5 + 0.1), 2.0 / eps);
}

// The Chebyshev recurrence against cos / sin of r a computed in long double, at angles where the
// recurrence is well conditioned (|sin a| >= 0.25; 400 angles over the circle plus a few picked).
TEST(MeshStiffness, HarmonicTableRecurrenceMatchesCosSin) {
  const int n = 256;
  std::vector<double> c(n), s(n);
  double worst = 0.0;
  std::vector<double> angles = {0.3, 1.0, 1.5707963, 2.0, 2.8, 4.0, 5.5, -0.7, 100.0};
  for (int i = 0; i < 400; ++i) {
    const double a = 2.0 * kPi * (i + 0.37) / 400.0;
    if (std::fabs(std::sin(a)) >= 0.25) angles.push_back(a);
  }
  for (double a : angles) {
    ASSERT_GE(std::fabs(std::sin(a)), 0.25);
    gearcore::harmonic_table(std::cos(a), std::sin(a), n, c.data(), s.data());
    for (int r = 1; r <= n; ++r) {
      const long double ra = static_cast<long double>(r) * static_cast<long double>(a);
      const double ec = std::fabs(c[r - 1] - static_cast<double>(std::cos(ra)));
      const double es = std::fabs(s[r - 1] - static_cast<double>(std::sin(ra)));
      EXPECT_LT(ec, 1e-12) << "cos(" << r << " * " << a << ")";
      EXPECT_LT(es, 1e-12) << "sin(" << r << " * " << a << ")";
      worst = std::max({worst, ec, es});
    }
  }
  std::printf("harmonic_table, r <= 256, |sin a| >= 0.25: max error %.3g\n", worst);
  // n = 0 writes nothing; n = 1 is the input itself
  c[0] = 42.0;
  gearcore::harmonic_table(0.5, 0.8, 0, c.data(), s.data());
  EXPECT_EQ(c[0], 42.0);
  gearcore::harmonic_table(0.6, 0.8, 1, c.data(), s.data());
  EXPECT_EQ(c[0], 0.6);
  EXPECT_EQ(s[0], 0.8);
}

// Near a = 0 and a = pi the three-term recurrence (and cos(r a) as a function of cos a itself) is
// ill conditioned: a rounding error of u in cos a grows like r sin(r a) / sin a ~ r^2. The error is
// bounded by 2 u r min(r, 1/|sin a|) (u = 2^-53) and reaches ~3e-12 at r = 256, a = 1e-6, i.e. the
// 1e-12 target holds there only up to r ~ 135. The stiffness it feeds (a_r ~ 1/r) stays exact to
// ~1e-14 (SeriesEqualsDirectSumAtSeveralPhases includes a = 1e-6 and pi - 1e-6).
TEST(MeshStiffness, HarmonicTableRecurrenceErrorBoundNearZeroAndPi) {
  const int n = 256;
  const double u = std::ldexp(1.0, -53);
  std::vector<double> c(n), s(n);
  double worst = 0.0, worst_small_r = 0.0;
  for (double a : {1e-8, 1e-6, 1e-4, 1e-2, 0.1, kPi - 1e-6, kPi - 1e-3, kPi + 1e-5, 2.0 * kPi - 1e-7}) {
    gearcore::harmonic_table(std::cos(a), std::sin(a), n, c.data(), s.data());
    for (int r = 1; r <= n; ++r) {
      const long double ra = static_cast<long double>(r) * static_cast<long double>(a);
      const double e = std::max(std::fabs(c[r - 1] - static_cast<double>(std::cos(ra))),
                                std::fabs(s[r - 1] - static_cast<double>(std::sin(ra))));
      const double bound = 2.0 * u * r * std::min<double>(r, 1.0 / std::fabs(std::sin(a))) + 2.0 * u;
      EXPECT_LE(e, bound) << "r " << r << " a " << a;
      worst = std::max(worst, e);
      if (r <= 128) worst_small_r = std::max(worst_small_r, e);
    }
  }
  std::printf("harmonic_table near a = 0, pi: max error %.3g for r <= 256, %.3g for r <= 128\n", worst, worst_small_r);
  EXPECT_LT(worst_small_r, 1e-12);
  EXPECT_LT(worst, 1e-11);
}

}  // namespace
