#pragma once
// Exceptions thrown by the core. Bindings map ConfigError to ValueError and SolverError to RuntimeError.
#include <stdexcept>
#include <string>

namespace gearcore {

// Invalid model parameter, option or operating point; the message names the key, value and allowed range.
class ConfigError : public std::invalid_argument {
 public:
  explicit ConfigError(const std::string& what) : std::invalid_argument(what) {}
};

// CVODE (or the event logic around it) failed; the message carries time, call and SUNDIALS flag name.
class SolverError : public std::runtime_error {
 public:
  SolverError(const std::string& what, double time_s) : std::runtime_error(what), time_s_(time_s) {}
  double time_s() const noexcept { return time_s_; }

 private:
  double time_s_;
};

// Formats a double the way error messages quote values (shortest round-trip form).
std::string format_number(double value);

}  // namespace gearcore
