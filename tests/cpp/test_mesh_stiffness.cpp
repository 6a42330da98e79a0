// Time-varying mesh stiffness (docs/model.md §4): the series of eq 22 against the rectangular wave it
// stands for, computed independently here, and the trigonometric recurrence it is evaluated with;
// the smoothed (trapezoidal) wave; the geometry with profile shift; the tooth-fault windows.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "gearcore/errors.hpp"
#include "gearcore/gear_geometry.hpp"
#include "gearcore/gear_pair_model.hpp"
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

// a_r and phi_r of docs/model.md §4 are the Fourier amplitude and phase of the rectangular wave:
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

namespace {

// ---------------------------------------------------------------------------------------------
// The smoothed wave: ramps of width d centred on each change of the number of pairs.

// The trapezoid written out independently, as pairs(f) / eps with f the mesh-cycle fraction.
double trapezoid(double eps, double d, double theta) {
  const double f = theta / (2.0 * kPi) - std::floor(theta / (2.0 * kPi));
  const double A = eps - 1.0;
  // distance to the rising edge (at 0 == 1) and to the falling edge (at A), both as signed offsets
  double up = f > 0.5 + 0.5 * A ? f - 1.0 : f;  // nearest image of the rising edge
  double pairs;
  if (std::fabs(up) < 0.5 * d) pairs = 1.0 + (up + 0.5 * d) / d;
  else if (std::fabs(f - A) < 0.5 * d) pairs = 2.0 - (f - A + 0.5 * d) / d;
  else pairs = (f > 0.0 && f < A) ? 2.0 : 1.0;
  return pairs / eps;
}

// Fourier coefficients of the trapezoid by Simpson's rule on each of its 4 linear pieces (the pieces
// are smooth, so the error is that of Simpson on k cos(2 pi r f), ~ h^4 r^4).
void trapezoid_fourier(double eps, double d, int r, double* c, double* s) {
  const double A = eps - 1.0;
  const double knots[] = {-0.5 * d, 0.5 * d, A - 0.5 * d, A + 0.5 * d, 1.0 - 0.5 * d};
  const int N = 20000;  // even, per piece
  double sc = 0.0, ss = 0.0;
  for (int p = 0; p < 4; ++p) {
    const double a = knots[p], b = knots[p + 1], h = (b - a) / N;
    for (int i = 0; i <= N; ++i) {
      const double f = a + i * h, th = 2.0 * kPi * f;
      // the piece's own linear form (no wrap-around ambiguity at the knots)
      double pairs;
      if (p == 0) pairs = 1.0 + (f + 0.5 * d) / d;
      else if (p == 1) pairs = 2.0;
      else if (p == 2) pairs = 2.0 - (f - A + 0.5 * d) / d;
      else pairs = 1.0;
      const double w = (i == 0 || i == N) ? 1.0 : (i % 2 ? 4.0 : 2.0);
      sc += w * h / 3.0 * pairs / eps * std::cos(r * th);
      ss += w * h / 3.0 * pairs / eps * std::sin(r * th);
    }
  }
  *c = 2.0 * sc;  // (1/pi) int_0^2pi k cos(r th) dth = 2 int_0^1 k cos(2 pi r f) df
  *s = 2.0 * ss;
}

}  // namespace

// The closed form a_r(d) = a_r(0) sin(pi r d) / (pi r d), phi_r unchanged (mod pi where the sinc is
// negative) against numerical integration of the trapezoid itself.
TEST(SmoothedStiffnessWave, CoefficientsAreTheTrapezoidsFourierCoefficients) {
  for (double eps : {preset_eps(), 1.3}) {
    const double dmax = gearcore::max_transition_mesh_periods(eps);
    for (double d : {0.01, 0.1, dmax}) {
      const int nh = 30;
      MeshStiffnessSeries series(eps, nh, d);
      double worst = 0.0;
      for (int r = 1; r <= nh; ++r) {
        double c, s;
        trapezoid_fourier(eps, d, r, &c, &s);
        const double cs = series.amplitude(r) * std::cos(series.phase(r));
        const double sn = series.amplitude(r) * std::sin(series.phase(r));
        // Simpson: |error| <= L h^4 max|f''''| / 180, f'''' ~ (2 pi r)^4 2/eps: ~2e-17 r^4 at h = 1/25600
        const double tol = 1e-13 + 5e-17 * std::pow(r, 4);
        EXPECT_NEAR(cs, c, tol) << "eps " << eps << " d " << d << " r " << r;
        EXPECT_NEAR(sn, s, tol) << "eps " << eps << " d " << d << " r " << r;
        EXPECT_GE(series.amplitude(r), 0.0);
        worst = std::max({worst, std::fabs(cs - c), std::fabs(sn - s)});
      }
      std::printf("eps %.4f d %.4f: max |coefficient - Simpson| = %.3g (r <= %d)\n", eps, d, worst, nh);
    }
  }
}

