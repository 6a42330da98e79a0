#include "gearcore/model_config.hpp"

#include <algorithm>
#include <cmath>

#include "gearcore/errors.hpp"
#include "gearcore/gear_geometry.hpp"

namespace gearcore {

std::string to_string(ViscousMode v) { return v == ViscousMode::always ? "always" : "mesh_only"; }
std::string to_string(DampingVelocity v) { return v == DampingVelocity::continuous ? "continuous" : "impact"; }
std::string to_string(TeCombine v) { return v == TeCombine::gap ? "gap" : "shift"; }
std::string to_string(StiffnessWave v) { return v == StiffnessWave::rectangular ? "rectangular" : "smoothed"; }
std::string to_string(Shaft v) { return v == Shaft::pinion ? "pinion" : "gear"; }
std::string to_string(RippleLocation v) { return v == RippleLocation::pinion ? "pinion" : "motor"; }
std::string to_string(FaultWindow v) {
  switch (v) {
    case FaultWindow::sin2: return "sin2";
    case FaultWindow::rectangular: return "rectangular";
    case FaultWindow::triangular: return "triangular";
    case FaultWindow::asymmetric: return "asymmetric";
  }
  return "?";
}

double max_transition_mesh_periods(double eps) { return std::min(eps - 1.0, 2.0 - eps); }

std::string to_string(ContactLawKind v) {
  switch (v) {
    case ContactLawKind::hunt_crossley: return "hunt_crossley";
    case ContactLawKind::kelvin_voigt: return "kelvin_voigt";
    case ContactLawKind::lankarani_nikravesh: return "lankarani_nikravesh";
    case ContactLawKind::flores: return "flores";
    case ContactLawKind::gonthier: return "gonthier";
  }
  return "?";
}

namespace {

[[noreturn]] void out_of_range(const std::string& key, double value, const std::string& allowed) {
  throw ConfigError(key + " = " + format_number(value) + " is out of range: expected " + allowed);
}

void require(bool ok, const std::string& key, double value, const std::string& allowed) {
  if (!ok || std::isnan(value)) out_of_range(key, value, allowed);
}

void finite(const std::string& key, double v) { require(std::isfinite(v), key, v, "a finite number"); }

std::string indexed(const std::string& key, std::size_t i) { return key + "[" + std::to_string(i) + "]"; }

// Shifts within [-1, 1.5] (beyond lies undercut or a pointed tooth for any practical pair), a tip
// above the base circle and a real operating pressure angle.
void validate_profile_shift(const GearConfig& g) {
  for (int i = 0; i < 2; ++i) {
    const double x = g.profile_shift[i];
    require(x >= -1.0 && x <= 1.5, indexed("gear.profile_shift", i), x, "-1 <= x <= 1.5");
    const double r = 0.5 * g.teeth[i], rb = r * std::cos(g.pressure_angle_deg * M_PI / 180.0);
    require(r + g.addendum_coefficient + x > rb, indexed("gear.profile_shift", i), x,
            "a tip radius r + m (h_a* + x) above the base circle r cos(alpha), i.e. x > " +
                format_number(rb - r - g.addendum_coefficient));
  }
  const double alpha = g.pressure_angle_deg * M_PI / 180.0;
  const double inv_w = involute(alpha) + 2.0 * std::tan(alpha) * (g.profile_shift[0] + g.profile_shift[1]) /
                                             (g.teeth[0] + g.teeth[1]);
  require(inv_w > 0.0, "gear.profile_shift", g.profile_shift[0] + g.profile_shift[1],
          "x1 + x2 > -(z1 + z2) inv(alpha) / (2 tan(alpha)) = " +
              format_number(-(g.teeth[0] + g.teeth[1]) * involute(alpha) / (2.0 * std::tan(alpha))) +
              " (an operating pressure angle > 0)");
}

void validate_gear_te(const TeConfig& te) {
  require(te.gear_orders_rad.size() <= 64, "te.gear_orders_rad", double(te.gear_orders_rad.size()),
          "at most 64 gear orders");
  for (std::size_t i = 0; i < te.gear_orders_rad.size(); ++i) finite(indexed("te.gear_orders_rad", i), te.gear_orders_rad[i]);
  if (!te.gear_phases_rad.empty() && te.gear_phases_rad.size() != te.gear_orders_rad.size())
    throw ConfigError("te.gear_phases_rad: expected " + std::to_string(te.gear_orders_rad.size()) +
                      " phases (one per entry of te.gear_orders_rad), got " + std::to_string(te.gear_phases_rad.size()));
  for (std::size_t i = 0; i < te.gear_phases_rad.size(); ++i) finite(indexed("te.gear_phases_rad", i), te.gear_phases_rad[i]);
  finite("te.gear_angle_at_marker_rad", te.gear_angle_at_marker_rad);
}

void validate_tooth_fault(const ToothFaultConfig& t, const GearConfig& gear) {
  const int z = gear.teeth[t.shaft == Shaft::pinion ? 0 : 1];
  const std::string which = t.shaft == Shaft::pinion ? "pinion" : "gear";
  require(t.tooth >= 0 && t.tooth < z, "effects.tooth_fault.tooth", t.tooth,
          "a " + which + " tooth index in 0.." + std::to_string(z - 1) + " (required)");
  require(t.depth >= 0 && t.depth < 1, "effects.tooth_fault.depth", t.depth, "0 <= depth < 1 (required)");
  if (t.width_mesh_periods)
    require(*t.width_mesh_periods > 0 && *t.width_mesh_periods <= z, "effects.tooth_fault.width_mesh_periods",
            *t.width_mesh_periods, "0 < width <= z mesh periods of the " + which + " (" + std::to_string(z) + ")");
  require(std::fabs(t.offset_mesh_periods) <= z, "effects.tooth_fault.offset_mesh_periods", t.offset_mesh_periods,
          "|offset| <= z mesh periods of the " + which + " (" + std::to_string(z) + ")");
  if (t.peak_fraction) {
    if (t.window != FaultWindow::asymmetric)
      throw ConfigError("effects.tooth_fault.peak_fraction: applies only to effects.tooth_fault.window = \"asymmetric\"");
    require(*t.peak_fraction > 0 && *t.peak_fraction < 1, "effects.tooth_fault.peak_fraction", *t.peak_fraction,
            "0 < p < 1 of the window's width");
  }
  if (t.taper_fraction) {
    if (t.window != FaultWindow::asymmetric)
      throw ConfigError("effects.tooth_fault.taper_fraction: applies only to effects.tooth_fault.window = \"asymmetric\"");
    require(*t.taper_fraction >= 0 && *t.taper_fraction <= 1, "effects.tooth_fault.taper_fraction", *t.taper_fraction,
            "0 <= r <= 1 of each side of the peak");
  }
}

void validate_gear(const GearConfig& gear) {
  for (int i = 0; i < 2; ++i) {
    const std::string key = std::string("gear.teeth[") + char('0' + i) + "]";
    require(gear.teeth[i] >= 6 && gear.teeth[i] <= 1200, key, gear.teeth[i], "an integer in 6..1200");
    require(gear.inertia_kgm2[i] > 0 && std::isfinite(gear.inertia_kgm2[i]),
            std::string("gear.inertia_kgm2[") + char('0' + i) + "]", gear.inertia_kgm2[i], "> 0 kg m^2");
  }
  require(gear.module_mm > 0 && std::isfinite(gear.module_mm), "gear.module_mm", gear.module_mm, "> 0 mm");
  require(gear.pressure_angle_deg > 0 && gear.pressure_angle_deg < 45, "gear.pressure_angle_deg",
          gear.pressure_angle_deg, "0 < angle < 45 degrees");
  require(gear.face_width_mm > 0 && std::isfinite(gear.face_width_mm), "gear.face_width_mm", gear.face_width_mm,
          "> 0 mm");
  require(gear.addendum_coefficient > 0 && gear.addendum_coefficient <= 2, "gear.addendum_coefficient",
          gear.addendum_coefficient, "0 < h_a* <= 2");
  validate_profile_shift(gear);
}

void validate_mesh(const MeshConfig& m) {
  require(m.stiffness_N_per_m > 0 && std::isfinite(m.stiffness_N_per_m), "mesh.stiffness_N_per_m", m.stiffness_N_per_m,
          "> 0 N/m");
  if (m.equivalent_mass_kg)
    require(*m.equivalent_mass_kg > 0 && std::isfinite(*m.equivalent_mass_kg), "mesh.equivalent_mass_kg",
            *m.equivalent_mass_kg, "> 0 kg");
  require(m.stiffness_harmonics >= 0 && m.stiffness_harmonics <= 256, "mesh.stiffness_harmonics",
          m.stiffness_harmonics, "an integer in 0..256");
  require(m.half_backlash_m > 0 && std::isfinite(m.half_backlash_m), "mesh.half_backlash_m", m.half_backlash_m,
          "> 0 m");
  require(m.exponent > 0 && m.exponent <= 5, "mesh.exponent", m.exponent, "0 < n <= 5");
  require(m.damping_ratio >= 0 && m.damping_ratio <= 10, "mesh.damping_ratio", m.damping_ratio, "0 <= xi <= 10");
}

void validate_contact(const ContactConfig& k) {
  require(k.restitution_velocity_coefficient >= 0 && k.restitution_velocity_coefficient <= 1,
          "contact.restitution_velocity_coefficient", k.restitution_velocity_coefficient, "0 <= a <= 1");
  require(k.restitution_velocity_exponent > 0 && k.restitution_velocity_exponent <= 2,
          "contact.restitution_velocity_exponent", k.restitution_velocity_exponent, "0 < p <= 2");
  require(k.restitution > 0 && k.restitution <= 1, "contact.restitution", k.restitution, "0 < e <= 1");
  require(k.min_impact_velocity_m_per_s > 0 && std::isfinite(k.min_impact_velocity_m_per_s),
          "contact.min_impact_velocity_m_per_s", k.min_impact_velocity_m_per_s, "> 0 m/s");
  require(k.rate_regularization_m_per_s >= 0 && k.rate_regularization_m_per_s < 1, "contact.rate_regularization_m_per_s",
          k.rate_regularization_m_per_s, "0 <= v_reg < 1 m/s");

}

// Checks on what the gear and mesh keys imply together (natural frequency, contact ratio, ramps).
GearGeometry validate_geometry(const ModelConfig& c) {
  const GearGeometry g = compute_geometry(c);
  require(std::isfinite(g.natural_frequency_rad_s) && g.natural_frequency_rad_s > 0 &&
              g.natural_frequency_rad_s < 1e9,
          "natural frequency sqrt(k0/me) (from mesh.stiffness_N_per_m, mesh.equivalent_mass_kg)",
          g.natural_frequency_rad_s, "a finite angular frequency below 1e9 rad/s");
  require(g.contact_ratio > 1.0 && std::isfinite(g.contact_ratio), "contact ratio (from gear.*)", g.contact_ratio,
          "> 1 for continuous meshing (check gear.teeth, gear.addendum_coefficient, gear.pressure_angle_deg)");

  if (c.mesh.stiffness_wave == StiffnessWave::smoothed) {
    if (!c.mesh.transition_mesh_periods)
      throw ConfigError("mesh.transition_mesh_periods: required with mesh.stiffness_wave = \"smoothed\"");
    const double dmax = max_transition_mesh_periods(g.contact_ratio);
    require(*c.mesh.transition_mesh_periods >= 0 && *c.mesh.transition_mesh_periods <= dmax, "mesh.transition_mesh_periods",
            *c.mesh.transition_mesh_periods,
            "0 <= width <= min(eps - 1, 2 - eps) = " + format_number(dmax) + " mesh periods (the ramps must not overlap)");
  } else if (c.mesh.transition_mesh_periods) {
    throw ConfigError("mesh.transition_mesh_periods: applies only to mesh.stiffness_wave = \"smoothed\"");
  }

  return g;
}

void validate_te(const ModelConfig& c) {
  validate_gear_te(c.te);
  for (int i = 0; i < 4; ++i) finite("te.shaft_orders_rad", c.te.shaft_orders_rad[i]);
  for (int i = 0; i < 3; ++i) {
    finite("te.mesh_orders_rad", c.te.mesh_orders_rad[i]);
    finite("te.shaft_phases_rad", c.te.shaft_phases_rad[i]);
    finite("te.mesh_phases_rad", c.te.mesh_phases_rad[i]);
  }
  require(std::fabs(c.load.fluctuation) < 1, "load.fluctuation", c.load.fluctuation, "-1 < sigma < 1");

}

// Returns the runout amplitude (rad) that the static-TE gap check must allow for.
double validate_effects(const ModelConfig& c) {
  const auto& fx = c.effects;
  double extra_te = 0.0;
  if (fx.tooth_fault) validate_tooth_fault(*fx.tooth_fault, c.gear);
  if (fx.runout) {
    const auto& r = *fx.runout;
    // Up to z/2 of that shaft (64 at least): above z/2 an order aliases with the tooth pattern.
    const int z = c.gear.teeth[r.shaft == Shaft::pinion ? 0 : 1];
    const int max_order = std::max(64, z / 2);
    require(r.order >= 1 && r.order <= max_order, "effects.runout.order", r.order,
            "an integer order of the " + to_string(r.shaft) + " shaft in 1.." + std::to_string(max_order) + " (required)");
    require(r.amplitude_rad >= 0 && std::isfinite(r.amplitude_rad), "effects.runout.amplitude_rad", r.amplitude_rad,
            ">= 0 rad (required)");
    finite("effects.runout.phase_rad", r.phase_rad);
    extra_te = r.amplitude_rad;
  }
  if (fx.torque_ripple) {
    const auto& r = *fx.torque_ripple;
    if (r.frequency_hz.has_value() == r.order.has_value())
      throw ConfigError("effects.torque_ripple: give exactly one of frequency_hz and order");
    if (r.frequency_hz)
      require(*r.frequency_hz > 0 && std::isfinite(*r.frequency_hz), "effects.torque_ripple.frequency_hz",
              *r.frequency_hz, "> 0 Hz");
    if (r.order)
      require(*r.order > 0 && *r.order <= 1000, "effects.torque_ripple.order", *r.order, "0 < order <= 1000");
    require(r.amplitude >= 0 && r.amplitude < 1, "effects.torque_ripple.amplitude", r.amplitude,
            "0 <= amplitude < 1 of the torque (required)");
    finite("effects.torque_ripple.phase_rad", r.phase_rad);
    if (r.location == RippleLocation::motor && !fx.shaft_compliance)
      throw ConfigError("effects.torque_ripple.location = \"motor\": needs effects.shaft_compliance (without it the "
                        "motor and the pinion are one rigid body; use \"pinion\")");
  }
  if (fx.shaft_compliance) {
    const auto& s = *fx.shaft_compliance;
    require(s.frequency_hz > 0 && std::isfinite(s.frequency_hz), "effects.shaft_compliance.frequency_hz", s.frequency_hz,
            "> 0 Hz (required)");
    require(s.inertia_ratio > 0 && std::isfinite(s.inertia_ratio), "effects.shaft_compliance.inertia_ratio",
            s.inertia_ratio, "> 0 (required)");
    require(s.damping_ratio >= 0 && s.damping_ratio <= 10, "effects.shaft_compliance.damping_ratio", s.damping_ratio,
            "0 <= zeta <= 10");
  }

  return extra_te;
}

void validate_te_gap(const ModelConfig& c, const GearGeometry& g, double extra_te) {
  // The TE must not close the backlash in the gap reading: b(t) = 1 + Rb1 e_s / B > 0 always.
  if (c.te.combine == TeCombine::gap) {
    double worst = c.te.shaft_orders_rad[0] - extra_te;
    for (int i = 1; i < 4; ++i) worst -= std::fabs(c.te.shaft_orders_rad[i]);
    for (int i = 0; i < 3; ++i) worst -= std::fabs(c.te.mesh_orders_rad[i]);
    for (double h : c.te.gear_orders_rad) worst -= std::fabs(h);
    const double bmin = 1.0 + g.base_radius_m[0] * worst / c.mesh.half_backlash_m;
    if (!(bmin > 0))
      throw ConfigError("te.shaft_orders_rad / te.mesh_orders_rad / te.gear_orders_rad: the static TE can close the backlash (lowest gap b = " +
                        format_number(bmin) + " of mesh.half_backlash_m); expected b > 0 with te.combine = \"gap\"");
  }
}

}  // namespace

void validate(const ModelConfig& c) {
  validate_gear(c.gear);
  validate_mesh(c.mesh);
  validate_contact(c.contact);
  const GearGeometry g = validate_geometry(c);
  validate_te(c);
  const double extra_te = validate_effects(c);
  validate_te_gap(c, g, extra_te);
}

}  // namespace gearcore
