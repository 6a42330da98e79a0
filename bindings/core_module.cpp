// gearcore._core: the pybind11 face of the C++ core. Conversions only; no model logic here.
#include <pybind11/pybind11.h>

#include <sundials/sundials_config.h>

#include "gearcore/errors.hpp"
#include "register.hpp"

#ifndef GEARCORE_VERSION
#error "GEARCORE_VERSION must be defined by the build (CMake passes the project version)"
#endif

namespace py = pybind11;

PYBIND11_MODULE(_core, m) {
  m.doc() = "gearcore C++ core: gear-pair dynamics on SUNDIALS CVODE";
  m.attr("__version__") = GEARCORE_VERSION;
  m.attr("sundials_version") = SUNDIALS_VERSION;
  py::register_exception<gearcore::SolverError>(m, "SolverError", PyExc_RuntimeError);

  gearcore::bindings::register_config(m);
  gearcore::bindings::register_options(m);
  gearcore::bindings::register_result(m);
  gearcore::bindings::register_simulation(m);
  gearcore::bindings::register_runup(m);
  gearcore::bindings::register_excitation(m);
  gearcore::bindings::register_iso(m);
}
