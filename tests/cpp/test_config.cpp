// The model description: dotted-key entries, validation and the error messages that name the key
// (docs/model.md §13), the operating point and the simulation options.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "gearcore/config_entries.hpp"
#include "gearcore/errors.hpp"
#include "gearcore/gear_pair_model.hpp"
#include "gearcore/model_config.hpp"
#include "gearcore/operating_point.hpp"
#include "gearcore/simulation.hpp"

namespace {

using namespace gearcore;
using Entries = std::vector<std::pair<std::string, ConfigValue>>;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Runs f, expects a ConfigError and returns its message ("" and a test failure otherwise).
std::string config_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected ConfigError, got another exception: " << e.what();
    return "";
  }
  ADD_FAILURE() << "expected ConfigError, nothing was thrown";
  return "";
}

#define EXPECT_CONFIG_ERROR_NAMING(stmt, needle)                                                   \
  do {                                                                                             \
    const std::string msg_ = config_error([&] { stmt; });                                          \
    EXPECT_NE(msg_.find(needle), std::string::npos) << "message '" << msg_ << "' lacks " << needle; \
  } while (0)

bool same_value(const ConfigValue& a, const ConfigValue& b) {
  if (a.kind != b.kind) return false;
  switch (a.kind) {
    case ConfigValue::Kind::number: return a.number == b.number;
    case ConfigValue::Kind::integer: return a.integer == b.integer;
    case ConfigValue::Kind::text: return a.text == b.text;
    case ConfigValue::Kind::boolean: return a.boolean == b.boolean;
    case ConfigValue::Kind::number_list: return a.list == b.list && a.list_all_integers == b.list_all_integers;
  }
  return false;
}

const ConfigValue* lookup(const Entries& e, const std::string& key) {
  for (const auto& kv : e)
    if (kv.first == key) return &kv.second;
  return nullptr;
}

ToothFaultConfig fault(int tooth, double depth) {
  ToothFaultConfig f;
  f.tooth = tooth;
  f.depth = depth;
  return f;
}

TorqueRippleConfig ripple(std::optional<double> frequency_hz, std::optional<double> order, double amplitude,
                          double phase_rad) {
  TorqueRippleConfig r;
  r.frequency_hz = frequency_hz;
  r.order = order;
  r.amplitude = amplitude;
  r.phase_rad = phase_rad;
  return r;
}

TEST(ConfigEntries, UnknownKeyErrorNamesTheKey) {
  ModelConfig c;
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "mesh.exponnt", ConfigValue::of_number(1.0)), "'mesh.exponnt'");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "nonsense", ConfigValue::of_number(1.0)), "'nonsense'");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "gear.teeth_count", ConfigValue::of_integer(3)), "'gear.teeth_count'");
  // a misspelt table gets the known leaf suggested
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "mseh.exponent", ConfigValue::of_number(1.0)), "mesh.exponent");
  EXPECT_CONFIG_ERROR_NAMING(unset_entry(c, "mesh.nothing"), "'mesh.nothing'");
  // nothing was changed by the failed calls
  EXPECT_EQ(c.mesh.exponent, 1.5);
}

TEST(ConfigEntries, WrongTypeErrorNamesTheKeyAndTheType) {
  ModelConfig c;
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "mesh.exponent", ConfigValue::of_text("1.5")), "mesh.exponent: expected a number");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "mesh.exponent", ConfigValue::of_bool(true)), "mesh.exponent");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "mesh.stiffness_harmonics", ConfigValue::of_number(10.0)),
                             "mesh.stiffness_harmonics: expected an integer");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "gear.teeth", ConfigValue::of_list({61.0, 61.0}, false)),
                             "gear.teeth: expected a list of 2 integers");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "gear.teeth", ConfigValue::of_integer(61)), "gear.teeth");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "te.shaft_orders_rad", ConfigValue::of_list({0.0, 0.0, 0.0}, false)),
                             "te.shaft_orders_rad: expected a list of 4 numbers");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "contact.law", ConfigValue::of_text("hertz")), "contact.law");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "contact.law", ConfigValue::of_text("hertz")), "\"kelvin_voigt\"");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "mesh.viscous", ConfigValue::of_number(1.0)), "mesh.viscous");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "name", ConfigValue::of_number(1.0)), "name: expected a string");
  // non-finite numbers are refused at the entry already
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "mesh.damping_ratio", ConfigValue::of_number(kNaN)), "mesh.damping_ratio");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "mesh.half_backlash_m", ConfigValue::of_number(kInf)), "mesh.half_backlash_m");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "gear.inertia_kgm2", ConfigValue::of_list({0.1, kNaN}, false)),
                             "gear.inertia_kgm2");
  // an integer is accepted where a number is expected
  set_entry(c, "mesh.exponent", ConfigValue::of_integer(1));
  EXPECT_EQ(c.mesh.exponent, 1.0);
}

