#pragma once
// Many operating points on a pool of C++ threads (each simulation owns its CVODE objects).
#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "gearcore/simulation.hpp"

namespace gearcore {

struct SweepTask {
  ModelConfig config;
  OperatingPoint op;
};

struct SweepOutcome {
  bool ok = false;
  SimulationResult result;
  std::string error;  // what() of the exception when !ok
};

// Runs every task; a failing point is reported in its outcome and does not stop the others.
// threads <= 0: std::thread::hardware_concurrency(). `cancel`, when set, stops taking new tasks.
std::vector<SweepOutcome> run_tasks(const std::vector<SweepTask>& tasks, const SimulationOptions& options, int threads,
                                    const std::atomic<bool>* cancel = nullptr);

}  // namespace gearcore
