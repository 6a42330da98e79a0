#include "gearcore/contact_law.hpp"

#include <algorithm>
#include <cmath>

namespace gearcore {

ContactLaw::ContactLaw(const ContactConfig& c)
    : kind_(c.law),
      a_(c.restitution_velocity_coefficient),
      p_(c.restitution_velocity_exponent),
      e_const_(c.restitution),
      min_v_(c.min_impact_velocity_m_per_s),
      v_reg_(c.rate_regularization_m_per_s) {
  const double le = std::log(std::max(e_const_, 1e-300));
  kv_zeta_ = -le / std::sqrt(M_PI * M_PI + le * le);
  h_reg_ = v_reg_ > 0 ? h_of_v(v_reg_) : 0.0;
}

double ContactLaw::restitution(double v) const {
  if (kind_ == ContactLawKind::hunt_crossley) return 1.0 - a_ * std::pow(std::fabs(v), p_);
  return e_const_;
}

// h(v) = D(v) v, dimensionless
double ContactLaw::h_of_v(double v) const {
  switch (kind_) {
    case ContactLawKind::hunt_crossley: {
      const double e = 1.0 - a_ * std::pow(v, p_);
      const double q = 2.0 * e - 1.0;
      return 6.0 * (1.0 - e) / (q * q + 3.0);
    }
    case ContactLawKind::lankarani_nikravesh:
      return 3.0 * (1.0 - e_const_ * e_const_) / 4.0;
    case ContactLawKind::flores:
      return 8.0 * (1.0 - e_const_) / (5.0 * e_const_);
    case ContactLawKind::gonthier:
      return (1.0 - e_const_ * e_const_) / e_const_;
    case ContactLawKind::kelvin_voigt:
      return 0.0;
  }
  return 0.0;
}

double ContactLaw::damping_coefficient(double v) const {
  v = std::max(std::fabs(v), min_v_);
  return h_of_v(v) / v;
}

double ContactLaw::continuous_product(double rate) const {
  if (rate == 0.0) return 0.0;
  if (std::fabs(rate) < v_reg_) return h_reg_ * rate / v_reg_;
  const double h = h_of_v(std::fabs(rate));
  return rate > 0 ? h : -h;
}

double ContactLaw::continuous_product_derivative(double rate) const {
  if (std::fabs(rate) < v_reg_) return h_reg_ / v_reg_;
  return dh_dv(std::max(std::fabs(rate), 1e-9));  // d/d rate of h(|rate|) sign(rate) is even: h'(|rate|)
}

double ContactLaw::dh_dv(double v) const {
  if (kind_ != ContactLawKind::hunt_crossley) return 0.0;  // constant in v
  const double q = a_ * std::pow(v, p_);  // 1 - e
  const double dq = a_ * p_ * std::pow(v, p_ - 1.0);
  const double s = (1.0 - 2.0 * q);
  const double den = s * s + 3.0;
  const double dh_dq = 6.0 * (den + 4.0 * q * s) / (den * den);
  return dh_dq * dq;
}

double ContactLaw::damping_coefficient_derivative(double v) const {
  v = std::fabs(v);
  if (v <= min_v_) return 0.0;
  return (dh_dv(v) * v - h_of_v(v)) / (v * v);  // d(h(v) / v)/dv
}

}  // namespace gearcore