TEST(ConfigEntries, SetEntrySetsTheField) {
  ModelConfig c;
  set_entry(c, "mesh.exponent", ConfigValue::of_number(1.0));
  set_entry(c, "mesh.stiffness_harmonics", ConfigValue::of_integer(25));
  set_entry(c, "gear.teeth", ConfigValue::of_list({23.0, 47.0}, true));
  set_entry(c, "contact.law", ConfigValue::of_text("gonthier"));
  set_entry(c, "contact.damping_velocity", ConfigValue::of_text("impact"));
  set_entry(c, "te.combine", ConfigValue::of_text("shift"));
  set_entry(c, "mesh.viscous", ConfigValue::of_text("mesh_only"));
  set_entry(c, "te.mesh_phases_rad", ConfigValue::of_list({0.1, 0.2, 0.3}, false));
  set_entry(c, "effects.torque_ripple.frequency_hz", ConfigValue::of_number(123.0));
  set_entry(c, "effects.torque_ripple.amplitude", ConfigValue::of_number(0.05));
  set_entry(c, "contact.rate_regularization_m_per_s", ConfigValue::of_number(0.0));
  EXPECT_EQ(c.mesh.exponent, 1.0);
  EXPECT_EQ(c.mesh.stiffness_harmonics, 25);
  EXPECT_EQ(c.gear.teeth[0], 23);
  EXPECT_EQ(c.gear.teeth[1], 47);
  EXPECT_EQ(c.contact.law, ContactLawKind::gonthier);
  EXPECT_EQ(c.contact.damping_velocity, DampingVelocity::impact);
  EXPECT_EQ(c.te.combine, TeCombine::shift);
  EXPECT_EQ(c.mesh.viscous, ViscousMode::mesh_only);
  EXPECT_EQ(c.te.mesh_phases_rad[2], 0.3);
  EXPECT_EQ(c.contact.rate_regularization_m_per_s, 0.0);
  ASSERT_TRUE(c.effects.torque_ripple.has_value());
  EXPECT_EQ(*c.effects.torque_ripple->frequency_hz, 123.0);
  EXPECT_FALSE(c.effects.torque_ripple->order.has_value());
  EXPECT_NO_THROW(validate(c));
  // removing optional entries
  unset_entry(c, "mesh.equivalent_mass_kg");
  EXPECT_FALSE(c.mesh.equivalent_mass_kg.has_value());
  unset_entry(c, "effects.torque_ripple.amplitude");
  EXPECT_FALSE(c.effects.torque_ripple.has_value());
  EXPECT_CONFIG_ERROR_NAMING(unset_entry(c, "mesh.exponent"), "mesh.exponent");
}

// get_entries -> model_from_entries -> get_entries gives the same entries, and the same model.
TEST(ConfigEntries, RoundTrip) {
  ModelConfig a;
  a.name = "round trip";
  a.mesh.exponent = 1.25;
  a.gear.teeth = {29, 53};
  a.contact.law = ContactLawKind::flores;
  a.te.shaft_phases_rad = {0.5, -0.25, 1.0};
  a.effects.runout = RunoutConfig{5, 2e-6, 0.3};
  a.effects.shaft_compliance = ShaftComplianceConfig{800.0, 3.0, 0.04};
  a.effects.tooth_fault = fault(7, 0.2);
  a.effects.torque_ripple = ripple(std::nullopt, 2.5, 0.1, 0.7);
  for (const ModelConfig& c : {ModelConfig{}, a}) {
    const Entries e1 = get_entries(c);
    ASSERT_FALSE(e1.empty());
    const ModelConfig back = model_from_entries(e1);
    const Entries e2 = get_entries(back);
    ASSERT_EQ(e1.size(), e2.size());
    for (std::size_t i = 0; i < e1.size(); ++i) {
      EXPECT_EQ(e1[i].first, e2[i].first);
      EXPECT_TRUE(same_value(e1[i].second, e2[i].second)) << e1[i].first << ": " << e1[i].second.describe() << " vs "
                                                          << e2[i].second.describe();
    }
    EXPECT_EQ(back.name, c.name);
    EXPECT_EQ(back.gear.teeth, c.gear.teeth);
    EXPECT_EQ(back.mesh.exponent, c.mesh.exponent);
    EXPECT_EQ(back.mesh.equivalent_mass_kg, c.mesh.equivalent_mass_kg);
    EXPECT_EQ(back.te.shaft_phases_rad, c.te.shaft_phases_rad);
    EXPECT_EQ(back.contact.law, c.contact.law);
    EXPECT_EQ(back.effects.runout.has_value(), c.effects.runout.has_value());
    EXPECT_EQ(back.effects.shaft_compliance.has_value(), c.effects.shaft_compliance.has_value());
    EXPECT_EQ(back.effects.tooth_fault.has_value(), c.effects.tooth_fault.has_value());
  }
  // the preset's entries carry the preset's values
  const Entries p = get_entries(ModelConfig{});
  ASSERT_NE(lookup(p, "mesh.equivalent_mass_kg"), nullptr);
  EXPECT_EQ(lookup(p, "mesh.equivalent_mass_kg")->number, 4.1167);
  EXPECT_EQ(lookup(p, "mesh.stiffness_N_per_m")->number, 9.9455e8);
  EXPECT_EQ(lookup(p, "contact.law")->text, "hunt_crossley");
  EXPECT_EQ(lookup(p, "gear.teeth")->list, (std::vector<double>{61.0, 61.0}));
  EXPECT_EQ(lookup(p, "effects.runout.order"), nullptr);  // absent effect: no entries
  // every entry has documentation and a type
  for (const auto& k : config_keys()) {
    EXPECT_FALSE(k.doc.empty()) << k.key;
    EXPECT_FALSE(k.type.empty()) << k.key;
  }
}

