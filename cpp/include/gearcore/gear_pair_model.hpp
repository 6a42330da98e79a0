#pragma once
// The gear pair at one operating point in the dimensionless form of eq 21 (x = S/B, tau = wn t),
// ready for an ODE solver: right-hand side, analytic Jacobian, root functions, mesh force.
// State: [x, dx/dtau] for the seed model; [x, dx/dtau, y, dy/dtau] with shaft compliance, where
// y = Rb1 (theta_motor - theta_pinion) / B is the shaft twist on the pinion's base circle.
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "gearcore/contact_law.hpp"
#include "gearcore/gear_geometry.hpp"
#include "gearcore/mesh_stiffness.hpp"
#include "gearcore/model_config.hpp"
#include "gearcore/operating_point.hpp"
#include "gearcore/speed_profile.hpp"

namespace gearcore {

enum class Flank : int { none = 0, drive = 1, back = 2 };

// Everything that depends on time only, evaluated once per call.
struct Excitation {
  double stiffness;     // k(t)/k0, tooth fault included
  double gap, gap_rate;      // b, db/dtau
  double shift, shift_rate;  // s, ds/dtau (shift combination; 0 for gap)
  double load;          // dimensionless static load on the mesh equation (F0 (1 + sigma sin ...))
  double drive_ripple;  // dimensionless drive-torque fluctuation F0 a sin(...)
  double drive_inertia; // dimensionless drive torque that accelerates the train along a speed profile (0 steady)
};

// What one integration carries from call to call, kept by the integrator so that the model
// itself holds no solver state: v- of the current contact episode on each flank (impact mode;
// <= 0: none, use the continuous law), the armed offsets of the kink roots and which of them is
// live (only the flank in contact at the last restart: the other one's kinks change nothing).
struct ContactMemory {
  double impact_v_m_per_s[2] = {0.0, 0.0};  // drive, back
  double kink_offset[2] = {0.0, 0.0};
  bool kink_live[2] = {true, true};
  void set_impact_velocity(Flank f, double v_m_per_s) { impact_v_m_per_s[f == Flank::back ? 1 : 0] = v_m_per_s; }
};

// Why the flow of a model has no state Jacobian the variational equations can carry ("" when it
// has one): a vector field that jumps at the backlash boundary (its saltation matrix is not the
// identity) or at zero penetration rate, or a damping whose rate derivative is infinite.
std::string state_jacobian_obstacle(const ModelConfig& config);

class GearPairModel {
 public:
  GearPairModel(const ModelConfig& config, const OperatingPoint& op);
  // Along a prescribed pinion speed (runup.hpp): the pinion angle, every rate and the drive torque's
  // inertia share follow `profile` (tau = wn t, t of the profile); op.rpm sets the constants that
  // size steps and guards (mesh_frequency_hz() & co.): pass the profile's highest speed.
  GearPairModel(const ModelConfig& config, const OperatingPoint& op, const SpeedProfile& profile);

  int state_size() const { return shaft_ ? 4 : 2; }
  static constexpr int kRootCount = 4;  // x-s-b, x-s+b, drive rate, back rate

  Excitation excitation(double tau) const { return compute_excitation(tau); }
  // The equations at an excitation evaluated once (CVODE calls these repeatedly at one time).
  void rhs(const Excitation& ex, const double* y, double* ydot, const ContactMemory& mem = {}) const;
  void jacobian(const Excitation& ex, const double* y, double* jac_col_major, const ContactMemory& mem = {}) const;
  void roots(const Excitation& ex, const double* y, double* g, const ContactMemory& mem) const;
  void rhs(double tau, const double* y, double* ydot) const { rhs(excitation(tau), y, ydot); }
  void jacobian(double tau, const double* y, double* jac_col_major) const { jacobian(excitation(tau), y, jac_col_major); }

