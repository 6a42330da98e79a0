#include "gearcore/gear_pair_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "gearcore/errors.hpp"

namespace gearcore {

namespace {
constexpr int kMaxOrders = 256;
}

GearPairModel::GearPairModel(const ModelConfig& config, const OperatingPoint& op)
    : config_(config), geom_(compute_geometry(config)), law_(config.contact) {
  validate(config);
  validate(op);
  z1_ = config.gear.teeth[0];
  nh_ = config.mesh.stiffness_harmonics;
  const bool smoothed = config.mesh.stiffness_wave == StiffnessWave::smoothed;
  series_ = MeshStiffnessSeries(geom_.contact_ratio, nh_, smoothed ? *config.mesh.transition_mesh_periods : 0.0);
  wn_ = geom_.natural_frequency_rad_s;
  B_ = config.mesh.half_backlash_m;
  k0B_ = config.mesh.stiffness_N_per_m * B_;
  const double rb1 = geom_.base_radius_m[0];
  smf_ = op.torque_Nm / rb1;
  F0_ = smf_ / k0B_;
  f1_ = op.rpm / 60.0;
  fm_ = z1_ * f1_;
  omega1_ = 2.0 * M_PI * f1_ / wn_;
  n_ = config.mesh.exponent;
  xi2_ = 2.0 * config.mesh.damping_ratio;
  viscous_always_ = config.mesh.viscous == ViscousMode::always;
  gap_mode_ = config.te.combine == TeCombine::gap;
  impact_mode_ = config.contact.damping_velocity == DampingVelocity::impact;
  multiplicative_ = law_.multiplicative();
  kv_c_ = 2.0 * law_.kelvin_voigt_damping_ratio();
  rate_scale_ = B_ * wn_;
  sigma_ = config.load.fluctuation;
  te_scale_ = rb1 / B_;

  setup_te_orders(config);
  setup_gear_te(config);
  setup_tooth_fault(config);
  setup_torque_ripple(config);
  setup_inertia_shares(config);
}

GearPairModel::GearPairModel(const ModelConfig& config, const OperatingPoint& op, const SpeedProfile& profile)
    : GearPairModel(config, op) {
  profile_ = std::make_shared<const SpeedProfile>(profile);
  // The drive torque of the ramp is the load's plus J alpha, J the train's inertia on the pinion
  // (motor, pinion, gear referred through the ratio): J alpha / (Rb1 k0 B) = (sum 1/g_i) a with
  // a = Rb1 alpha / (B wn^2) and the inertia shares g_i of the mesh and twist equations.
  double share_sum = 1.0 / g1_ + 1.0 / g2_;
  if (shaft_) share_sum += 1.0 / g0_;
  inertia_drive_ = share_sum * geom_.base_radius_m[0] / (B_ * wn_ * wn_);
  // excitations that follow the pinion's angle stay revolution-locked; the profile itself is not periodic
  revolution_periodic_ = false;
}

// The static-TE sin/cos tables of the shaft and mesh orders, with a low-order runout folded in.
void GearPairModel::setup_te_orders(const ModelConfig& config) {
  te0_ = config.te.shaft_orders_rad[0];
  for (int i = 0; i < 6; ++i) te_shaft_s_[i] = te_shaft_c_[i] = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double h = config.te.shaft_orders_rad[i + 1], ph = config.te.shaft_phases_rad[i];
    te_shaft_s_[i] = h * std::cos(ph);  // h sin(i th + ph) = h cos(ph) sin(i th) + h sin(ph) cos(i th)
    te_shaft_c_[i] = h * std::sin(ph);
    const double hm = config.te.mesh_orders_rad[i], pm = config.te.mesh_phases_rad[i];
    te_mesh_s_[i] = hm * std::cos(pm);
    te_mesh_c_[i] = hm * std::sin(pm);
  }
  // Runout is folded into the shaft-order table when its order is small, else kept apart.
  runout_order_ = 0;
  if (config.effects.runout && config.effects.runout->shaft == Shaft::pinion) {
    const auto& r = *config.effects.runout;
    if (r.order <= 6) {
      te_shaft_s_[r.order - 1] += r.amplitude_rad * std::cos(r.phase_rad);
      te_shaft_c_[r.order - 1] += r.amplitude_rad * std::sin(r.phase_rad);
    } else {
      runout_order_ = r.order;
      runout_s_ = r.amplitude_rad * std::cos(r.phase_rad);
      runout_c_ = r.amplitude_rad * std::sin(r.phase_rad);
    }
  }
  nshaft_ = 3;
  for (int i = 5; i >= 3; --i)
    if (te_shaft_s_[i] != 0.0 || te_shaft_c_[i] != 0.0) { nshaft_ = i + 1; break; }
  nmesh_table_ = std::max(nh_, 3);
  if (nmesh_table_ > kMaxOrders) throw ConfigError("mesh.stiffness_harmonics: at most 256 supported");
}

