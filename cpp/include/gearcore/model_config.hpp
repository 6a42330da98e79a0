#pragma once
// The user-facing description of a gear pair, in physical units, mirroring the model TOML
// (MODEL.md §9, effects of DATA.md). Defaults are the chen2014 preset.
#include <array>
#include <optional>
#include <string>

namespace gearcore {

enum class ViscousMode { always, mesh_only };
enum class ContactLawKind { hunt_crossley, kelvin_voigt, lankarani_nikravesh, flores, gonthier };
enum class DampingVelocity { continuous, impact };
enum class TeCombine { gap, shift };

struct GearConfig {
  std::array<int, 2> teeth{61, 61};  // [pinion (driving), gear]
  double module_mm = 4.0;
  double pressure_angle_deg = 20.0;
  double face_width_mm = 40.0;
  double addendum_coefficient = 1.0;
  std::array<double, 2> inertia_kgm2{107.3344e-3, 108.9025e-3};
};

struct MeshConfig {
  double stiffness_N_per_m = 9.9455e8;
  std::optional<double> equivalent_mass_kg = 4.1167;  // empty: derived from the inertias
  int stiffness_harmonics = 10;
  double half_backlash_m = 0.7337e-3 / 2.0;
  double exponent = 1.5;
  double damping_ratio = 0.07;
  ViscousMode viscous = ViscousMode::always;
};

struct ContactConfig {
  ContactLawKind law = ContactLawKind::hunt_crossley;
  DampingVelocity damping_velocity = DampingVelocity::continuous;
  // Seed restitution law e(v) = 1 - a v^p, v in m/s (eq 7), used by hunt_crossley.
  double restitution_velocity_coefficient = 0.022;
  double restitution_velocity_exponent = 0.36;
  // Constant coefficient of restitution for the other laws.
  double restitution = 0.8;
  // Floor on the impact velocity v- in `impact` mode: D ~ 1/v- diverges for grazing entries.
  double min_impact_velocity_m_per_s = 1e-3;
  // In `continuous` mode D(|v|) v ~ |v|^0.36 sign(v) has an infinite slope at v = 0, which makes the
  // ODE non-Lipschitz there; below this rate (m/s) the product is continued linearly. 0: exact seed law.
  double rate_regularization_m_per_s = 1e-5;
};

struct TeConfig {
  TeCombine combine = TeCombine::gap;
  std::array<double, 4> shaft_orders_rad{-2.9003e-4, -8.4644e-4, 0.2553e-4, 0.1511e-4};
  std::array<double, 3> mesh_orders_rad{7.9473e-6, 1.9474e-6, 1.5414e-6};
  std::array<double, 3> shaft_phases_rad{0.0, 0.0, 0.0};
  std::array<double, 3> mesh_phases_rad{0.0, 0.0, 0.0};
};

struct LoadConfig {
  double fluctuation = 0.0;  // sigma of eq 23
};

// --- effect catalogue (DATA.md); each absent unless its table is given ---

// Stiffness loss while one pinion tooth meshes: k -> k (1 - depth w(s)), with s the mesh periods
// since tooth `tooth` entered the mesh and w(s) = sin^2(pi s / width) on 0 <= s <= width.
struct ToothFaultConfig {
  int tooth = -1;
  double depth = -1.0;
  std::optional<double> width_mesh_periods;  // empty: the contact ratio (one tooth's whole pass)
};

// Extra static-TE component h sin(order * theta1 + phase) on the pinion.
struct RunoutConfig {
  int order = 0;
  double amplitude_rad = -1.0;
  double phase_rad = 0.0;
};

// Drive-torque fluctuation T1 (1 + amplitude sin(2 pi f t + phase)), f fixed in Hz or an order of f1.
struct TorqueRippleConfig {
  std::optional<double> frequency_hz;
  std::optional<double> order;
  double amplitude = -1.0;
  double phase_rad = 0.0;
};

// Motor inertia inertia_ratio * I1 behind a flexible shaft. frequency_hz is the motor–pinion mode
// with the mesh open: f = sqrt(ks (1/I0 + 1/I1)) / (2 pi).
struct ShaftComplianceConfig {
  double frequency_hz = -1.0;
  double inertia_ratio = -1.0;
  double damping_ratio = 0.02;
};

struct EffectsConfig {
  std::optional<ToothFaultConfig> tooth_fault;
  std::optional<RunoutConfig> runout;
  std::optional<TorqueRippleConfig> torque_ripple;
  std::optional<ShaftComplianceConfig> shaft_compliance;
};

struct ModelConfig {
  std::string name = "chen2014";
  GearConfig gear;
  MeshConfig mesh;
  ContactConfig contact;
  TeConfig te;
  LoadConfig load;
  EffectsConfig effects;
};

// Throws ConfigError naming the first key out of range (all ranges of MODEL.md / DATA.md).
void validate(const ModelConfig& config);

// The names the TOML uses for the enumerations.
std::string to_string(ViscousMode v);
std::string to_string(ContactLawKind v);
std::string to_string(DampingVelocity v);
std::string to_string(TeCombine v);

}  // namespace gearcore