TEST(ConfigEntries, ModelFromEntriesRequiresTheRequiredKeys) {
  const Entries full = get_entries(ModelConfig{});
  int required = 0;
  for (const auto& info : config_keys()) {
    if (!info.required) continue;
    ++required;
    Entries e;
    for (const auto& kv : full)
      if (kv.first != info.key) e.push_back(kv);
    EXPECT_CONFIG_ERROR_NAMING(model_from_entries(e), "missing key '" + info.key + "'");
  }
  EXPECT_EQ(required, 11);
  // mesh.equivalent_mass_kg is optional: absent, the mass is derived from the inertias
  Entries e;
  for (const auto& kv : full)
    if (kv.first != "mesh.equivalent_mass_kg") e.push_back(kv);
  const ModelConfig c = model_from_entries(e);
  EXPECT_FALSE(c.mesh.equivalent_mass_kg.has_value());
  // and the result is validated
  e.emplace_back("mesh.exponent", ConfigValue::of_number(-1.0));
  EXPECT_CONFIG_ERROR_NAMING(model_from_entries(e), "mesh.exponent");
}

struct Bad {
  const char* what;
  std::function<void(ModelConfig&)> mutate;
  const char* key;
};

TEST(ConfigValidate, PresetIsValid) { EXPECT_NO_THROW(validate(ModelConfig{})); }