void GearPairModel::setup_torque_ripple(const ModelConfig& config) {
  if (!config.effects.torque_ripple) return;
  const auto& r = *config.effects.torque_ripple;
  ripple_ = true;
  ripple_amp_ = r.amplitude;
  ripple_phase_ = r.phase_rad;
  // Without a location: the pinion in the rigid model, the motor behind the shaft (as before).
  ripple_at_pinion_ = r.location ? *r.location == RippleLocation::pinion : !config.effects.shaft_compliance;
  if (r.frequency_hz) {
    ripple_omega_ = 2.0 * M_PI * (*r.frequency_hz) / wn_;
    revolution_periodic_ = false;
  } else {
    ripple_omega_ = *r.order * omega1_;
    ripple_order_ = *r.order;
    revolution_periodic_ = revolution_periodic_ && std::fabs(*r.order - std::round(*r.order)) < 1e-12;
  }
}

// Inertia shares of the mesh and, with shaft compliance, of the twist mode.
void GearPairModel::setup_inertia_shares(const ModelConfig& config) {
  const double rb1 = geom_.base_radius_m[0], rb2 = geom_.base_radius_m[1];
  // The quoted me scales all inertias alike, so g1 + g2 = 1 keeps eq 16.
  const double c1 = rb1 * rb1 / config.gear.inertia_kgm2[0], c2 = rb2 * rb2 / config.gear.inertia_kgm2[1];
  g1_ = c1 / (c1 + c2);
  g2_ = 1.0 - g1_;
  if (config.effects.shaft_compliance) {
    const auto& s = *config.effects.shaft_compliance;
    shaft_ = true;
    const double r = s.inertia_ratio;
    g0_ = g1_ / r;
    const double ws = 2.0 * M_PI * s.frequency_hz / wn_;  // dimensionless
    shaft_omega_ = ws;
    shaft_zeta_ = s.damping_ratio;
    // mu = kappa y + cy y'; the twist mode is y'' + (g0 + g1) mu = ... with (g0 + g1) kappa = ws^2.
    kappa_ = ws * ws / (g0_ + g1_);
    cy_ = 2.0 * s.damping_ratio * ws / (g0_ + g1_);
  }
}

void GearPairModel::setup_gear_te(const ModelConfig& config) {
  const int z2 = config.gear.teeth[1];
  const double ratio = static_cast<double>(z1_) / z2;  // exactly 1 for z1 = z2
  omega2_ = omega1_ * ratio;
  theta2_0_ = config.te.gear_angle_at_marker_rad;
  const auto& h = config.te.gear_orders_rad;
  const auto& ph = config.te.gear_phases_rad;
  for (int k = 0; k < 64; ++k) te_gear_s_[k] = te_gear_c_[k] = 0.0;
  // h sin(k th2 + ph) = h cos(ph) sin(k th2) + h sin(ph) cos(k th2)
  auto add = [&](int order, double amp, double phase) {
    te_gear_s_[order - 1] += amp * std::cos(phase);
    te_gear_c_[order - 1] += amp * std::sin(phase);
    ngear_ = std::max(ngear_, order);
  };
  for (std::size_t k = 0; k < h.size(); ++k)
    if (h[k] != 0.0) add(static_cast<int>(k) + 1, h[k], ph.empty() ? 0.0 : ph[k]);
  if (config.effects.runout && config.effects.runout->shaft == Shaft::gear) {
    const auto& r = *config.effects.runout;
    if (r.order <= 64) {
      add(r.order, r.amplitude_rad, r.phase_rad);
    } else {
      gear_runout_order_ = r.order;
      gear_runout_s_ = r.amplitude_rad * std::cos(r.phase_rad);
      gear_runout_c_ = r.amplitude_rad * std::sin(r.phase_rad);
    }
  }
  // A gear order k repeats after one pinion revolution only when k z1 / z2 is an integer.
  for (int k = 1; k <= 64; ++k)
    if ((te_gear_s_[k - 1] != 0.0 || te_gear_c_[k - 1] != 0.0) && (k * z1_) % z2 != 0) revolution_periodic_ = false;
  if (gear_runout_order_ > 0 && (gear_runout_order_ * z1_) % z2 != 0) revolution_periodic_ = false;
}