// d -> 0 is the rectangular wave: d = 0 gives its coefficients bit for bit, a tiny d to O(d^2).
TEST(SmoothedStiffnessWave, ZeroTransitionIsTheRectangularWave) {
  const double eps = preset_eps();
  MeshStiffnessSeries rect_series(eps, 20), zero(eps, 20, 0.0), tiny(eps, 20, 1e-6);
  for (int r = 1; r <= 20; ++r) {
    EXPECT_EQ(zero.amplitude(r), rect_series.amplitude(r));
    EXPECT_EQ(zero.phase(r), rect_series.phase(r));
    // sinc(x) = 1 - x^2/6 + ...: relative change (pi r d)^2 / 6
    const double x = kPi * r * 1e-6;
    EXPECT_NEAR(tiny.amplitude(r) / rect_series.amplitude(r), 1.0 - x * x / 6.0, 1e-15);
    EXPECT_EQ(tiny.phase(r), rect_series.phase(r));
  }
  for (double th : {0.1, 1.0, 3.0, 5.5})
    EXPECT_EQ(MeshStiffnessSeries::smoothed_wave(eps, 0.0, th), MeshStiffnessSeries::rectangular_wave(eps, th));
}

// The trapezoid is continuous with a_r ~ 1/r^2, so the series converges to it everywhere:
// |tail| <= sum_{r>N} 2 / (pi r eps) / (pi r d) < 2 / (pi^2 eps d N).
TEST(SmoothedStiffnessWave, SeriesConvergesUniformlyToTheTrapezoid) {
  const int nh = 256;
  for (double eps : {preset_eps(), 1.4}) {
    const double d = 0.5 * gearcore::max_transition_mesh_periods(eps);
    MeshStiffnessSeries series(eps, nh, d);
    const double bound = 2.0 / (kPi * kPi * eps * d * nh);
    double worst = 0.0;
    for (int i = 0; i < 997; ++i) {
      const double th = 2.0 * kPi * 3.0 * i / 997.0 - 1.0;
      EXPECT_NEAR(MeshStiffnessSeries::smoothed_wave(eps, d, th), trapezoid(eps, d, th), 1e-14) << th;
      worst = std::max(worst, std::fabs(series.at_angle(th) - trapezoid(eps, d, th)));
    }
    std::printf("eps %.4f d %.4f: max |k_256 - trapezoid| = %.3g (bound %.3g)\n", eps, d, worst, bound);
    EXPECT_LE(worst, bound);
  }
}

// The model uses the smoothed series when mesh.stiffness_wave = "smoothed".
TEST(SmoothedStiffnessWave, ModelStiffnessIsTheSmoothedSeries) {
  gearcore::ModelConfig c;
  c.mesh.stiffness_wave = gearcore::StiffnessWave::smoothed;
  c.mesh.transition_mesh_periods = 0.15;
  const gearcore::GearPairModel model(c, {1500.0, 5000.0});
  const MeshStiffnessSeries series(preset_eps(), c.mesh.stiffness_harmonics, 0.15);
  const double wn = model.natural_frequency_rad_s(), fm = model.mesh_frequency_hz();
  for (double t : {0.0, 1.1e-4, 7.3e-4, 2.9e-3}) {
    const double k = model.excitation(t * wn).stiffness;
    EXPECT_NEAR(k, series.at_angle(2.0 * kPi * fm * t), 1e-12) << t;
  }
  // and not the rectangular one (the smoothing is visible at the first harmonic)
  EXPECT_LT(series.amplitude(1), MeshStiffnessSeries(preset_eps(), 10).amplitude(1) * (1.0 - 1e-3));
}

// ---------------------------------------------------------------------------------------------
// Profile shift.