TEST(ConfigValidate, RejectsOutOfRangeValuesNamingTheKey) {
  const std::vector<Bad> bad = {
      {"zero backlash", [](ModelConfig& c) { c.mesh.half_backlash_m = 0.0; }, "mesh.half_backlash_m"},
      {"negative backlash", [](ModelConfig& c) { c.mesh.half_backlash_m = -1e-4; }, "mesh.half_backlash_m"},
      {"NaN backlash", [](ModelConfig& c) { c.mesh.half_backlash_m = kNaN; }, "mesh.half_backlash_m"},
      {"inf backlash", [](ModelConfig& c) { c.mesh.half_backlash_m = kInf; }, "mesh.half_backlash_m"},
      {"zero mass", [](ModelConfig& c) { c.mesh.equivalent_mass_kg = 0.0; }, "mesh.equivalent_mass_kg"},
      {"negative mass", [](ModelConfig& c) { c.mesh.equivalent_mass_kg = -4.0; }, "mesh.equivalent_mass_kg"},
      {"NaN mass", [](ModelConfig& c) { c.mesh.equivalent_mass_kg = kNaN; }, "mesh.equivalent_mass_kg"},
      {"inf mass", [](ModelConfig& c) { c.mesh.equivalent_mass_kg = kInf; }, "mesh.equivalent_mass_kg"},
      {"zero stiffness", [](ModelConfig& c) { c.mesh.stiffness_N_per_m = 0.0; }, "mesh.stiffness_N_per_m"},
      {"negative stiffness", [](ModelConfig& c) { c.mesh.stiffness_N_per_m = -1e8; }, "mesh.stiffness_N_per_m"},
      {"NaN stiffness", [](ModelConfig& c) { c.mesh.stiffness_N_per_m = kNaN; }, "mesh.stiffness_N_per_m"},
      {"inf stiffness", [](ModelConfig& c) { c.mesh.stiffness_N_per_m = kInf; }, "mesh.stiffness_N_per_m"},
      {"zero pinion inertia", [](ModelConfig& c) { c.gear.inertia_kgm2[0] = 0.0; }, "gear.inertia_kgm2[0]"},
      {"negative gear inertia", [](ModelConfig& c) { c.gear.inertia_kgm2[1] = -0.1; }, "gear.inertia_kgm2[1]"},
      {"NaN gear inertia", [](ModelConfig& c) { c.gear.inertia_kgm2[1] = kNaN; }, "gear.inertia_kgm2[1]"},
      {"inf pinion inertia", [](ModelConfig& c) { c.gear.inertia_kgm2[0] = kInf; }, "gear.inertia_kgm2[0]"},
      {"n = 0", [](ModelConfig& c) { c.mesh.exponent = 0.0; }, "mesh.exponent"},
      {"n < 0", [](ModelConfig& c) { c.mesh.exponent = -1.5; }, "mesh.exponent"},
      {"n NaN", [](ModelConfig& c) { c.mesh.exponent = kNaN; }, "mesh.exponent"},
      {"n inf", [](ModelConfig& c) { c.mesh.exponent = kInf; }, "mesh.exponent"},
      {"xi < 0", [](ModelConfig& c) { c.mesh.damping_ratio = -0.01; }, "mesh.damping_ratio"},
      {"xi NaN", [](ModelConfig& c) { c.mesh.damping_ratio = kNaN; }, "mesh.damping_ratio"},
      {"xi inf", [](ModelConfig& c) { c.mesh.damping_ratio = kInf; }, "mesh.damping_ratio"},
      {"pinion teeth 5", [](ModelConfig& c) { c.gear.teeth[0] = 5; }, "gear.teeth[0]"},
      {"gear teeth 0", [](ModelConfig& c) { c.gear.teeth[1] = 0; }, "gear.teeth[1]"},
      {"gear teeth -3", [](ModelConfig& c) { c.gear.teeth[1] = -3; }, "gear.teeth[1]"},
      {"contact ratio < 1 (addendum 0.1)", [](ModelConfig& c) { c.gear.addendum_coefficient = 0.1; }, "contact ratio"},
      {"addendum 0", [](ModelConfig& c) { c.gear.addendum_coefficient = 0.0; }, "gear.addendum_coefficient"},
      {"addendum NaN", [](ModelConfig& c) { c.gear.addendum_coefficient = kNaN; }, "gear.addendum_coefficient"},
      {"module 0", [](ModelConfig& c) { c.gear.module_mm = 0.0; }, "gear.module_mm"},
      {"module inf", [](ModelConfig& c) { c.gear.module_mm = kInf; }, "gear.module_mm"},
      {"pressure angle 0", [](ModelConfig& c) { c.gear.pressure_angle_deg = 0.0; }, "gear.pressure_angle_deg"},
      {"pressure angle NaN", [](ModelConfig& c) { c.gear.pressure_angle_deg = kNaN; }, "gear.pressure_angle_deg"},
      {"face width 0", [](ModelConfig& c) { c.gear.face_width_mm = 0.0; }, "gear.face_width_mm"},
      {"harmonics -1", [](ModelConfig& c) { c.mesh.stiffness_harmonics = -1; }, "mesh.stiffness_harmonics"},
      {"harmonics 257", [](ModelConfig& c) { c.mesh.stiffness_harmonics = 257; }, "mesh.stiffness_harmonics"},
      {"restitution 0", [](ModelConfig& c) { c.contact.restitution = 0.0; }, "contact.restitution"},
      {"restitution NaN", [](ModelConfig& c) { c.contact.restitution = kNaN; }, "contact.restitution"},
      {"restitution coefficient < 0", [](ModelConfig& c) { c.contact.restitution_velocity_coefficient = -0.1; },
       "contact.restitution_velocity_coefficient"},
      {"restitution exponent 0", [](ModelConfig& c) { c.contact.restitution_velocity_exponent = 0.0; },
       "contact.restitution_velocity_exponent"},
      {"min impact velocity 0", [](ModelConfig& c) { c.contact.min_impact_velocity_m_per_s = 0.0; },
       "contact.min_impact_velocity_m_per_s"},
      {"rate regularization < 0", [](ModelConfig& c) { c.contact.rate_regularization_m_per_s = -1e-6; },
       "contact.rate_regularization_m_per_s"},
      {"rate regularization NaN", [](ModelConfig& c) { c.contact.rate_regularization_m_per_s = kNaN; },
       "contact.rate_regularization_m_per_s"},
      {"rate regularization 1 m/s", [](ModelConfig& c) { c.contact.rate_regularization_m_per_s = 1.0; },
       "contact.rate_regularization_m_per_s"},
      {"TE NaN", [](ModelConfig& c) { c.te.shaft_orders_rad[2] = kNaN; }, "te.shaft_orders_rad"},
      {"TE inf", [](ModelConfig& c) { c.te.mesh_orders_rad[1] = kInf; }, "te.mesh_orders_rad"},
      {"TE phase NaN", [](ModelConfig& c) { c.te.mesh_phases_rad[0] = kNaN; }, "te.mesh_phases_rad"},
      {"TE closes the gap", [](ModelConfig& c) { c.te.shaft_orders_rad[0] = -4e-3; }, "te.shaft_orders_rad"},
      {"sigma 1", [](ModelConfig& c) { c.load.fluctuation = 1.0; }, "load.fluctuation"},
      {"sigma NaN", [](ModelConfig& c) { c.load.fluctuation = kNaN; }, "load.fluctuation"},
      {"fault tooth out of range", [](ModelConfig& c) { c.effects.tooth_fault = fault(61, 0.1); },
       "effects.tooth_fault.tooth"},
      {"fault depth 1", [](ModelConfig& c) { c.effects.tooth_fault = fault(3, 1.0); },
       "effects.tooth_fault.depth"},
      {"fault without depth", [](ModelConfig& c) { c.effects.tooth_fault = fault(3, -1.0); },
       "effects.tooth_fault.depth"},
      {"runout order 0", [](ModelConfig& c) { c.effects.runout = RunoutConfig{0, 1e-6, 0.0}; }, "effects.runout.order"},
      {"ripple with both", [](ModelConfig& c) { c.effects.torque_ripple = ripple(10.0, 2.0, 0.1, 0.0); },
       "effects.torque_ripple"},
      {"ripple amplitude 1", [](ModelConfig& c) { c.effects.torque_ripple = ripple(10.0, {}, 1.0, 0.0); },
       "effects.torque_ripple.amplitude"},
      {"shaft without frequency", [](ModelConfig& c) { c.effects.shaft_compliance = ShaftComplianceConfig{-1.0, 2.0, 0.02}; },
       "effects.shaft_compliance.frequency_hz"},
      {"shaft ratio 0", [](ModelConfig& c) { c.effects.shaft_compliance = ShaftComplianceConfig{100.0, 0.0, 0.02}; },
       "effects.shaft_compliance.inertia_ratio"},
  };
  for (const auto& b : bad) {
    ModelConfig c;
    b.mutate(c);
    EXPECT_CONFIG_ERROR_NAMING(validate(c), b.key);
    // the model refuses it as well
    EXPECT_THROW(GearPairModel(c, OperatingPoint{}), ConfigError) << b.what;
  }
}