void GearPairModel::setup_tooth_fault(const ModelConfig& config) {
  if (!config.effects.tooth_fault) return;
  const auto& f = *config.effects.tooth_fault;
  fault_ = true;
  fault_tooth_ = f.tooth;
  fault_depth_ = f.depth;
  fault_width_ = f.width_mesh_periods ? *f.width_mesh_periods : geom_.contact_ratio;
  fault_window_ = f.window;
  fault_peak_ = f.peak_fraction ? *f.peak_fraction : 0.2;
  fault_taper_ = f.taper_fraction ? *f.taper_fraction : 1.0;
  fault_start_ = fault_tooth_ + f.offset_mesh_periods;
  fault_period_ = z1_;
  if (f.shaft == Shaft::gear) {
    // Gear tooth j starts its pass at th2 = 2 pi j / z2, th2 = theta2_0 + (z1/z2) th1: at theta_m / 2pi =
    // j - z2 theta2_0 / 2pi (mod z2). Its pattern repeats after one pinion revolution only if z2 | z1.
    const int z2 = config.gear.teeth[1];
    fault_start_ -= z2 * config.te.gear_angle_at_marker_rad / (2.0 * M_PI);
    fault_period_ = z2;
    if (z1_ % z2 != 0) revolution_periodic_ = false;
  }
}

double GearPairModel::fault_loss(double s) const {
  if (s >= fault_width_) return 0.0;
  const double d = fault_depth_;
  switch (fault_window_) {
    case FaultWindow::sin2: {
      const double w = std::sin(M_PI * s / fault_width_);
      return d * w * w;  // this association keeps the results of the sin^2 window of before bit-for-bit
    }
    case FaultWindow::rectangular: return d;
    case FaultWindow::triangular: return d * (1.0 - std::fabs(2.0 * s / fault_width_ - 1.0));
    case FaultWindow::asymmetric: {
      const double u = s / fault_width_, p = fault_peak_, r = fault_taper_;
      if (r == 1.0) {  // kept apart: the same association as before for the untapered window
        const double w = u < p ? std::sin(0.5 * M_PI * u / p) : std::cos(0.5 * M_PI * (u - p) / (1.0 - p));
        return d * w * w;
      }
      const double rise = r * p, fall = r * (1.0 - p);
      double w = 1.0;
      if (u < rise) w = std::sin(0.5 * M_PI * u / rise);
      else if (u > 1.0 - fall) w = std::cos(0.5 * M_PI * (u - (1.0 - fall)) / fall);
      return d * w * w;
    }
  }
  return 0.0;
}

std::vector<double> GearPairModel::linear_modes_hz() const {
  // local contact stiffness d(delta^n)/d(delta) at the static deflection delta0 = F0^(1/n)
  const double delta0 = F0_ > 0 ? std::pow(F0_, 1.0 / n_) : 0.0;
  const double kl = n_ == 1.0 ? 1.0 : (delta0 > 0 ? n_ * std::pow(delta0, n_ - 1.0) : 0.0);
  const double to_hz = wn_ / (2.0 * M_PI);
  if (!shaft_) return {std::sqrt(kl) * to_hz};
  // [x'', y''] = A [x, y]: A = [[-kl, g1 kappa], [g1 kl, -(g0 + g1) kappa]]; eigenvalues -omega^2
  const double a = -kl, b = g1_ * kappa_, c = g1_ * kl, d = -(g0_ + g1_) * kappa_;
  const double tr = a + d, det = a * d - b * c;
  const double disc = std::sqrt(std::max(0.0, tr * tr - 4.0 * det));
  const double l1 = 0.5 * (tr + disc), l2 = 0.5 * (tr - disc);  // both <= 0
  return {std::sqrt(std::max(0.0, -l1)) * to_hz, std::sqrt(std::max(0.0, -l2)) * to_hz};
}