  // Contact force DMF/(k0 B) (signed: back flank negative) and which flank touches.
  double contact_force(const Excitation& ex, const double* y, Flank* flank = nullptr, const ContactMemory& mem = {}) const;
  double mesh_force_N(double tau, const double* y) const { return k0B_ * std::fabs(contact_force(excitation(tau), y)); }
  Flank flank(const Excitation& ex, const double* y) const;
  Flank flank(double tau, const double* y) const { return flank(excitation(tau), y); }
  // Penetration rate of the given flank in m/s.
  double penetration_rate_m_per_s(const Excitation& ex, const double* y, Flank f) const;
  double penetration_rate_m_per_s(double tau, const double* y, Flank f) const {
    return penetration_rate_m_per_s(excitation(tau), y, f);
  }

  // Impact mode: the damping of a contact episode follows its entry velocity (ContactMemory).
  bool impact_mode() const { return impact_mode_; }
  const ContactLaw& contact_law() const { return law_; }

  std::string state_jacobian_obstacle() const;  // of its config (below)
  // In impact mode, in contact on a flank with a captured v- (index 0 drive, 1 back, into
  // *flank_index): d(ydot)/dD of the damping coefficient D(v-) in s/m, into df_dD[0..n); false
  // (nothing written) elsewhere, where D does not enter the equations.
  bool impact_damping_column(const Excitation& ex, const double* y, const ContactMemory& mem, double* df_dD,
                             int* flank_index) const;
  // The forcing of the parameter's sensitivity column at (tau, y), into df_dp[0..n). For the static
  // load F0 (dimensionless): d(ydot)/dF0 (exact: the equations are affine in it). For the pinion
  // speed omega1 = 2 pi f1 / wn (dimensionless), with the sensitivity taken at fixed pinion angle
  // omega1 tau (where the shooting segments end): d(ydot)/d omega1 at fixed angle (central
  // differences of the excitation's rates: 2 more excitations and right-hand sides) - ydot / omega1.
  // Steady models only.
  void rhs_parameter_derivative(OperatingParameter p, double tau, const Excitation& ex, const double* y,
                                double* df_dp, const ContactMemory& mem) const;
  double shaft_rate() const { return omega1_; }  // omega1, rad per unit tau

  // The kink roots fire where a penetration rate crosses a small band around 0 (hysteresis), so a
  // rate resting at 0 cannot flood the solver with roots. Re-armed only when CVODE restarts, live
  // only for the flank in contact then (`in_contact`): a dead kink root is a constant 1.
  void arm_kink_roots(const Excitation& ex, const double* y, Flank in_contact, ContactMemory& mem) const;
  static constexpr double kKinkBand = 1e-6;  // dimensionless rate, ~6e-6 m/s for the preset

  // Static equilibrium at tau (drive flank loaded by the mean stiffness).
  std::vector<double> static_state(double tau) const;

  // --- derived constants ---
  const GearGeometry& geometry() const { return geom_; }
  double natural_frequency_rad_s() const { return wn_; }
  double half_backlash_m() const { return B_; }
  double base_radius_pinion_m() const { return geom_.base_radius_m[0]; }
  double static_mesh_force_N() const { return smf_; }
  double static_load() const { return F0_; }            // F0 = SMF / (k0 B)
  double mesh_frequency_hz() const { return fm_; }
  double shaft_frequency_hz() const { return f1_; }
  double force_scale_N() const { return k0B_; }
  int pinion_teeth() const { return z1_; }
  // Undamped natural frequencies (Hz) of the model linearised about static equilibrium with the
  // mean stiffness: the mesh mode, and with shaft compliance the two coupled modes (ascending).
  std::vector<double> linear_modes_hz() const;
  // True where an explicit method would be stability-limited: a constant-restitution law in
  // continuous mode (its damping jumps at zero rate) or a shaft mode far above the mesh mode.
  bool stiff() const;
  // Slowest decay time of the linear modes, s (infinite without damping).
  double decay_time_s() const;
  // True when every excitation repeats after one pinion revolution.
  bool revolution_periodic() const { return revolution_periodic_; }

