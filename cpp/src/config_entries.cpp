#include "gearcore/config_entries.hpp"

#include <cmath>
#include <functional>
#include <map>
#include <optional>

#include "gearcore/errors.hpp"

namespace gearcore {

ConfigValue ConfigValue::of_number(double v) { ConfigValue c; c.kind = Kind::number; c.number = v; return c; }
ConfigValue ConfigValue::of_integer(long long v) { ConfigValue c; c.kind = Kind::integer; c.integer = v; c.number = static_cast<double>(v); return c; }
ConfigValue ConfigValue::of_text(std::string v) { ConfigValue c; c.kind = Kind::text; c.text = std::move(v); return c; }
ConfigValue ConfigValue::of_bool(bool v) { ConfigValue c; c.kind = Kind::boolean; c.boolean = v; return c; }
ConfigValue ConfigValue::of_list(std::vector<double> v, bool ints) {
  ConfigValue c; c.kind = Kind::number_list; c.list = std::move(v); c.list_all_integers = ints; return c;
}

std::string ConfigValue::describe() const {
  switch (kind) {
    case Kind::number: return format_number(number);
    case Kind::integer: return std::to_string(integer);
    case Kind::text: return "\"" + text + "\"";
    case Kind::boolean: return boolean ? "true" : "false";
    case Kind::number_list: {
      std::string s = "[";
      for (std::size_t i = 0; i < list.size(); ++i) s += (i ? ", " : "") + format_number(list[i]);
      return s + "]";
    }
  }
  return "?";
}

namespace {

[[noreturn]] void type_error(const std::string& key, const std::string& expected, const ConfigValue& v) {
  throw ConfigError(key + ": expected " + expected + ", got " + v.describe());
}

double as_number(const std::string& key, const ConfigValue& v) {
  if (v.kind != ConfigValue::Kind::number && v.kind != ConfigValue::Kind::integer) type_error(key, "a number", v);
  if (!std::isfinite(v.number)) type_error(key, "a finite number", v);
  return v.number;
}

int as_integer(const std::string& key, const ConfigValue& v) {
  if (v.kind != ConfigValue::Kind::integer) type_error(key, "an integer", v);
  if (v.integer < -1000000000LL || v.integer > 1000000000LL) type_error(key, "an integer of reasonable size", v);
  return static_cast<int>(v.integer);
}

template <std::size_t N>
std::array<double, N> as_list(const std::string& key, const ConfigValue& v) {
  const std::string expected = "a list of " + std::to_string(N) + " numbers";
  if (v.kind != ConfigValue::Kind::number_list || v.list.size() != N) type_error(key, expected, v);
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) {
    if (!std::isfinite(v.list[i])) type_error(key, expected + " (finite)", v);
    out[i] = v.list[i];
  }
  return out;
}

std::array<int, 2> as_int_pair(const std::string& key, const ConfigValue& v) {
  if (v.kind != ConfigValue::Kind::number_list || v.list.size() != 2 || !v.list_all_integers)
    type_error(key, "a list of 2 integers", v);
  for (double d : v.list)
    if (std::fabs(d) > 1e9) type_error(key, "a list of 2 integers of reasonable size", v);
  return {static_cast<int>(v.list[0]), static_cast<int>(v.list[1])};
}

template <class E>
E as_enum(const std::string& key, const ConfigValue& v, const std::vector<std::pair<std::string, E>>& options) {
  std::string names;
  for (const auto& [n, e] : options) names += (names.empty() ? "" : ", ") + ("\"" + n + "\"");
  if (v.kind != ConfigValue::Kind::text) type_error(key, "one of " + names, v);
  for (const auto& [n, e] : options)
    if (n == v.text) return e;
  type_error(key, "one of " + names, v);
}

const std::vector<std::pair<std::string, ViscousMode>> kViscous{{"always", ViscousMode::always},
                                                                {"mesh_only", ViscousMode::mesh_only}};
const std::vector<std::pair<std::string, ContactLawKind>> kLaws{
    {"hunt_crossley", ContactLawKind::hunt_crossley},
    {"kelvin_voigt", ContactLawKind::kelvin_voigt},
    {"lankarani_nikravesh", ContactLawKind::lankarani_nikravesh},
    {"flores", ContactLawKind::flores},
    {"gonthier", ContactLawKind::gonthier}};
const std::vector<std::pair<std::string, DampingVelocity>> kDampingVelocity{
    {"continuous", DampingVelocity::continuous}, {"impact", DampingVelocity::impact}};
const std::vector<std::pair<std::string, TeCombine>> kCombine{{"gap", TeCombine::gap}, {"shift", TeCombine::shift}};

ConfigValue list_value(const double* p, std::size_t n) { return ConfigValue::of_list(std::vector<double>(p, p + n), false); }

struct Entry {
  ConfigKeyInfo info;
  std::function<void(ModelConfig&, const ConfigValue&)> set;
  std::function<std::optional<ConfigValue>(const ModelConfig&)> get;
  std::function<void(ModelConfig&)> unset;  // empty: required key
};

template <class T>
T& ensure(std::optional<T>& o) {
  if (!o) o.emplace();
  return *o;
}


const std::vector<std::pair<std::string, StiffnessWave>> kWave{{"rectangular", StiffnessWave::rectangular},
                                                               {"smoothed", StiffnessWave::smoothed}};
const std::vector<std::pair<std::string, Shaft>> kShaft{{"pinion", Shaft::pinion}, {"gear", Shaft::gear}};
const std::vector<std::pair<std::string, FaultWindow>> kWindow{{"sin2", FaultWindow::sin2},
                                                               {"rectangular", FaultWindow::rectangular},
                                                               {"triangular", FaultWindow::triangular},
                                                               {"asymmetric", FaultWindow::asymmetric}};
const std::vector<std::pair<std::string, RippleLocation>> kLocation{{"pinion", RippleLocation::pinion},
                                                                    {"motor", RippleLocation::motor}};

template <class E>
std::string option_names(const std::vector<std::pair<std::string, E>>& options) {
  std::string names;
  for (const auto& kv : options) names += (names.empty() ? "\"" : ", \"") + kv.first + "\"";
  return names;
}

std::vector<double> as_number_vector(const std::string& key, const ConfigValue& v) {
  if (v.kind != ConfigValue::Kind::number_list) type_error(key, "a list of numbers", v);
  for (double d : v.list)
    if (!std::isfinite(d)) type_error(key, "a list of finite numbers", v);
  return v.list;
}

// The keys added with profile shift, gear-side TE and the wave and fault variants. Each is written
// out only when it differs from its default, so models without them keep their entries.
void add_gear_keys(std::vector<Entry>& e) {
  e.push_back({{"gear.profile_shift", "number[2]", "[-1, 1.5] each (default [0, 0])",
                "profile shift coefficients [x1, x2]; tip radii r + m (h_a* + x), operating pressure angle "
                "inv(aw) = inv(a) + 2 tan(a) (x1 + x2)/(z1 + z2)"},
               [](ModelConfig& c, const ConfigValue& v) { c.gear.profile_shift = as_list<2>("gear.profile_shift", v); },
               [](const ModelConfig& c) -> std::optional<ConfigValue> {
                 if (c.gear.profile_shift[0] == 0.0 && c.gear.profile_shift[1] == 0.0) return std::nullopt;
                 return list_value(c.gear.profile_shift.data(), 2);
               },
               [](ModelConfig& c) { c.gear.profile_shift = {0.0, 0.0}; }});
}

void add_mesh_wave_keys(std::vector<Entry>& e) {
  e.push_back({{"mesh.stiffness_wave", "string", option_names(kWave) + " (default \"rectangular\")",
                "wave the stiffness series approximates: eq 22's rectangle, or a trapezoid with linear ramps"},
               [](ModelConfig& c, const ConfigValue& v) { c.mesh.stiffness_wave = as_enum("mesh.stiffness_wave", v, kWave); },
               [](const ModelConfig& c) -> std::optional<ConfigValue> {
                 if (c.mesh.stiffness_wave == StiffnessWave::rectangular) return std::nullopt;
                 return ConfigValue::of_text(to_string(c.mesh.stiffness_wave));
               },
               [](ModelConfig& c) { c.mesh.stiffness_wave = StiffnessWave::rectangular; }});
  e.push_back({{"mesh.transition_mesh_periods", "number", "[0, min(eps - 1, 2 - eps)] (with smoothed)",
                "width of each ramp between one and two tooth pairs, mesh periods"},
               [](ModelConfig& c, const ConfigValue& v) {
                 c.mesh.transition_mesh_periods = as_number("mesh.transition_mesh_periods", v);
               },
               [](const ModelConfig& c) -> std::optional<ConfigValue> {
                 if (!c.mesh.transition_mesh_periods) return std::nullopt;
                 return ConfigValue::of_number(*c.mesh.transition_mesh_periods);
               },
               [](ModelConfig& c) { c.mesh.transition_mesh_periods.reset(); }});
}

void add_gear_te_keys(std::vector<Entry>& e) {
  auto vec = [&](const std::string& key, const std::string& doc, std::vector<double> TeConfig::*field) {
    e.push_back({{key, "number[K]", "finite, K <= 64 (default [])", doc},
                 [key, field](ModelConfig& c, const ConfigValue& v) { c.te.*field = as_number_vector(key, v); },
                 [field](const ModelConfig& c) -> std::optional<ConfigValue> {
                   if ((c.te.*field).empty()) return std::nullopt;
                   return list_value((c.te.*field).data(), (c.te.*field).size());
                 },
                 [field](ModelConfig& c) { (c.te.*field).clear(); }});
  };
  vec("te.gear_orders_rad", "static TE h_k sin(k theta2 + phi_k) at gear-shaft orders k = 1..K, rad on the pinion",
      &TeConfig::gear_orders_rad);
  vec("te.gear_phases_rad", "phases phi_k of the gear orders, rad (default all 0)", &TeConfig::gear_phases_rad);
  e.push_back({{"te.gear_angle_at_marker_rad", "number", "finite (default 0)",
                "gear angle theta2 at t = 0 (the pinion marker), rad: references gear-side phases and teeth"},
               [](ModelConfig& c, const ConfigValue& v) {
                 c.te.gear_angle_at_marker_rad = as_number("te.gear_angle_at_marker_rad", v);
               },
               [](const ModelConfig& c) -> std::optional<ConfigValue> {
                 if (c.te.gear_angle_at_marker_rad == 0.0) return std::nullopt;
                 return ConfigValue::of_number(c.te.gear_angle_at_marker_rad);
               },
               [](ModelConfig& c) { c.te.gear_angle_at_marker_rad = 0.0; }});
}

// An enumeration inside an effect table, written out only when it differs from `def`.
template <class T, class E>
Entry table_enum(const std::string& key, const std::string& doc, std::optional<T> EffectsConfig::*table, E T::*field,
                 E def, const std::vector<std::pair<std::string, E>>& options) {
  return {{key, "string", option_names(options) + " (default \"" + to_string(def) + "\")", doc},
          [=](ModelConfig& c, const ConfigValue& v) { ensure(c.effects.*table).*field = as_enum(key, v, options); },
          [=](const ModelConfig& c) -> std::optional<ConfigValue> {
            const auto& t = c.effects.*table;
            if (!t || (*t).*field == def) return std::nullopt;
            return ConfigValue::of_text(to_string((*t).*field));
          },
          [=](ModelConfig& c) {
            if (auto& t = c.effects.*table) (*t).*field = def;
          }};
}

// An optional number inside an effect table, written out only when it is set.
template <class T>
Entry table_optional(const std::string& key, const std::string& allowed, const std::string& doc,
                     std::optional<T> EffectsConfig::*table, std::optional<double> T::*field) {
  return {{key, "number", allowed, doc},
          [=](ModelConfig& c, const ConfigValue& v) { ensure(c.effects.*table).*field = as_number(key, v); },
          [=](const ModelConfig& c) -> std::optional<ConfigValue> {
            const auto& t = c.effects.*table;
            if (!t || !((*t).*field)) return std::nullopt;
            return ConfigValue::of_number(*((*t).*field));
          },
          [=](ModelConfig& c) {
            if (auto& t = c.effects.*table) ((*t).*field).reset();
          }};
}

void add_effect_variant_keys(std::vector<Entry>& e) {
  using EC = EffectsConfig;
  e.push_back(table_enum("effects.tooth_fault.shaft", "the gear whose tooth is faulty (teeth numbered on it)",
                         &EC::tooth_fault, &ToothFaultConfig::shaft, Shaft::pinion, kShaft));
  e.push_back(table_enum("effects.tooth_fault.window",
                         "shape w(u) of the stiffness loss over its width (u = 0..1): sin2 sin^2(pi u), rectangular 1, "
                         "triangular 1 - |2u - 1|, asymmetric a fast drop and a slower recovery",
                         &EC::tooth_fault, &ToothFaultConfig::window, FaultWindow::sin2, kWindow));
  e.push_back({{"effects.tooth_fault.offset_mesh_periods", "number", "|offset| <= z (default 0)",
                "start of the window after the tooth enters the mesh, mesh periods"},
               [](ModelConfig& c, const ConfigValue& v) {
                 ensure(c.effects.tooth_fault).offset_mesh_periods = as_number("effects.tooth_fault.offset_mesh_periods", v);
               },
               [](const ModelConfig& c) -> std::optional<ConfigValue> {
                 const auto& t = c.effects.tooth_fault;
                 if (!t || t->offset_mesh_periods == 0.0) return std::nullopt;
                 return ConfigValue::of_number(t->offset_mesh_periods);
               },
               [](ModelConfig& c) {
                 if (c.effects.tooth_fault) c.effects.tooth_fault->offset_mesh_periods = 0.0;
               }});
  e.push_back(table_optional("effects.tooth_fault.peak_fraction", "(0, 1) (asymmetric only, default 0.2)",
                             "asymmetric window: fraction of the width at which the loss peaks", &EC::tooth_fault,
                             &ToothFaultConfig::peak_fraction));
  e.push_back(table_optional("effects.tooth_fault.taper_fraction", "[0, 1] (asymmetric only, default 1)",
                             "asymmetric window: share of each side of the peak over which the loss rises and falls "
                             "(0: rectangular)",
                             &EC::tooth_fault, &ToothFaultConfig::taper_fraction));
  e.push_back(table_enum("effects.runout.shaft", "the shaft whose revolutions the order counts", &EC::runout,
                         &RunoutConfig::shaft, Shaft::pinion, kShaft));
  e.push_back({{"effects.torque_ripple.location", "string", option_names(kLocation) + " (\"motor\" needs shaft_compliance)",
                "inertia the ripple torque acts on (default: the pinion, the motor with shaft_compliance)"},
               [](ModelConfig& c, const ConfigValue& v) {
                 ensure(c.effects.torque_ripple).location = as_enum("effects.torque_ripple.location", v, kLocation);
               },
               [](const ModelConfig& c) -> std::optional<ConfigValue> {
                 const auto& t = c.effects.torque_ripple;
                 if (!t || !t->location) return std::nullopt;
                 return ConfigValue::of_text(to_string(*t->location));
               },
               [](ModelConfig& c) {
                 if (c.effects.torque_ripple) c.effects.torque_ripple->location.reset();
               }});
}

std::vector<Entry> make_entries() {
  std::vector<Entry> e;
  using V = ConfigValue;
  using O = std::optional<ConfigValue>;
  auto num = [&](std::string key, std::string allowed, std::string doc, std::function<double&(ModelConfig&)> ref) {
    e.push_back({{key, "number", allowed, doc},
                 [key, ref](ModelConfig& c, const V& v) { ref(c) = as_number(key, v); },
                 [ref](const ModelConfig& c) -> O { return V::of_number(ref(const_cast<ModelConfig&>(c))); },
                 {}});
  };
  auto integer = [&](std::string key, std::string allowed, std::string doc, std::function<int&(ModelConfig&)> ref) {
    e.push_back({{key, "integer", allowed, doc},
                 [key, ref](ModelConfig& c, const V& v) { ref(c) = as_integer(key, v); },
                 [ref](const ModelConfig& c) -> O { return V::of_integer(ref(const_cast<ModelConfig&>(c))); },
                 {}});
  };

  e.push_back({{"name", "string", "any text", "name of the gear pair"},
               [](ModelConfig& c, const V& v) {
                 if (v.kind != V::Kind::text) type_error("name", "a string", v);
                 c.name = v.text;
               },
               [](const ModelConfig& c) -> O { return V::of_text(c.name); },
               {}});
  e.push_back({{"gear.teeth", "integer[2]", "6..1200 each", "teeth [pinion (driving), gear]"},
               [](ModelConfig& c, const V& v) { c.gear.teeth = as_int_pair("gear.teeth", v); },
               [](const ModelConfig& c) -> O {
                 return V::of_list({double(c.gear.teeth[0]), double(c.gear.teeth[1])}, true);
               },
               {}});
  num("gear.module_mm", "> 0", "module m, mm", [](ModelConfig& c) -> double& { return c.gear.module_mm; });
  num("gear.pressure_angle_deg", "(0, 45)", "pressure angle, degrees",
      [](ModelConfig& c) -> double& { return c.gear.pressure_angle_deg; });
  num("gear.face_width_mm", "> 0", "face width, mm", [](ModelConfig& c) -> double& { return c.gear.face_width_mm; });
  num("gear.addendum_coefficient", "(0, 2]", "addendum / module on both gears",
      [](ModelConfig& c) -> double& { return c.gear.addendum_coefficient; });
  add_gear_keys(e);
  e.push_back({{"gear.inertia_kgm2", "number[2]", "> 0 each", "polar inertias [pinion, gear], kg m^2"},
               [](ModelConfig& c, const V& v) { c.gear.inertia_kgm2 = as_list<2>("gear.inertia_kgm2", v); },
               [](const ModelConfig& c) -> O { return list_value(c.gear.inertia_kgm2.data(), 2); },
               {}});

  num("mesh.stiffness_N_per_m", "> 0", "mean mesh stiffness k0, N/m",
      [](ModelConfig& c) -> double& { return c.mesh.stiffness_N_per_m; });
  e.push_back({{"mesh.equivalent_mass_kg", "number", "> 0 (omit to derive from the inertias)",
                "equivalent mass me, kg"},
               [](ModelConfig& c, const V& v) { c.mesh.equivalent_mass_kg = as_number("mesh.equivalent_mass_kg", v); },
               [](const ModelConfig& c) -> O {
                 if (!c.mesh.equivalent_mass_kg) return std::nullopt;
                 return V::of_number(*c.mesh.equivalent_mass_kg);
               },
               [](ModelConfig& c) { c.mesh.equivalent_mass_kg.reset(); }});
  integer("mesh.stiffness_harmonics", "0..256", "harmonics Nh of the stiffness series",
          [](ModelConfig& c) -> int& { return c.mesh.stiffness_harmonics; });
  num("mesh.half_backlash_m", "> 0", "half backlash B, m", [](ModelConfig& c) -> double& { return c.mesh.half_backlash_m; });
  num("mesh.exponent", "(0, 5]", "contact force exponent n", [](ModelConfig& c) -> double& { return c.mesh.exponent; });
  num("mesh.damping_ratio", "[0, 10]", "viscous damping ratio xi",
      [](ModelConfig& c) -> double& { return c.mesh.damping_ratio; });
  e.push_back({{"mesh.viscous", "string", "\"always\", \"mesh_only\"", "when the viscous term 2 xi x' acts"},
               [](ModelConfig& c, const V& v) { c.mesh.viscous = as_enum("mesh.viscous", v, kViscous); },
               [](const ModelConfig& c) -> O { return V::of_text(to_string(c.mesh.viscous)); },
               {}});
  add_mesh_wave_keys(e);

  e.push_back({{"contact.law", "string",
                "\"hunt_crossley\", \"kelvin_voigt\", \"lankarani_nikravesh\", \"flores\", \"gonthier\"",
                "contact damping law"},
               [](ModelConfig& c, const V& v) { c.contact.law = as_enum("contact.law", v, kLaws); },
               [](const ModelConfig& c) -> O { return V::of_text(to_string(c.contact.law)); },
               {}});
  e.push_back({{"contact.damping_velocity", "string", "\"continuous\", \"impact\"",
                "v- in D(v-): the running penetration rate or the rate at contact entry"},
               [](ModelConfig& c, const V& v) {
                 c.contact.damping_velocity = as_enum("contact.damping_velocity", v, kDampingVelocity);
               },
               [](const ModelConfig& c) -> O { return V::of_text(to_string(c.contact.damping_velocity)); },
               {}});
  num("contact.restitution_velocity_coefficient", "[0, 1]", "a of the seed law e = 1 - a v^p (v in m/s)",
      [](ModelConfig& c) -> double& { return c.contact.restitution_velocity_coefficient; });
  num("contact.restitution_velocity_exponent", "(0, 2]", "p of the seed law e = 1 - a v^p",
      [](ModelConfig& c) -> double& { return c.contact.restitution_velocity_exponent; });
  num("contact.restitution", "(0, 1]", "constant restitution e of the other laws",
      [](ModelConfig& c) -> double& { return c.contact.restitution; });
  num("contact.min_impact_velocity_m_per_s", "> 0", "floor on v- in impact mode, m/s",
      [](ModelConfig& c) -> double& { return c.contact.min_impact_velocity_m_per_s; });
  num("contact.rate_regularization_m_per_s", ">= 0", "continuous mode: D v is linear below this rate, m/s (0: exact)",
      [](ModelConfig& c) -> double& { return c.contact.rate_regularization_m_per_s; });

  e.push_back({{"te.combine", "string", "\"gap\", \"shift\"", "static TE widens the gap (eq 27) or shifts both flanks"},
               [](ModelConfig& c, const V& v) { c.te.combine = as_enum("te.combine", v, kCombine); },
               [](const ModelConfig& c) -> O { return V::of_text(to_string(c.te.combine)); },
               {}});
  e.push_back({{"te.shaft_orders_rad", "number[4]", "finite", "static TE h0..h3 at shaft orders 0..3, rad"},
               [](ModelConfig& c, const V& v) { c.te.shaft_orders_rad = as_list<4>("te.shaft_orders_rad", v); },
               [](const ModelConfig& c) -> O { return list_value(c.te.shaft_orders_rad.data(), 4); },
               {}});
  e.push_back({{"te.mesh_orders_rad", "number[3]", "finite", "static TE h4..h6 at mesh orders 1..3, rad"},
               [](ModelConfig& c, const V& v) { c.te.mesh_orders_rad = as_list<3>("te.mesh_orders_rad", v); },
               [](const ModelConfig& c) -> O { return list_value(c.te.mesh_orders_rad.data(), 3); },
               {}});
  e.push_back({{"te.shaft_phases_rad", "number[3]", "finite", "phases of shaft orders 1..3, rad"},
               [](ModelConfig& c, const V& v) { c.te.shaft_phases_rad = as_list<3>("te.shaft_phases_rad", v); },
               [](const ModelConfig& c) -> O { return list_value(c.te.shaft_phases_rad.data(), 3); },
               {}});
  e.push_back({{"te.mesh_phases_rad", "number[3]", "finite", "phases of mesh orders 1..3, rad"},
               [](ModelConfig& c, const V& v) { c.te.mesh_phases_rad = as_list<3>("te.mesh_phases_rad", v); },
               [](const ModelConfig& c) -> O { return list_value(c.te.mesh_phases_rad.data(), 3); },
               {}});
  add_gear_te_keys(e);
  num("load.fluctuation", "(-1, 1)", "load fluctuation sigma of eq 23",
      [](ModelConfig& c) -> double& { return c.load.fluctuation; });

  // --- effects: setting any key of a table switches the effect on ---
  auto opt_num = [&](std::string key, std::string allowed, std::string doc, auto table, auto field) {
    e.push_back({{key, "number", allowed, doc},
                 [key, table, field](ModelConfig& c, const V& v) { field(ensure(table(c))) = as_number(key, v); },
                 [table, field](const ModelConfig& c) -> O {
                   auto& t = table(const_cast<ModelConfig&>(c));
                   if (!t) return std::nullopt;
                   return V::of_number(field(*t));
                 },
                 [table](ModelConfig& c) { table(c).reset(); }});
  };
  auto opt_optnum = [&](std::string key, std::string allowed, std::string doc, auto table, auto field) {
    e.push_back({{key, "number", allowed, doc},
                 [key, table, field](ModelConfig& c, const V& v) { field(ensure(table(c))) = as_number(key, v); },
                 [table, field](const ModelConfig& c) -> O {
                   auto& t = table(const_cast<ModelConfig&>(c));
                   if (!t || !field(*t)) return std::nullopt;
                   return V::of_number(*field(*t));
                 },
                 [table, field](ModelConfig& c) {
                   if (table(c)) field(*table(c)).reset();
                 }});
  };
  auto opt_int = [&](std::string key, std::string allowed, std::string doc, auto table, auto field) {
    e.push_back({{key, "integer", allowed, doc},
                 [key, table, field](ModelConfig& c, const V& v) { field(ensure(table(c))) = as_integer(key, v); },
                 [table, field](const ModelConfig& c) -> O {
                   auto& t = table(const_cast<ModelConfig&>(c));
                   if (!t) return std::nullopt;
                   return V::of_integer(field(*t));
                 },
                 [table](ModelConfig& c) { table(c).reset(); }});
  };
  auto tf = [](ModelConfig& c) -> std::optional<ToothFaultConfig>& { return c.effects.tooth_fault; };
  auto ro = [](ModelConfig& c) -> std::optional<RunoutConfig>& { return c.effects.runout; };
  auto tr = [](ModelConfig& c) -> std::optional<TorqueRippleConfig>& { return c.effects.torque_ripple; };
  auto sc = [](ModelConfig& c) -> std::optional<ShaftComplianceConfig>& { return c.effects.shaft_compliance; };
  opt_int("effects.tooth_fault.tooth", "0..z-1 of its shaft", "faulty tooth index on its shaft (docs/data-format.md §2.2 angle convention)", tf,
          [](ToothFaultConfig& t) -> int& { return t.tooth; });
  opt_num("effects.tooth_fault.depth", "[0, 1)", "fraction of the mesh stiffness lost at the window's peak", tf,
          [](ToothFaultConfig& t) -> double& { return t.depth; });
  opt_optnum("effects.tooth_fault.width_mesh_periods", "(0, z] (default: the contact ratio)",
             "width of the stiffness-loss window, mesh periods", tf,
             [](ToothFaultConfig& t) -> std::optional<double>& { return t.width_mesh_periods; });
  opt_int("effects.runout.order", "1..max(64, z/2) of its shaft", "shaft order of the extra static-TE component", ro,
          [](RunoutConfig& r) -> int& { return r.order; });
  opt_num("effects.runout.amplitude_rad", ">= 0", "amplitude on the pinion, rad", ro,
          [](RunoutConfig& r) -> double& { return r.amplitude_rad; });
  opt_num("effects.runout.phase_rad", "finite", "phase relative to the shaft's angle 0 (gear: te.gear_angle_at_marker_rad at t = 0), rad", ro,
          [](RunoutConfig& r) -> double& { return r.phase_rad; });
  opt_optnum("effects.torque_ripple.frequency_hz", "> 0 (or give order)", "ripple frequency fixed in Hz", tr,
             [](TorqueRippleConfig& r) -> std::optional<double>& { return r.frequency_hz; });
  opt_optnum("effects.torque_ripple.order", "> 0 (or give frequency_hz)", "ripple at this (fractional) shaft order", tr,
             [](TorqueRippleConfig& r) -> std::optional<double>& { return r.order; });
  opt_num("effects.torque_ripple.amplitude", "[0, 1)", "amplitude as a fraction of the drive torque", tr,
          [](TorqueRippleConfig& r) -> double& { return r.amplitude; });
  opt_num("effects.torque_ripple.phase_rad", "finite", "phase, rad", tr,
          [](TorqueRippleConfig& r) -> double& { return r.phase_rad; });
  opt_num("effects.shaft_compliance.frequency_hz", "> 0", "motor-pinion mode with the mesh open, Hz", sc,
          [](ShaftComplianceConfig& s) -> double& { return s.frequency_hz; });
  opt_num("effects.shaft_compliance.inertia_ratio", "> 0", "motor inertia / pinion inertia", sc,
          [](ShaftComplianceConfig& s) -> double& { return s.inertia_ratio; });
  opt_num("effects.shaft_compliance.damping_ratio", "[0, 10]", "damping ratio of the shaft mode", sc,
          [](ShaftComplianceConfig& s) -> double& { return s.damping_ratio; });
  add_effect_variant_keys(e);
  return e;
}

const std::vector<Entry>& entries() {
  static const std::vector<Entry> table = make_entries();
  return table;
}

const Entry& find(const std::string& key) {
  for (const auto& en : entries())
    if (en.info.key == key) return en;
  // suggest the closest key: same last component or same table
  std::string hint;
  const auto dot = key.rfind('.');
  const std::string leaf = dot == std::string::npos ? key : key.substr(dot + 1);
  for (const auto& en : entries()) {
    const auto d = en.info.key.rfind('.');
    const std::string l = d == std::string::npos ? en.info.key : en.info.key.substr(d + 1);
    if (l == leaf) { hint = en.info.key; break; }
  }
  if (hint.empty() && dot != std::string::npos) {
    const std::string table = key.substr(0, dot + 1);
    for (const auto& en : entries())
      if (en.info.key.compare(0, table.size(), table) == 0) hint += (hint.empty() ? "" : ", ") + en.info.key;
  }
  throw ConfigError("unknown key '" + key + "'" + (hint.empty() ? "" : " (known keys here: " + hint + ")"));
}

}  // namespace