bool GearPairModel::stiff() const {
  const bool jump_at_zero_rate = !impact_mode_ && multiplicative_ && law_.kind() != ContactLawKind::hunt_crossley;
  return jump_at_zero_rate || (shaft_ && shaft_omega_ > 5.0);
}

double GearPairModel::decay_time_s() const {
  double rate = config_.mesh.damping_ratio * wn_;
  if (shaft_) rate = std::min(rate, shaft_zeta_ * shaft_omega_ * wn_);
  return rate > 0 ? 1.0 / rate : std::numeric_limits<double>::infinity();
}

Excitation GearPairModel::compute_excitation(double tau) const {
  if (profile_) {
    const SpeedProfile::State s = profile_->at(tau / wn_);
    const double w1 = s.omega_rad_s / wn_, ratio = omega2_ / omega1_;
    const double ripple_arg = ripple_order_ != 0.0 ? ripple_order_ * s.angle_rad : ripple_omega_ * tau;
    Excitation ex = excitation_at(s.angle_rad, w1, ratio * s.angle_rad, ratio * w1, ripple_arg);
    ex.drive_inertia = inertia_drive_ * s.alpha_rad_s2;
    return ex;
  }
  return excitation_at(omega1_ * tau, omega1_, omega2_ * tau, omega2_, ripple_omega_ * tau);
}

Excitation GearPairModel::excitation_at(double th1, double w1, double th2r, double w2, double ripple_arg) const {
  Excitation ex;
  const double thm = z1_ * th1;
  double cs[6], ss[6];
  harmonic_table(std::cos(th1), std::sin(th1), nshaft_, cs, ss);
  double cm[kMaxOrders], sm[kMaxOrders];
  double sin_thm, cos_thm;
  sin_cos(thm, sin_thm, cos_thm);
  harmonic_table(cos_thm, sin_thm, nmesh_table_, cm, sm);

  double e = te0_, de = 0.0;
  for (int i = 0; i < nshaft_; ++i) {
    e += te_shaft_s_[i] * ss[i] + te_shaft_c_[i] * cs[i];
    de += (i + 1) * (te_shaft_s_[i] * cs[i] - te_shaft_c_[i] * ss[i]);
  }
  de *= w1;
  double dem = 0.0;
  for (int i = 0; i < 3; ++i) {
    e += te_mesh_s_[i] * sm[i] + te_mesh_c_[i] * cm[i];
    dem += (i + 1) * (te_mesh_s_[i] * cm[i] - te_mesh_c_[i] * sm[i]);
  }
  de += dem * z1_ * w1;
  if (runout_order_ > 0) {
    const double a = runout_order_ * th1;
    const double sa = std::sin(a), ca = std::cos(a);
    e += runout_s_ * sa + runout_c_ * ca;
    de += runout_order_ * w1 * (runout_s_ * ca - runout_c_ * sa);
  }
  if (ngear_ > 0 || gear_runout_order_ > 0) add_gear_te(th2r, w2, e, de);
  if (gap_mode_) {
    ex.gap = 1.0 + te_scale_ * e;
    ex.gap_rate = te_scale_ * de;
    ex.shift = ex.shift_rate = 0.0;
  } else {
    ex.gap = 1.0;
    ex.gap_rate = 0.0;
    ex.shift = te_scale_ * e;
    ex.shift_rate = te_scale_ * de;
  }

  double k = series_.evaluate(cm, sm, nmesh_table_);
  if (fault_) {
    double s = std::fmod(thm / (2.0 * M_PI) - fault_start_, fault_period_);
    if (s < 0) s += fault_period_;
    if (s < fault_width_) k *= 1.0 - fault_loss(s);
  }
  ex.stiffness = k;
  // sin(theta_m) itself, not sm[0]: the compiler cannot see that the table holds >= 1 entry
  // (-Wmaybe-uninitialized); the value is the same bits.
  ex.load = F0_ * (sigma_ != 0.0 ? 1.0 + sigma_ * sin_thm : 1.0);
  ex.drive_ripple = ripple_ ? F0_ * ripple_amp_ * std::sin(ripple_arg + ripple_phase_) : 0.0;
  ex.drive_inertia = 0.0;
  return ex;
}