TEST(ConfigValidate, ContactRatioOfAddendum01IsBelowOne) {
  ModelConfig c;
  c.gear.addendum_coefficient = 0.1;
  EXPECT_LT(compute_geometry(c).contact_ratio, 1.0);
  c.gear.addendum_coefficient = 0.6;  // still valid: eps > 1
  EXPECT_GT(compute_geometry(c).contact_ratio, 1.0);
  EXPECT_NO_THROW(validate(c));
}

TEST(ConfigValidate, BoundaryValuesAreAccepted) {
  ModelConfig c;
  c.mesh.damping_ratio = 0.0;
  c.gear.teeth = {6, 1200};
  c.mesh.stiffness_harmonics = 256;
  c.mesh.exponent = 5.0;
  c.mesh.equivalent_mass_kg.reset();
  c.contact.rate_regularization_m_per_s = 0.0;
  EXPECT_NO_THROW(validate(c));
}

TEST(OperatingPointValidate, RpmAndTorque) {
  EXPECT_NO_THROW(validate(OperatingPoint{1000.0, 0.0}));  // free flight: the closed-form tests
  EXPECT_NO_THROW(validate(OperatingPoint{kMaxRpm, kMaxTorqueNm}));
  EXPECT_CONFIG_ERROR_NAMING(validate(OperatingPoint{1e308, 5000.0}), "rpm: expected a pinion speed in (0, 1e+06]");
  EXPECT_CONFIG_ERROR_NAMING(validate(OperatingPoint{1000.0, 1e308}), "torque: expected a pinion torque in [0, 1e+08]");
  EXPECT_CONFIG_ERROR_NAMING(validate(OperatingPoint{0.0, 5000.0}), "rpm");
  EXPECT_CONFIG_ERROR_NAMING(validate(OperatingPoint{-100.0, 5000.0}), "rpm");
  EXPECT_CONFIG_ERROR_NAMING(validate(OperatingPoint{kNaN, 5000.0}), "rpm");
  EXPECT_CONFIG_ERROR_NAMING(validate(OperatingPoint{kInf, 5000.0}), "rpm");
  EXPECT_CONFIG_ERROR_NAMING(validate(OperatingPoint{1000.0, -1.0}), "torque");
  EXPECT_CONFIG_ERROR_NAMING(validate(OperatingPoint{1000.0, kNaN}), "torque");
  EXPECT_CONFIG_ERROR_NAMING(GearPairModel(ModelConfig{}, OperatingPoint{0.0, 5000.0}), "rpm");
  EXPECT_CONFIG_ERROR_NAMING(simulate(ModelConfig{}, OperatingPoint{-5.0, 5000.0}), "rpm");
}

TEST(SimulationOptionsValidate, RejectsBadOptionsNamingThem) {
  struct B {
    std::function<void(SimulationOptions&)> mutate;
    const char* key;
  };
  const std::vector<B> bad = {
      {[](SimulationOptions& o) { o.revolutions = 0; }, "revolutions"},
      {[](SimulationOptions& o) { o.revolutions = -2; }, "revolutions"},
      {[](SimulationOptions& o) { o.samples_per_mesh = 0; }, "samples_per_mesh"},
      {[](SimulationOptions& o) { o.rtol = 0.0; }, "rtol"},
      {[](SimulationOptions& o) { o.rtol = 1.0; }, "rtol"},
      {[](SimulationOptions& o) { o.rtol = kNaN; }, "rtol"},
      {[](SimulationOptions& o) { o.atol = 0.0; }, "atol"},
      {[](SimulationOptions& o) { o.atol = kInf; }, "atol"},
      {[](SimulationOptions& o) { o.max_step_mesh_periods = -1.0; }, "max_step_mesh_periods"},
      {[](SimulationOptions& o) { o.transient_time_constants = kNaN; }, "transient_time_constants"},
      {[](SimulationOptions& o) { o.min_transient_mesh_periods = -1; }, "min_transient_mesh_periods"},
      {[](SimulationOptions& o) { o.max_transient_revolutions = -1; }, "max_transient_revolutions"},
      {[](SimulationOptions& o) { o.max_extra_revolutions = -1; }, "max_extra_revolutions"},
      {[](SimulationOptions& o) { o.periodicity_tolerance = 0.0; }, "periodicity_tolerance"},
      {[](SimulationOptions& o) { o.max_steps = 0; }, "max_steps"},
      {[](SimulationOptions& o) { o.max_events_per_mesh_period = 1; }, "max_events_per_mesh_period"},
      {[](SimulationOptions& o) { o.initial_state = {1.0, kNaN}; }, "initial_state"},
  };
  for (const auto& b : bad) {
    SimulationOptions o;
    b.mutate(o);
    EXPECT_CONFIG_ERROR_NAMING(validate(o), b.key);
    EXPECT_CONFIG_ERROR_NAMING(simulate(ModelConfig{}, OperatingPoint{}, o), b.key);
  }
  EXPECT_NO_THROW(validate(SimulationOptions{}));
  // the initial state must have the model's size (2 here, 4 with shaft compliance)
  SimulationOptions o;
  o.initial_state = {1.0, 0.0, 0.0};
  EXPECT_CONFIG_ERROR_NAMING(simulate(ModelConfig{}, OperatingPoint{}, o), "initial_state");
  ModelConfig shaft;
  shaft.effects.shaft_compliance = ShaftComplianceConfig{500.0, 1.0, 0.02};
  o.initial_state = {1.0, 0.0};
  EXPECT_CONFIG_ERROR_NAMING(simulate(shaft, OperatingPoint{}, o), "initial_state: expected 4 values");
}

