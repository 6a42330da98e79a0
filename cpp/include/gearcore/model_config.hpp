#pragma once
// The user-facing description of a gear pair, in physical units, mirroring the model TOML
// (docs/model.md §13; effects: docs/model.md §11). Defaults are the chen2014 preset.
#include <array>
#include <optional>
#include <string>
#include <vector>

namespace gearcore {

enum class ViscousMode { always, mesh_only };
enum class ContactLawKind { hunt_crossley, kelvin_voigt, lankarani_nikravesh, flores, gonthier };
enum class DampingVelocity { continuous, impact };
enum class TeCombine { gap, shift };
enum class StiffnessWave { rectangular, smoothed };
enum class Shaft { pinion, gear };
enum class FaultWindow { sin2, rectangular, triangular, asymmetric };
enum class RippleLocation { pinion, motor };

struct GearConfig {
  std::array<int, 2> teeth{61, 61};  // [pinion (driving), gear]
  double module_mm = 4.0;
  double pressure_angle_deg = 20.0;
  double face_width_mm = 40.0;
  double addendum_coefficient = 1.0;
  // Profile shift coefficients [x1, x2]: tip radii r + m (h_a* + x), operating pressure angle from
  // inv(alpha_w) = inv(alpha) + 2 tan(alpha) (x1 + x2) / (z1 + z2), no tip shortening.
  std::array<double, 2> profile_shift{0.0, 0.0};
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
  // rectangular: eq 22's series of the one/two-pair wave; smoothed: the same wave with linear ramps
  // of transition_mesh_periods centred on each change of the number of pairs (a trapezoid).
  StiffnessWave stiffness_wave = StiffnessWave::rectangular;
  std::optional<double> transition_mesh_periods;  // required with smoothed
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
  // Gear-shaft orders 1..K: sum_k h_k sin(k theta2 + phi_k), rad on the pinion like the pinion TE,
  // theta2 = gear_angle_at_marker_rad + (z1/z2) theta1 (the gear's angle, its own rotation positive).
  std::vector<double> gear_orders_rad;
  std::vector<double> gear_phases_rad;  // empty: all 0; else as long as gear_orders_rad
  // The gear's angle at t = 0 (the pinion's marker); references every gear-side phase and tooth.
  double gear_angle_at_marker_rad = 0.0;
};

struct LoadConfig {
  double fluctuation = 0.0;  // sigma of eq 23
};

// --- effect catalogue (docs/data-format.md §7); each absent unless its table is given ---

// Stiffness loss while one tooth of `shaft` meshes: k -> k (1 - depth w(u)), u = (s - offset) / width,
// s the mesh periods since the tooth entered the mesh, w(u) on 0 <= u < 1 (0 elsewhere):
//   sin2        sin^2(pi u)
//   rectangular 1
//   triangular  1 - |2u - 1|
//   asymmetric  sin^2(pi u / (2p)) for u < p, cos^2(pi (u - p) / (2 (1 - p))) after: a drop within
//               p of the width and a slower recovery (p = peak_fraction; p = 1/2 is sin2). With
//               taper_fraction r < 1 the drop takes r p of the width and the recovery r (1 - p), the
//               loss full in between: r = 0 is the rectangular window, r = 1 the above (a family
//               that holds sin2, rectangular and skewed or flat-topped shapes between them).
struct ToothFaultConfig {
  int tooth = -1;
  double depth = -1.0;
  std::optional<double> width_mesh_periods;  // empty: the contact ratio (one tooth's whole pass)
  Shaft shaft = Shaft::pinion;
  FaultWindow window = FaultWindow::sin2;
  double offset_mesh_periods = 0.0;
  std::optional<double> peak_fraction;  // asymmetric only; empty: 0.2
  std::optional<double> taper_fraction;  // asymmetric only; empty: 1
};

// Extra static-TE component h sin(order * theta + phase) on the pinion (rad), theta the angle of
// `shaft` (the gear's: gear_angle_at_marker_rad + (z1/z2) theta1).
struct RunoutConfig {
  int order = 0;
  double amplitude_rad = -1.0;
  double phase_rad = 0.0;
  Shaft shaft = Shaft::pinion;
};

// Drive-torque fluctuation T1 (1 + amplitude sin(2 pi f t + phase)), f fixed in Hz or an order of f1.
struct TorqueRippleConfig {
  std::optional<double> frequency_hz;
  std::optional<double> order;
  double amplitude = -1.0;
  double phase_rad = 0.0;
  // Where the ripple torque acts; empty: the pinion without shaft compliance, the motor with it.
  std::optional<RippleLocation> location;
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

// Throws ConfigError naming the first key out of range (all ranges of docs/model.md §13).
void validate(const ModelConfig& config);

// The names the TOML uses for the enumerations.
std::string to_string(ViscousMode v);
std::string to_string(ContactLawKind v);
std::string to_string(DampingVelocity v);
std::string to_string(TeCombine v);
std::string to_string(StiffnessWave v);
std::string to_string(Shaft v);
std::string to_string(FaultWindow v);
std::string to_string(RippleLocation v);

// The largest transition width of the smoothed stiffness wave for contact ratio eps: the ramps
// must not overlap, min(eps - 1, 2 - eps) mesh periods.
double max_transition_mesh_periods(double contact_ratio);

}  // namespace gearcore