void GearPairModel::add_gear_te(double th2r, double w2, double& e, double& de) const {
  const double th2 = theta2_0_ + th2r;
  double cg[64], sg[64];
  harmonic_table(std::cos(th2), std::sin(th2), ngear_, cg, sg);
  double deg = 0.0;
  for (int i = 0; i < ngear_; ++i) {
    e += te_gear_s_[i] * sg[i] + te_gear_c_[i] * cg[i];
    deg += (i + 1) * (te_gear_s_[i] * cg[i] - te_gear_c_[i] * sg[i]);
  }
  de += deg * w2;
  if (gear_runout_order_ > 0) {
    const double a = gear_runout_order_ * th2;
    const double sa = std::sin(a), ca = std::cos(a);
    e += gear_runout_s_ * sa + gear_runout_c_ * ca;
    de += gear_runout_order_ * w2 * (gear_runout_s_ * ca - gear_runout_c_ * sa);
  }
}

double GearPairModel::damping_product(double rate, int fi, const ContactMemory& mem) const {
  const double rate_m = rate * rate_scale_;
  const double v_impact = mem.impact_v_m_per_s[fi];
  if (impact_mode_ && v_impact > 0.0) return law_.damping_coefficient(v_impact) * rate_m;
  return law_.continuous_product(rate_m);
}

double GearPairModel::damping_product_derivative(double rate, int fi, const ContactMemory& mem) const {
  const double rate_m = rate * rate_scale_;
  const double v_impact = mem.impact_v_m_per_s[fi];
  if (impact_mode_ && v_impact > 0.0) return law_.damping_coefficient(v_impact) * rate_scale_;
  return law_.continuous_product_derivative(rate_m) * rate_scale_;
}

double GearPairModel::contact_force(const Excitation& ex, const double* y, Flank* flank, const ContactMemory& mem) const {
  const double u = y[0] - ex.shift, du = y[1] - ex.shift_rate;
  double delta, rate, sign;
  int fi;
  if (u - ex.gap > 0.0) {
    delta = u - ex.gap;
    rate = du - ex.gap_rate;
    sign = 1.0;
    fi = 0;
    if (flank) *flank = Flank::drive;
  } else if (-u - ex.gap > 0.0) {
    delta = -u - ex.gap;
    rate = -du - ex.gap_rate;
    sign = -1.0;
    fi = 1;
    if (flank) *flank = Flank::back;
  } else {
    if (flank) *flank = Flank::none;
    return 0.0;
  }
  const double elastic = ex.stiffness * (n_ == 1.0 ? delta : (n_ == 1.5 ? delta * std::sqrt(delta) : std::pow(delta, n_)));
  double f;
  if (multiplicative_) {
    f = elastic * std::max(0.0, 1.0 + damping_product(rate, fi, mem));
  } else {
    f = std::max(0.0, elastic + kv_c_ * rate);
  }
  return sign * f;
}

// The flank tests of contact_force without its force (the step-end resync asks this at every step).
Flank GearPairModel::flank(const Excitation& ex, const double* y) const {
  const double u = y[0] - ex.shift;
  if (u - ex.gap > 0.0) return Flank::drive;
  if (-u - ex.gap > 0.0) return Flank::back;
  return Flank::none;
}

double GearPairModel::penetration_rate_m_per_s(const Excitation& ex, const double* y, Flank f) const {
  const double du = y[1] - ex.shift_rate;
  const double rate = (f == Flank::back ? -du : du) - ex.gap_rate;
  return rate * rate_scale_;
}

void GearPairModel::rhs(const Excitation& ex, const double* y, double* ydot, const ContactMemory& mem) const {
  Flank f;
  double phi = contact_force(ex, y, &f, mem);
  if (viscous_always_ || f != Flank::none) phi += xi2_ * y[1];
  ydot[0] = y[1];
  // drive_inertia is 0.0 on the steady path: adding it leaves every number as it was
  if (!shaft_) {
    ydot[1] = ex.load + g1_ * (ex.drive_ripple + ex.drive_inertia) - phi;
  } else {
    const double mu = kappa_ * y[2] + cy_ * y[3];
    ydot[1] = g1_ * mu - phi + g2_ * ex.load;
    ydot[2] = y[3];
    if (!ripple_at_pinion_) {
      ydot[3] = g0_ * (ex.load + ex.drive_ripple + ex.drive_inertia) - (g0_ + g1_) * mu + g1_ * phi;
    } else {
      // a torque on the pinion accelerates the pinion (x) and unwinds the shaft (y = twist)
      ydot[1] += g1_ * ex.drive_ripple;
      ydot[3] = g0_ * (ex.load + ex.drive_inertia) - (g0_ + g1_) * mu + g1_ * (phi - ex.drive_ripple);
    }
  }
}