namespace {

double involute_angle(double a) { return std::tan(a) - a; }

// Operating pressure angle by bisection (independent of the Newton iteration in the library).
double alpha_w_by_bisection(int z1, int z2, double alpha, double x1, double x2) {
  const double target = involute_angle(alpha) + 2.0 * std::tan(alpha) * (x1 + x2) / (z1 + z2);
  double lo = 1e-9, hi = kPi / 2.0 - 1e-9;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (involute_angle(mid) < target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// Contact ratio by construction: centres O1 = (0, 0) and O2 = (a_w, 0), the line of action through
// the pitch point at alpha_w to the common tangent; where it cuts the two tip circles (quadratics
// in the arc length s along it) bounds the path of contact; divided by the base pitch 2 pi rb1 / z1.
double contact_ratio_by_construction(int z1, int z2, double m, double alpha, double ha, double x1, double x2) {
  const double aw_angle = alpha_w_by_bisection(z1, z2, alpha, x1, x2);
  const double a_w = 0.5 * m * (z1 + z2) * std::cos(alpha) / std::cos(aw_angle);
  const double px = a_w * z1 / (z1 + z2);  // pitch point (px, 0)
  const double dx = std::sin(aw_angle);  // d = (sin aw, cos aw); P0 - O has no y part, so only dx enters
  auto cut = [&](double ox, double ra, double sign) {  // root of |P0 + s d - O|^2 = ra^2
    const double qx = px - ox;
    const double b = qx * dx, cc = qx * qx - ra * ra;
    return -b + sign * std::sqrt(b * b - cc);
  };
  const double ra1 = 0.5 * m * z1 + m * (ha + x1), ra2 = 0.5 * m * z2 + m * (ha + x2);
  const double s1 = cut(0.0, ra1, +1.0), s2 = cut(a_w, ra2, -1.0);
  const double base_pitch = 2.0 * kPi * (0.5 * m * z1 * std::cos(alpha)) / z1;
  return (s1 - s2) / base_pitch;
}

gearcore::ModelConfig pair(int z1, int z2, double m_mm, double x1, double x2) {
  gearcore::ModelConfig c;
  c.gear.teeth = {z1, z2};
  c.gear.module_mm = m_mm;
  c.gear.profile_shift = {x1, x2};
  return c;
}

}  // namespace

// [0, 0] is today's geometry bit for bit: eps = 1.7873 of the seed.
TEST(ProfileShift, ZeroShiftIsTodaysGeometry) {
  const gearcore::GearGeometry g = gearcore::compute_geometry(gearcore::ModelConfig{});
  const double m = 4e-3, alpha = 20.0 * kPi / 180.0, r = m * 61 / 2.0, rb = r * std::cos(alpha), ra = r + m;
  const double before = (std::sqrt(ra * ra - rb * rb) + std::sqrt(ra * ra - rb * rb) - (r + r) * std::sin(alpha)) /
                        (kPi * m * std::cos(alpha));
  EXPECT_EQ(g.contact_ratio, before);
  EXPECT_NEAR(g.contact_ratio, 1.78728071479, 1e-10);  // 1.7873 of the seed
  EXPECT_EQ(g.operating_pressure_angle_rad, alpha);
  EXPECT_EQ(g.operating_centre_distance_m, r + r);
  EXPECT_EQ(g.tip_radius_m[0], ra);
}

// The textbook example of KHK's Gear Technical Reference (profile-shifted spur pair, Table 4.6):
// z 12/24, m 3, alpha 20 deg, x 0.6/0.36 -> inv(alpha_w) = 0.034316, alpha_w = 26.0886 deg,
// a_w = 56.4999 mm, tip diameters 45.6 mm and 80.16 mm (without the tip shortening of the book's
// table, which the model does not make).
TEST(ProfileShift, TextbookOperatingPressureAngleAndCentreDistance) {
  const gearcore::GearGeometry g = gearcore::compute_geometry(pair(12, 24, 3.0, 0.6, 0.36));
  EXPECT_NEAR(gearcore::involute(g.operating_pressure_angle_rad), 0.034316, 5e-7);
  EXPECT_NEAR(g.operating_pressure_angle_rad * 180.0 / kPi, 26.0886, 5e-5);
  EXPECT_NEAR(g.operating_centre_distance_m * 1e3, 56.4999, 5e-5);
  EXPECT_NEAR(2e3 * g.tip_radius_m[0], 36.0 + 2 * 3.0 * 1.6, 1e-12);
  EXPECT_NEAR(2e3 * g.tip_radius_m[1], 72.0 + 2 * 3.0 * 1.36, 1e-12);
  EXPECT_NEAR(g.operating_pressure_angle_rad, alpha_w_by_bisection(12, 24, 20.0 * kPi / 180.0, 0.6, 0.36), 1e-14);
  // the inverse involute round-trips across the range
  for (double a : {0.05, 0.2, 0.5, 1.0, 1.4}) EXPECT_NEAR(gearcore::inverse_involute(gearcore::involute(a)), a, 1e-14);
  EXPECT_THROW(gearcore::inverse_involute(0.0), gearcore::ConfigError);
}

// eps by the involute formula with alpha_w and a_w against the construction above, for the record's
// pair (x1 + x2 = 0: alpha_w = alpha, but eps changes), the textbook pair and unshifted pairs.
TEST(ProfileShift, ContactRatioAgainstConstruction) {
  struct Case { int z1, z2; double m, x1, x2, expected; };
  const Case cases[] = {{15, 30, 1.0, 0.0, 0.0, 1.5674728353914},    {15, 30, 1.0, 0.123, -0.123, 1.5516014172617},
                        {12, 24, 3.0, 0.6, 0.36, 1.3477962431466},   {61, 61, 4.0, 0.0, 0.0, 1.7872807147914},
                        {20, 47, 2.5, 0.25, 0.4, -1.0},              {18, 18, 1.0, -0.2, 0.1, -1.0}};
  for (const auto& k : cases) {
    const gearcore::GearGeometry g = gearcore::compute_geometry(pair(k.z1, k.z2, k.m, k.x1, k.x2));
    const double built = contact_ratio_by_construction(k.z1, k.z2, k.m * 1e-3, 20.0 * kPi / 180.0, 1.0, k.x1, k.x2);
    std::printf("z %d/%d x %+.3f/%+.3f: eps %.10f (construction %.10f), alpha_w %.6f deg, a_w %.6f mm\n", k.z1, k.z2,
                k.x1, k.x2, g.contact_ratio, built, g.operating_pressure_angle_rad * 180 / kPi,
                g.operating_centre_distance_m * 1e3);
    EXPECT_NEAR(g.contact_ratio, built, 1e-12);
    // the figures of an independent evaluation in mm (the formula cancels: ~1e-12 of rounding)
    if (k.expected > 0) {
      EXPECT_NEAR(g.contact_ratio, k.expected, 1e-10);
    }
  }
  // x1 + x2 = 0 keeps the operating pressure angle and centre distance
  const gearcore::GearGeometry g = gearcore::compute_geometry(pair(15, 30, 1.0, 0.123, -0.123));
  EXPECT_EQ(g.operating_pressure_angle_rad, 20.0 * kPi / 180.0);
  EXPECT_NEAR(g.operating_centre_distance_m, 22.5e-3, 1e-18);
  EXPECT_NEAR(g.tip_radius_m[0], 7.5e-3 + 1.123e-3, 1e-18);
  EXPECT_NEAR(g.tip_radius_m[1], 15e-3 + 0.877e-3, 1e-18);
  // a positive net shift opens the centre distance by more than (x1 + x2) m less the tip reduction
  const gearcore::GearGeometry t = gearcore::compute_geometry(pair(12, 24, 3.0, 0.6, 0.36));
  EXPECT_GT(t.operating_centre_distance_m, 54e-3);
  EXPECT_LT(t.operating_centre_distance_m, 54e-3 + 0.96 * 3e-3);
}

// ---------------------------------------------------------------------------------------------
// Tooth-fault windows: k_fault / k = 1 - depth w(u) read off the model's stiffness.

namespace {

// k with the fault over k without, at mesh-cycle count n (theta_m / 2 pi) of the given model.
double fault_ratio(const gearcore::ModelConfig& faulty, double n) {
  gearcore::ModelConfig clean = faulty;
  clean.effects.tooth_fault.reset();
  const gearcore::OperatingPoint op{1200.0, 5000.0};
  const gearcore::GearPairModel a(faulty, op), b(clean, op);
  const double tau = n / a.mesh_frequency_hz() * a.natural_frequency_rad_s();
  return a.excitation(tau).stiffness / b.excitation(tau).stiffness;
}

gearcore::ModelConfig with_fault(gearcore::FaultWindow w, double width, double depth = 0.3) {
  gearcore::ModelConfig c;
  gearcore::ToothFaultConfig f;
  f.tooth = 5;
  f.depth = depth;
  f.width_mesh_periods = width;
  f.window = w;
  c.effects.tooth_fault = f;
  return c;
}

}  // namespace

TEST(ToothFaultWindow, DefaultIsTodaysSinSquaredOverTheContactRatio) {
  gearcore::ModelConfig c;
  gearcore::ToothFaultConfig f;
  f.tooth = 5;
  f.depth = 0.25;
  c.effects.tooth_fault = f;
  const double eps = preset_eps();
  for (double u : {0.0, 0.1, 0.37, 0.5, 0.9, 0.999, 1.01, 1.5}) {
    const double s = u * eps;
    const double expected = s < eps ? 1.0 - 0.25 * std::pow(std::sin(kPi * s / eps), 2) : 1.0;
    EXPECT_NEAR(fault_ratio(c, 5.0 + s), expected, 1e-9) << u;
    EXPECT_NEAR(fault_ratio(c, 5.0 + s + 61.0), expected, 1e-9) << u;  // one revolution later
  }
  EXPECT_NEAR(fault_ratio(c, 4.99), 1.0, 1e-12);
}

TEST(ToothFaultWindow, ShapesOfTheOtherWindows) {
  const double w = 1.2, d = 0.3;
  for (double u : {0.02, 0.25, 0.5, 0.6, 0.75, 0.97}) {
    const double n = 5.0 + u * w;
    EXPECT_NEAR(fault_ratio(with_fault(gearcore::FaultWindow::rectangular, w, d), n), 1.0 - d, 1e-9) << u;
    EXPECT_NEAR(fault_ratio(with_fault(gearcore::FaultWindow::triangular, w, d), n),
                1.0 - d * (u < 0.5 ? 2.0 * u : 2.0 - 2.0 * u), 1e-9)
        << u;
    // asymmetric with p = 1/2 is the sin^2 window
    auto half = with_fault(gearcore::FaultWindow::asymmetric, w, d);
    half.effects.tooth_fault->peak_fraction = 0.5;
    EXPECT_NEAR(fault_ratio(half, n), fault_ratio(with_fault(gearcore::FaultWindow::sin2, w, d), n), 1e-12) << u;
  }
  // outside [0, width) every window is off
  for (auto win : {gearcore::FaultWindow::rectangular, gearcore::FaultWindow::triangular,
                   gearcore::FaultWindow::asymmetric}) {
    EXPECT_NEAR(fault_ratio(with_fault(win, w, d), 5.0 + w + 1e-6), 1.0, 1e-12);
    EXPECT_NEAR(fault_ratio(with_fault(win, w, d), 5.0 - 1e-6), 1.0, 1e-12);
  }
  // asymmetric, p = 0.2 (default): full depth at u = p, a drop in 0.2 of the width, recovery in 0.8,
  // and the two halves are sin^2 / cos^2 of their own lengths
  const auto asym = with_fault(gearcore::FaultWindow::asymmetric, w, d);
  EXPECT_NEAR(fault_ratio(asym, 5.0 + 0.2 * w), 1.0 - d, 1e-9);
  EXPECT_NEAR(fault_ratio(asym, 5.0 + 0.1 * w), 1.0 - d * 0.5, 1e-9);  // sin^2(pi/4)
  EXPECT_NEAR(fault_ratio(asym, 5.0 + 0.6 * w), 1.0 - d * 0.5, 1e-9);  // cos^2(pi/4)
  EXPECT_LT(fault_ratio(asym, 5.0 + 0.1 * w), fault_ratio(asym, 5.0 + 0.9 * w));
}

// The taper fraction r: r = 1 is the asymmetric window, r = 0 the rectangular one, and in between
// the loss is full from r p to 1 - r (1 - p) of the width, a sin^2 rise and a cos^2 fall outside.
TEST(ToothFaultWindow, TaperFractionRunsFromTheAsymmetricWindowToTheRectangle) {
  const double w = 1.2, d = 0.3;
  auto tapered = [&](double p, double r) {
    auto c = with_fault(gearcore::FaultWindow::asymmetric, w, d);
    c.effects.tooth_fault->peak_fraction = p;
    c.effects.tooth_fault->taper_fraction = r;
    return c;
  };
  auto asym = with_fault(gearcore::FaultWindow::asymmetric, w, d);
  asym.effects.tooth_fault->peak_fraction = 0.7;
  for (double u : {0.02, 0.25, 0.5, 0.6, 0.75, 0.97}) {
    const double n = 5.0 + u * w;
    EXPECT_NEAR(fault_ratio(tapered(0.7, 1.0), n), fault_ratio(asym, n), 1e-12) << u;
    EXPECT_NEAR(fault_ratio(tapered(0.7, 0.0), n), 1.0 - d, 1e-9) << u;
  }
  // p = 0.5, r = 0.5: the rise over [0, 0.25), full over [0.25, 0.75], the fall over (0.75, 1)
  const auto flat = tapered(0.5, 0.5);
  EXPECT_NEAR(fault_ratio(flat, 5.0 + 0.125 * w), 1.0 - 0.5 * d, 1e-9);   // sin^2(pi/4)
  EXPECT_NEAR(fault_ratio(flat, 5.0 + 0.4 * w), 1.0 - d, 1e-9);
  EXPECT_NEAR(fault_ratio(flat, 5.0 + 0.6 * w), 1.0 - d, 1e-9);
  EXPECT_NEAR(fault_ratio(flat, 5.0 + 0.875 * w), 1.0 - 0.5 * d, 1e-9);  // cos^2(pi/4)
  EXPECT_NEAR(fault_ratio(flat, 5.0 + w + 1e-6), 1.0, 1e-12);
}

// The offset moves the window: the fault with offset o at n + o equals the fault without it at n.
TEST(ToothFaultWindow, OffsetShiftsTheWindow) {
  for (double o : {0.35, -0.6, 2.0}) {
    auto shifted = with_fault(gearcore::FaultWindow::triangular, 1.0);
    shifted.effects.tooth_fault->offset_mesh_periods = o;
    const auto plain = with_fault(gearcore::FaultWindow::triangular, 1.0);
    for (double n : {5.1, 5.3, 5.5, 5.8})
      EXPECT_NEAR(fault_ratio(shifted, n + o), fault_ratio(plain, n), 1e-9) << o << " " << n;
  }
}

// A gear tooth fault with z1 = z2 is a pinion tooth fault on the tooth that meets it: gear tooth j
// meets pinion tooth (j - z theta2_0 / 2 pi) mod z when theta2_0 is a multiple of the tooth angle.
TEST(ToothFaultWindow, GearToothFaultWithEqualTeethIsAPinionToothFault) {
  for (int m : {0, 3, 59}) {
    auto gear = with_fault(gearcore::FaultWindow::sin2, 1.4);
    gear.effects.tooth_fault->shaft = gearcore::Shaft::gear;
    gear.effects.tooth_fault->tooth = 9;
    gear.te.gear_angle_at_marker_rad = 2.0 * kPi * m / 61.0;
    auto pin = with_fault(gearcore::FaultWindow::sin2, 1.4);
    pin.effects.tooth_fault->tooth = ((9 - m) % 61 + 61) % 61;
    for (double n : {0.3, 8.7, 9.2, 50.5, 60.9, 66.1, 70.0, 122.0 + 6.3})
      EXPECT_NEAR(fault_ratio(gear, n), fault_ratio(pin, n), 1e-9) << m << " " << n;
  }
}

// On a 15/30 pair the gear tooth j meshes once per gear revolution: while its angle
// theta2 = theta2_0 + (z1/z2) theta1 is within [2 pi j / z2, 2 pi (j + width) / z2), every 30 mesh periods.
TEST(ToothFaultWindow, GearToothFaultFollowsTheGearsAngle) {
  auto c = with_fault(gearcore::FaultWindow::rectangular, 1.0, 0.2);
  c.gear.teeth = {15, 30};
  c.effects.tooth_fault->shaft = gearcore::Shaft::gear;
  c.effects.tooth_fault->tooth = 22;
  c.te.gear_angle_at_marker_rad = 0.37;
  int active = 0;
  for (int i = 0; i < 600; ++i) {
    const double n = 0.05 + i * 0.1;  // mesh cycles: theta1 = 2 pi n / z1
    const double theta2 = 0.37 + (15.0 / 30.0) * 2.0 * kPi * n / 15.0;
    double u = std::fmod(theta2 * 30.0 / (2.0 * kPi) - 22.0, 30.0);
    if (u < 0) u += 30.0;
    const bool in = u < 1.0;
    if (std::fabs(u - 1.0) < 1e-6 || u < 1e-6 || u > 30.0 - 1e-6) continue;  // at an edge
    active += in;
    EXPECT_NEAR(fault_ratio(c, n), in ? 0.8 : 1.0, 1e-9) << n;
  }
  EXPECT_EQ(active, 20);  // 60 mesh cycles sampled at 0.1 = two gear revolutions, 1 period each
  const gearcore::GearPairModel model(c, {600.0, 100.0});
  EXPECT_FALSE(model.revolution_periodic());
}
