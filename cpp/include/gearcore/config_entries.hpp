#pragma once
// The model as flat dotted keys ("mesh.exponent"), the form TOML tables and overrides take.
// The one place that knows every key, its type and its unit; Python parses TOML and passes entries.
#include <string>
#include <utility>
#include <vector>

#include "gearcore/model_config.hpp"

namespace gearcore {

struct ConfigValue {
  enum class Kind { number, integer, text, boolean, number_list };
  Kind kind = Kind::number;
  double number = 0.0;
  long long integer = 0;
  std::string text;
  bool boolean = false;
  std::vector<double> list;
  bool list_all_integers = false;

  static ConfigValue of_number(double v);
  static ConfigValue of_integer(long long v);
  static ConfigValue of_text(std::string v);
  static ConfigValue of_bool(bool v);
  static ConfigValue of_list(std::vector<double> v, bool all_integers);
  std::string describe() const;  // for error messages
};

struct ConfigKeyInfo {
  std::string key;       // dotted
  std::string type;      // "number", "integer", "string", "number[4]", ...
  std::string allowed;   // the allowed range or options
  std::string doc;       // one line, units included
  bool required = false; // must appear in a user's model file
};

const std::vector<ConfigKeyInfo>& config_keys();

// Sets one entry; throws ConfigError for an unknown key, a wrong type or a non-finite number.
void set_entry(ModelConfig& config, const std::string& key, const ConfigValue& value);
// Removes an optional entry (mesh.equivalent_mass_kg, effect tables); throws for required keys.
void unset_entry(ModelConfig& config, const std::string& key);
// Every entry that is set, in canonical order.
std::vector<std::pair<std::string, ConfigValue>> get_entries(const ModelConfig& config);

// A model from a file's entries: required keys must be present, the others default to the seed's
// generic choices (mesh.equivalent_mass_kg absent: derived). Validated.
ModelConfig model_from_entries(const std::vector<std::pair<std::string, ConfigValue>>& entries);

}  // namespace gearcore