 private:
  double damping_product(double rate_dimless, int flank_index, const ContactMemory& mem) const;
  double damping_product_derivative(double rate_dimless, int flank_index, const ContactMemory& mem) const;

  ModelConfig config_;
  GearGeometry geom_;
  MeshStiffnessSeries series_;
  ContactLaw law_;
  int z1_;
  double wn_, B_, k0B_, smf_, F0_, f1_, fm_;
  double omega1_;  // shaft angular rate in 1/tau
  double n_, xi2_;
  bool viscous_always_;
  bool gap_mode_;
  bool impact_mode_;
  bool multiplicative_;
  double kv_c_;        // Kelvin–Voigt dashpot, dimensionless 2 zeta_c
  double rate_scale_;  // B wn: dimensionless rate -> m/s
  double sigma_;
  // static TE as sum of c_i sin(i th) + d_i cos(i th): shaft orders 1..6 (runout included), mesh 1..3
  double te0_;
  double te_shaft_s_[6], te_shaft_c_[6];
  double te_mesh_s_[3], te_mesh_c_[3];
  double te_scale_;  // Rb1 / B
  int nshaft_ = 3, nmesh_table_ = 3;
  int runout_order_ = 0;
  double runout_s_ = 0, runout_c_ = 0;
  // gear-shaft static TE (te.gear_orders_rad, gear runout of order <= 64) as sum c_k sin(k th2) + d_k cos(k th2)
  int ngear_ = 0;
  double te_gear_s_[64], te_gear_c_[64];
  double theta2_0_ = 0, omega2_ = 0;  // th2 = theta2_0 + omega2 tau
  int gear_runout_order_ = 0;         // a gear runout above order 64, kept apart
  double gear_runout_s_ = 0, gear_runout_c_ = 0;
  // tooth fault: s = theta_m / 2pi - fault_start_ (mod fault_period_) mesh periods into the window
  bool fault_ = false;
  double fault_tooth_ = 0, fault_depth_ = 0, fault_width_ = 1;
  double fault_start_ = 0, fault_period_ = 1, fault_peak_ = 0.2, fault_taper_ = 1;
  FaultWindow fault_window_ = FaultWindow::sin2;
  double fault_loss(double s) const;  // depth * w(s), 0 outside the window
  void setup_te_orders(const ModelConfig& config);
  void setup_gear_te(const ModelConfig& config);
  void setup_tooth_fault(const ModelConfig& config);
  void setup_torque_ripple(const ModelConfig& config);
  void setup_inertia_shares(const ModelConfig& config);
  void add_gear_te(double th2r, double w2, double& e, double& de) const;  // gear-side static TE and its rate
  bool ripple_at_pinion_ = false;       // with shaft compliance: at the pinion, not the motor
  // ripple
  bool ripple_ = false;
  double ripple_amp_ = 0, ripple_omega_ = 0, ripple_phase_ = 0;
  bool revolution_periodic_ = true;
  // shaft compliance
  bool shaft_ = false;
  double g0_ = 0, g1_ = 1, g2_ = 0, kappa_ = 0, cy_ = 0, shaft_omega_ = 0, shaft_zeta_ = 0;
  Excitation compute_excitation(double tau) const;
  // The excitation at pinion angle th1 (rad from the marker) turning at w1 (rad per unit tau); th2r
  // and w2 the gear's angle from its marker value and rate; ripple_arg the ripple's sine argument
  // without its phase. The steady path passes omega1_ tau, omega1_, omega2_ tau, omega2_ (those very
  // products: its numbers are unchanged by the profile path).
  Excitation excitation_at(double th1, double w1, double th2r, double w2, double ripple_arg) const;
  std::shared_ptr<const SpeedProfile> profile_;
  double ripple_order_ = 0;      // the ripple's shaft order (0: fixed in Hz)
  double inertia_drive_ = 0;     // dimensionless drive torque per pinion acceleration, per rad/s^2
  int nh_;
};

}  // namespace gearcore