TEST(ConfigNames, EnumerationsUseTheTomlNames) {
  EXPECT_EQ(to_string(ViscousMode::always), "always");
  EXPECT_EQ(to_string(ViscousMode::mesh_only), "mesh_only");
  EXPECT_EQ(to_string(ContactLawKind::hunt_crossley), "hunt_crossley");
  EXPECT_EQ(to_string(ContactLawKind::lankarani_nikravesh), "lankarani_nikravesh");
  EXPECT_EQ(to_string(DampingVelocity::impact), "impact");
  EXPECT_EQ(to_string(TeCombine::gap), "gap");
  EXPECT_EQ(to_string(TeCombine::shift), "shift");
  EXPECT_EQ(to_string(StiffnessWave::smoothed), "smoothed");
  EXPECT_EQ(to_string(Shaft::gear), "gear");
  EXPECT_EQ(to_string(FaultWindow::asymmetric), "asymmetric");
  EXPECT_EQ(to_string(FaultWindow::sin2), "sin2");
  EXPECT_EQ(to_string(RippleLocation::motor), "motor");
  EXPECT_EQ(format_number(0.1), "0.1");
  EXPECT_EQ(format_number(4.1167), "4.1167");
  EXPECT_EQ(format_number(kNaN), "nan");
}

// ---------------------------------------------------------------------------------------------
// The keys of profile shift, gear-side TE and effects, fault windows, the smoothed wave, ripple location.

const std::vector<std::string> kNewKeys = {
    "gear.profile_shift",          "mesh.stiffness_wave",       "mesh.transition_mesh_periods",
    "te.gear_orders_rad",          "te.gear_phases_rad",        "te.gear_angle_at_marker_rad",
    "effects.tooth_fault.shaft",   "effects.tooth_fault.window", "effects.tooth_fault.offset_mesh_periods",
    "effects.tooth_fault.peak_fraction", "effects.tooth_fault.taper_fraction", "effects.runout.shaft",
    "effects.torque_ripple.location"};

Entries every_new_key() {
  Entries e = get_entries(ModelConfig{});
  e.emplace_back("gear.teeth", ConfigValue::of_list({15.0, 30.0}, true));
  e.emplace_back("gear.profile_shift", ConfigValue::of_list({0.123, -0.123}, false));
  e.emplace_back("mesh.stiffness_wave", ConfigValue::of_text("smoothed"));
  e.emplace_back("mesh.transition_mesh_periods", ConfigValue::of_number(0.1));
  e.emplace_back("te.gear_orders_rad", ConfigValue::of_list({1e-5, 0.0, -2e-6}, false));
  e.emplace_back("te.gear_phases_rad", ConfigValue::of_list({0.5, 0.0, 1.5}, false));
  e.emplace_back("te.gear_angle_at_marker_rad", ConfigValue::of_integer(2));
  e.emplace_back("effects.tooth_fault.tooth", ConfigValue::of_integer(27));
  e.emplace_back("effects.tooth_fault.depth", ConfigValue::of_number(0.1));
  e.emplace_back("effects.tooth_fault.shaft", ConfigValue::of_text("gear"));
  e.emplace_back("effects.tooth_fault.window", ConfigValue::of_text("asymmetric"));
  e.emplace_back("effects.tooth_fault.peak_fraction", ConfigValue::of_number(0.3));
  e.emplace_back("effects.tooth_fault.taper_fraction", ConfigValue::of_number(0.4));
  e.emplace_back("effects.tooth_fault.offset_mesh_periods", ConfigValue::of_number(-0.25));
  e.emplace_back("effects.runout.order", ConfigValue::of_integer(1));
  e.emplace_back("effects.runout.amplitude_rad", ConfigValue::of_number(3e-5));
  e.emplace_back("effects.runout.shaft", ConfigValue::of_text("gear"));
  e.emplace_back("effects.shaft_compliance.frequency_hz", ConfigValue::of_number(700.0));
  e.emplace_back("effects.shaft_compliance.inertia_ratio", ConfigValue::of_number(2.0));
  e.emplace_back("effects.torque_ripple.order", ConfigValue::of_number(1.0));
  e.emplace_back("effects.torque_ripple.amplitude", ConfigValue::of_number(0.02));
  e.emplace_back("effects.torque_ripple.location", ConfigValue::of_text("pinion"));
  return e;
}

