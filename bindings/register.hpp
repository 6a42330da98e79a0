#pragma once
// gearcore._core is assembled from one registration function per bound concept.
#include <pybind11/pybind11.h>

namespace gearcore::bindings {

void register_config(pybind11::module_& m);        // Config, config_keys
void register_options(pybind11::module_& m);       // SimulationOptions and its field list
void register_result(pybind11::module_& m);        // SimulationResult
void register_simulation(pybind11::module_& m);    // simulate, simulate_many
void register_runup(pybind11::module_& m);         // simulate_runup, RunupOptions, RunupResult
void register_excitation(pybind11::module_& m);    // mesh_stiffness, excitation, linear_modes_hz
void register_iso(pybind11::module_& m);           // iso_dynamic_factor, iso_accuracy_class, ...

}  // namespace gearcore::bindings