void GearPairModel::jacobian(const Excitation& ex, const double* y, double* J, const ContactMemory& mem) const {
  const int n = state_size();
  for (int i = 0; i < n * n; ++i) J[i] = 0.0;
  const double u = y[0] - ex.shift, du = y[1] - ex.shift_rate;
  double dphi_dx = 0.0, dphi_dv = 0.0;
  Flank f = Flank::none;
  double delta = 0.0, rate = 0.0;
  int fi = 0;
  if (u - ex.gap > 0.0) {
    f = Flank::drive;
    delta = u - ex.gap;
    rate = du - ex.gap_rate;
  } else if (-u - ex.gap > 0.0) {
    f = Flank::back;
    delta = -u - ex.gap;
    rate = -du - ex.gap_rate;
    fi = 1;
  }
  if (f != Flank::none) {
    // Both flanks give the same signs: d(phi)/dx = k n delta^(n-1) m, d(phi)/dv = k delta^n dm/drate.
    const double d = std::max(delta, 1e-12);
    const double el = ex.stiffness * std::pow(d, n_);
    const double del = ex.stiffness * n_ * std::pow(d, n_ - 1.0);
    if (multiplicative_) {
      const double m = 1.0 + damping_product(rate, fi, mem);
      if (m > 0.0) {
        dphi_dx = del * m;
        dphi_dv = el * damping_product_derivative(rate, fi, mem);
      }
    } else if (el + kv_c_ * rate > 0.0) {
      dphi_dx = del;
      dphi_dv = kv_c_;
    }
  }
  if (viscous_always_ || f != Flank::none) dphi_dv += xi2_;
  // column-major: J[row + col * n]
  J[0 + 1 * n] = 1.0;
  if (!shaft_) {
    J[1 + 0 * n] = -dphi_dx;
    J[1 + 1 * n] = -dphi_dv;
  } else {
    J[1 + 0 * n] = -dphi_dx;
    J[1 + 1 * n] = -dphi_dv;
    J[1 + 2 * n] = g1_ * kappa_;
    J[1 + 3 * n] = g1_ * cy_;
    J[2 + 3 * n] = 1.0;
    J[3 + 0 * n] = g1_ * dphi_dx;
    J[3 + 1 * n] = g1_ * dphi_dv;
    J[3 + 2 * n] = -(g0_ + g1_) * kappa_;
    J[3 + 3 * n] = -(g0_ + g1_) * cy_;
  }
}

std::string state_jacobian_obstacle(const ModelConfig& c) {
  if (c.mesh.viscous != ViscousMode::always)
    return "mesh.viscous = \"mesh_only\" switches the viscous force on at the backlash boundary (a jump in the "
           "vector field); use \"always\"";
  if (c.contact.law == ContactLawKind::kelvin_voigt)
    return "contact.law = \"kelvin_voigt\" starts its dashpot force at the backlash boundary with a jump; use a "
           "multiplicative law";
  // the damping's rate derivative is exact from 1e-9 m/s up (the cap of continuous_product_derivative)
  if (c.contact.damping_velocity == DampingVelocity::continuous && c.contact.rate_regularization_m_per_s < 1e-9)
    return "contact.rate_regularization_m_per_s < 1e-9 m/s in damping_velocity = \"continuous\": the damping "
           "jumps or has an infinite rate derivative at zero penetration rate; set it >= 1e-9 m/s (the preset's 1e-5)";
  return "";
}

std::string GearPairModel::state_jacobian_obstacle() const { return gearcore::state_jacobian_obstacle(config_); }

