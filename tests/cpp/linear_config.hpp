#pragma once
// The linear limit the tests' closed forms need, shared by the test files.
#include "gearcore/model_config.hpp"

namespace gearcore::testing_configs {

// Constant stiffness, no static TE, n = 1, no contact damping: the mesh is a linear spring.
inline ModelConfig linear_quiet_config() {
  ModelConfig c;
  c.mesh.stiffness_harmonics = 0;
  c.te.shaft_orders_rad = {0.0, 0.0, 0.0, 0.0};
  c.te.mesh_orders_rad = {0.0, 0.0, 0.0};
  c.mesh.exponent = 1.0;
  c.contact.restitution_velocity_coefficient = 0.0;
  return c;
}

}  // namespace gearcore::testing_configs