TEST(NewModelKeys, SetRoundTripAndDefaultsStayOutOfTheEntries) {
  for (const auto& key : kNewKeys) {
    bool known = false;
    for (const auto& k : config_keys()) known = known || k.key == key;
    EXPECT_TRUE(known) << key;
    // a model without them lists none of them: the preset's entries are unchanged
    EXPECT_EQ(lookup(get_entries(ModelConfig{}), key), nullptr) << key;
  }
  const ModelConfig c = model_from_entries(every_new_key());
  EXPECT_EQ(c.gear.profile_shift, (std::array<double, 2>{0.123, -0.123}));
  EXPECT_EQ(c.mesh.stiffness_wave, StiffnessWave::smoothed);
  EXPECT_EQ(*c.mesh.transition_mesh_periods, 0.1);
  EXPECT_EQ(c.te.gear_orders_rad, (std::vector<double>{1e-5, 0.0, -2e-6}));
  EXPECT_EQ(c.te.gear_phases_rad, (std::vector<double>{0.5, 0.0, 1.5}));
  EXPECT_EQ(c.te.gear_angle_at_marker_rad, 2.0);
  ASSERT_TRUE(c.effects.tooth_fault && c.effects.runout && c.effects.torque_ripple);
  EXPECT_EQ(c.effects.tooth_fault->shaft, Shaft::gear);
  EXPECT_EQ(c.effects.tooth_fault->window, FaultWindow::asymmetric);
  EXPECT_EQ(*c.effects.tooth_fault->peak_fraction, 0.3);
  EXPECT_EQ(*c.effects.tooth_fault->taper_fraction, 0.4);
  EXPECT_EQ(c.effects.tooth_fault->offset_mesh_periods, -0.25);
  EXPECT_EQ(c.effects.runout->shaft, Shaft::gear);
  EXPECT_EQ(*c.effects.torque_ripple->location, RippleLocation::pinion);
  // the entries of that model give it back, every new key among them
  const Entries e1 = get_entries(c);
  for (const auto& key : kNewKeys) EXPECT_NE(lookup(e1, key), nullptr) << key;
  const Entries e2 = get_entries(model_from_entries(e1));
  ASSERT_EQ(e1.size(), e2.size());
  for (std::size_t i = 0; i < e1.size(); ++i) {
    EXPECT_EQ(e1[i].first, e2[i].first);
    EXPECT_TRUE(same_value(e1[i].second, e2[i].second)) << e1[i].first;
  }
  // unset restores the defaults
  ModelConfig u = c;
  for (const auto& key : kNewKeys) unset_entry(u, key);
  EXPECT_EQ(u.gear.profile_shift, (std::array<double, 2>{0.0, 0.0}));
  EXPECT_EQ(u.mesh.stiffness_wave, StiffnessWave::rectangular);
  EXPECT_TRUE(u.te.gear_orders_rad.empty());
  EXPECT_EQ(u.effects.tooth_fault->window, FaultWindow::sin2);
  EXPECT_EQ(u.effects.runout->shaft, Shaft::pinion);
  EXPECT_FALSE(u.effects.torque_ripple->location.has_value());
  u.effects.tooth_fault->tooth = 3;  // a pinion tooth again
  EXPECT_NO_THROW(validate(u));
  // and the model runs with all of them (not periodic in one pinion revolution: gear-side terms)
  const GearPairModel m(c, OperatingPoint{600.0, 200.0});
  EXPECT_FALSE(m.revolution_periodic());
}

TEST(NewModelKeys, WrongTypesNameTheKey) {
  ModelConfig c;
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "gear.profile_shift", ConfigValue::of_list({0.1}, false)),
                             "gear.profile_shift: expected a list of 2 numbers");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "te.gear_orders_rad", ConfigValue::of_number(1e-5)),
                             "te.gear_orders_rad: expected a list of numbers");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "te.gear_phases_rad", ConfigValue::of_list({kNaN}, false)),
                             "te.gear_phases_rad");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "mesh.stiffness_wave", ConfigValue::of_text("smooth")), "\"smoothed\"");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "effects.tooth_fault.window", ConfigValue::of_text("cosine")),
                             "effects.tooth_fault.window: expected one of \"sin2\", \"rectangular\"");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "effects.runout.shaft", ConfigValue::of_text("motor")),
                             "effects.runout.shaft");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "effects.tooth_fault.shaft", ConfigValue::of_integer(1)),
                             "effects.tooth_fault.shaft");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "effects.torque_ripple.location", ConfigValue::of_text("gear")),
                             "effects.torque_ripple.location");
  EXPECT_CONFIG_ERROR_NAMING(set_entry(c, "te.gear_angle_at_marker_rad", ConfigValue::of_number(kInf)),
                             "te.gear_angle_at_marker_rad");
}