const std::vector<ConfigKeyInfo>& config_keys() {
  static const std::vector<ConfigKeyInfo> keys = [] {
    std::vector<ConfigKeyInfo> k;
    const std::vector<std::string> required{"gear.teeth", "gear.module_mm", "gear.pressure_angle_deg",
                                            "gear.face_width_mm", "gear.inertia_kgm2", "mesh.stiffness_N_per_m",
                                            "mesh.half_backlash_m", "mesh.exponent", "mesh.damping_ratio",
                                            "te.shaft_orders_rad", "te.mesh_orders_rad"};
    for (const auto& en : entries()) {
      k.push_back(en.info);
      for (const auto& r : required) k.back().required = k.back().required || r == en.info.key;
    }
    return k;
  }();
  return keys;
}

void set_entry(ModelConfig& config, const std::string& key, const ConfigValue& value) { find(key).set(config, value); }

void unset_entry(ModelConfig& config, const std::string& key) {
  const Entry& en = find(key);
  if (!en.unset) throw ConfigError(key + ": this key is required and cannot be removed");
  en.unset(config);
}

std::vector<std::pair<std::string, ConfigValue>> get_entries(const ModelConfig& config) {
  std::vector<std::pair<std::string, ConfigValue>> out;
  for (const auto& en : entries())
    if (auto v = en.get(config)) out.emplace_back(en.info.key, *v);
  return out;
}

ModelConfig model_from_entries(const std::vector<std::pair<std::string, ConfigValue>>& given) {
  ModelConfig c;
  c.mesh.equivalent_mass_kg.reset();
  for (const auto& [key, value] : given) set_entry(c, key, value);
  for (const auto& info : config_keys()) {
    if (!info.required) continue;
    bool found = false;
    for (const auto& kv : given) found = found || kv.first == info.key;
    if (!found) throw ConfigError("missing key '" + info.key + "' (" + info.doc + ")");
  }
  validate(c);
  return c;
}

}  // namespace gearcore