bool GearPairModel::impact_damping_column(const Excitation& ex, const double* y, const ContactMemory& mem,
                                          double* df_dD, int* flank_index) const {
  if (!impact_mode_ || !multiplicative_) return false;
  Flank f;
  const double phi = contact_force(ex, y, &f, mem);
  if (f == Flank::none || phi == 0.0) return false;  // no contact, or the force clamped at 0 (D has no effect)
  const int fi = f == Flank::back ? 1 : 0;
  if (!(mem.impact_v_m_per_s[fi] > 0.0)) return false;
  const double u = y[0] - ex.shift, du = y[1] - ex.shift_rate;
  const double sign = fi == 0 ? 1.0 : -1.0;
  const double delta = sign * u - ex.gap, rate = sign * du - ex.gap_rate;
  const double elastic = ex.stiffness * std::pow(delta, n_);
  const double dphi_dD = sign * elastic * rate * rate_scale_;  // phi = sign elastic (1 + D rate_m)
  const int n = state_size();
  for (int i = 0; i < n; ++i) df_dD[i] = 0.0;
  df_dD[1] = -dphi_dD;
  if (shaft_) df_dD[3] = g1_ * dphi_dD;
  *flank_index = fi;
  return true;
}

void GearPairModel::rhs_parameter_derivative(OperatingParameter p, double tau, const Excitation& ex, const double* y,
                                             double* df_dp, const ContactMemory& mem) const {
  const int n = state_size();
  double a[4], b[4];
  if (p == OperatingParameter::torque) {
    // load and drive ripple are F0 times functions of time; the equations affine in them
    Excitation unit = ex, zero = ex;
    unit.load = F0_ > 0 ? ex.load / F0_ : 0.0;
    unit.drive_ripple = F0_ > 0 ? ex.drive_ripple / F0_ : 0.0;
    zero.load = zero.drive_ripple = 0.0;
    rhs(unit, y, a, mem);
    rhs(zero, y, b, mem);
    for (int i = 0; i < n; ++i) df_dp[i] = a[i] - b[i];
    return;
  }
  // At fixed pinion angle th1 = omega1 tau (the segment's ends are fixed angles): the rates' share
  // F_w by central differences, less f / omega1 (the time tau = th1 / omega1 the angle takes)
  const double h = 1e-6 * omega1_, ratio = omega2_ / omega1_, th1 = omega1_ * tau;
  auto at = [&](double w1) {
    const double ripple_arg = ripple_order_ != 0.0 ? ripple_order_ * th1 : ripple_omega_ * th1 / w1;
    return excitation_at(th1, w1, ratio * th1, ratio * w1, ripple_arg);
  };
  double f[4];
  rhs(ex, y, f, mem);
  rhs(at(omega1_ + h), y, a, mem);
  rhs(at(omega1_ - h), y, b, mem);
  for (int i = 0; i < n; ++i) df_dp[i] = (a[i] - b[i]) / (2.0 * h) - f[i] / omega1_;
}

void GearPairModel::roots(const Excitation& ex, const double* y, double* g, const ContactMemory& mem) const {
  const double u = y[0] - ex.shift, du = y[1] - ex.shift_rate;
  g[0] = u - ex.gap;             // drive boundary
  g[1] = u + ex.gap;             // back boundary
  g[2] = mem.kink_live[0] ? du - ex.gap_rate - mem.kink_offset[0] : 1.0;  // drive penetration rate (damping kink)
  g[3] = mem.kink_live[1] ? du + ex.gap_rate - mem.kink_offset[1] : 1.0;  // minus the back penetration rate
}

void GearPairModel::arm_kink_roots(const Excitation& ex, const double* y, Flank in_contact, ContactMemory& mem) const {
  const double du = y[1] - ex.shift_rate;
  const double rd = du - ex.gap_rate, rb = du + ex.gap_rate;
  mem.kink_offset[0] = rd > 0 ? -kKinkBand : kKinkBand;
  mem.kink_offset[1] = rb > 0 ? -kKinkBand : kKinkBand;
  mem.kink_live[0] = in_contact == Flank::drive;
  mem.kink_live[1] = in_contact == Flank::back;
}

std::vector<double> GearPairModel::static_state(double tau) const {
  const Excitation ex = excitation(tau);
  std::vector<double> y(state_size(), 0.0);
  if (F0_ > 0.0) {
    const double delta = std::pow(F0_ / ex.stiffness, 1.0 / n_);
    y[0] = ex.shift + ex.gap + delta;
    y[1] = ex.shift_rate + ex.gap_rate;  // zero penetration rate
  } else {
    y[0] = ex.shift;
    y[1] = ex.shift_rate;
  }
  if (shaft_) y[2] = F0_ / kappa_;
  return y;
}

}  // namespace gearcore