TEST(NewModelKeys, OutOfRangeValuesNameTheKey) {
  auto pair_15_30 = [](ModelConfig& c) { c.gear.teeth = {15, 30}; };
  const std::vector<Bad> bad = {
      {"shift 1.6", [](ModelConfig& c) { c.gear.profile_shift = {1.6, 0.0}; }, "gear.profile_shift[0]"},
      {"shift -1.1", [](ModelConfig& c) { c.gear.profile_shift = {0.0, -1.1}; }, "gear.profile_shift[1]"},
      {"shift NaN", [](ModelConfig& c) { c.gear.profile_shift = {kNaN, 0.0}; }, "gear.profile_shift[0]"},
      {"tip below the base circle", [](ModelConfig& c) { c.gear.teeth = {20, 61}; c.gear.addendum_coefficient = 0.3;
                                                         c.gear.profile_shift = {-1.0, 0.0}; },
       "gear.profile_shift[0]"},
      {"no operating pressure angle", [](ModelConfig& c) { c.gear.teeth = {6, 6}; c.gear.profile_shift = {-1.0, -1.0}; },
       "gear.profile_shift"},
      {"smoothed without transition", [](ModelConfig& c) { c.mesh.stiffness_wave = StiffnessWave::smoothed; },
       "mesh.transition_mesh_periods: required"},
      {"transition too wide", [](ModelConfig& c) { c.mesh.stiffness_wave = StiffnessWave::smoothed;
                                                   c.mesh.transition_mesh_periods = 0.22; },
       "mesh.transition_mesh_periods = 0.22"},
      {"transition < 0", [](ModelConfig& c) { c.mesh.stiffness_wave = StiffnessWave::smoothed;
                                              c.mesh.transition_mesh_periods = -0.01; },
       "mesh.transition_mesh_periods"},
      {"transition with the rectangle", [](ModelConfig& c) { c.mesh.transition_mesh_periods = 0.1; },
       "mesh.transition_mesh_periods: applies only"},
      {"gear phases too few", [](ModelConfig& c) { c.te.gear_orders_rad = {1e-6, 1e-6}; c.te.gear_phases_rad = {0.0}; },
       "te.gear_phases_rad: expected 2 phases"},
      {"gear orders 65", [](ModelConfig& c) { c.te.gear_orders_rad.assign(65, 1e-7); }, "te.gear_orders_rad"},
      {"gear order NaN", [](ModelConfig& c) { c.te.gear_orders_rad = {0.0, kNaN}; }, "te.gear_orders_rad[1]"},
      {"gear angle inf", [](ModelConfig& c) { c.te.gear_angle_at_marker_rad = kInf; }, "te.gear_angle_at_marker_rad"},
      {"gear TE closes the gap", [](ModelConfig& c) { c.te.gear_orders_rad = {4e-3}; }, "te.gear_orders_rad"},
      {"gear tooth out of range", [&](ModelConfig& c) { pair_15_30(c); c.effects.tooth_fault = fault(30, 0.1);
                                                        c.effects.tooth_fault->shaft = Shaft::gear; },
       "effects.tooth_fault.tooth = 30 is out of range: expected a gear tooth index in 0..29"},
      {"pinion tooth of a gear index", [&](ModelConfig& c) { pair_15_30(c); c.effects.tooth_fault = fault(20, 0.1); },
       "effects.tooth_fault.tooth"},
      {"gear fault wider than z2", [&](ModelConfig& c) { pair_15_30(c); c.effects.tooth_fault = fault(3, 0.1);
                                                         c.effects.tooth_fault->shaft = Shaft::gear;
                                                         c.effects.tooth_fault->width_mesh_periods = 31.0; },
       "effects.tooth_fault.width_mesh_periods"},
      {"offset beyond z", [](ModelConfig& c) { c.effects.tooth_fault = fault(3, 0.1);
                                               c.effects.tooth_fault->offset_mesh_periods = 62.0; },
       "effects.tooth_fault.offset_mesh_periods"},
      {"peak fraction with sin2", [](ModelConfig& c) { c.effects.tooth_fault = fault(3, 0.1);
                                                       c.effects.tooth_fault->peak_fraction = 0.3; },
       "effects.tooth_fault.peak_fraction: applies only"},
      {"peak fraction 1", [](ModelConfig& c) { c.effects.tooth_fault = fault(3, 0.1);
                                               c.effects.tooth_fault->window = FaultWindow::asymmetric;
                                               c.effects.tooth_fault->peak_fraction = 1.0; },
       "effects.tooth_fault.peak_fraction"},
      {"taper fraction with sin2", [](ModelConfig& c) { c.effects.tooth_fault = fault(3, 0.1);
                                                        c.effects.tooth_fault->taper_fraction = 0.5; },
       "effects.tooth_fault.taper_fraction: applies only"},
      {"taper fraction above 1", [](ModelConfig& c) { c.effects.tooth_fault = fault(3, 0.1);
                                                      c.effects.tooth_fault->window = FaultWindow::asymmetric;
                                                      c.effects.tooth_fault->taper_fraction = 1.5; },
       "effects.tooth_fault.taper_fraction"},
      {"gear runout order above 64", [](ModelConfig& c) { c.effects.runout = RunoutConfig{65, 1e-6, 0.0, Shaft::gear}; },
       "effects.runout.order = 65 is out of range: expected an integer order of the gear shaft in 1..64"},
      {"ripple on a motor that is not there", [](ModelConfig& c) { c.effects.torque_ripple = ripple(10.0, {}, 0.1, 0.0);
                                                                   c.effects.torque_ripple->location = RippleLocation::motor; },
       "effects.torque_ripple.location = \"motor\": needs effects.shaft_compliance"},
  };
  for (const auto& b : bad) {
    ModelConfig c;
    b.mutate(c);
    EXPECT_CONFIG_ERROR_NAMING(validate(c), b.key);
    EXPECT_THROW(GearPairModel(c, OperatingPoint{}), ConfigError) << b.what;
  }
  // the edges are accepted: the widest transition, a gear runout at z2 / 2 of a large gear
  ModelConfig ok;
  ok.mesh.stiffness_wave = StiffnessWave::smoothed;
  ok.mesh.transition_mesh_periods = max_transition_mesh_periods(compute_geometry(ok).contact_ratio);
  EXPECT_NO_THROW(validate(ok));
  ok.gear.teeth = {61, 200};
  ok.mesh.transition_mesh_periods = 0.0;
  ok.effects.runout = RunoutConfig{100, 1e-6, 0.0, Shaft::gear};
  EXPECT_NO_THROW(validate(ok));
}

}  // namespace
