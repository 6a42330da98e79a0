#pragma once
// Contact damping laws (docs/model.md §6). Every law except Kelvin–Voigt multiplies the elastic force:
// F = K delta^n (1 + D(v-) delta_dot), clamped at 0 so that the contact never pulls.
#include "gearcore/model_config.hpp"

namespace gearcore {

class ContactLaw {
 public:
  explicit ContactLaw(const ContactConfig& config);

  ContactLawKind kind() const { return kind_; }
  bool multiplicative() const { return kind_ != ContactLawKind::kelvin_voigt; }

  // Coefficient of restitution e(v) at impact velocity v (m/s): the seed law for hunt_crossley,
  // the constant `contact.restitution` otherwise.
  double restitution(double v_m_per_s) const;
  // Damping coefficient D(v-) in s/m (eq 7, 14 and the other laws' forms).
  double damping_coefficient(double v_impact_m_per_s) const;
  // dD/dv- in s^2/m^2, exact (0 below the floor min_impact_velocity, where D is constant).
  double damping_coefficient_derivative(double v_impact_m_per_s) const;

  // D delta_dot with v- = |delta_dot| (mode `continuous`) as a function of the rate in m/s, and
  // its derivative with respect to the rate (infinite at 0 for the seed law; capped for Jacobians).
  double continuous_product(double rate_m_per_s) const;
  double continuous_product_derivative(double rate_m_per_s) const;

  // Kelvin–Voigt: viscous ratio zeta_c of a linear spring–dashpot with restitution e.
  double kelvin_voigt_damping_ratio() const { return kv_zeta_; }
  double min_impact_velocity() const { return min_v_; }

 private:
  double h_of_v(double v) const;  // D(v) v
  double dh_dv(double v) const;   // its derivative, v > 0
  ContactLawKind kind_;
  double a_, p_, e_const_, min_v_, kv_zeta_, v_reg_, h_reg_;
};

}  // namespace gearcore
