#pragma once
// The slow roll: where the mesh frequency is far below the natural frequency (speed ratio
// N = f_mesh / f_n << 1) the pair follows its static equilibrium and the dynamic solution costs
// about 50 steps per natural period, i.e. millions of steps per revolution at a few rpm. The
// quasi-static path solves the force balance of eq 21 at every sample instead,
//   x'' = load + ripple - phi(x, x'),
// with x' and x'' the derivatives of the static solution (so the inertia and damping terms are
// kept to first order in N), and the record has no contact events. Its error against the dynamic
// solution is measured in bench/results.md ("Slow roll").
#include "gearcore/gear_pair_model.hpp"
#include "gearcore/simulation.hpp"

namespace gearcore {

// Speed ratio N = f_mesh / f_n of a model.
double speed_ratio(const GearPairModel& model);

// True when `simulate` takes the quasi-static path: N below options.quasi_static_speed_ratio, the
// seed model's two states (no shaft compliance), a positive load, excitations periodic per revolution.
bool quasi_static_applies(const GearPairModel& model, const SimulationOptions& options);

// The quasi-static record; throws SolverError when the static contact would open (no drive-flank
// equilibrium at some instant), which the dynamic path must then resolve.
SimulationResult simulate_quasi_static(const GearPairModel& model, const SimulationOptions& options);

}  // namespace gearcore
