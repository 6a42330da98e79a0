cmake_minimum_required(VERSION 3.18)

# The version is written once, in pyproject.toml: scikit-build-core passes it in; a plain CMake
# build (the GoogleTest suite, the bench binary) reads it from there.
if(DEFINED SKBUILD_PROJECT_VERSION)
  set(_gearcore_version "${SKBUILD_PROJECT_VERSION}")
  if(DEFINED SKBUILD_PROJECT_VERSION_FULL)
    set(_gearcore_version_full "${SKBUILD_PROJECT_VERSION_FULL}")
  else()
    set(_gearcore_version_full "${SKBUILD_PROJECT_VERSION}")
  endif()
else()
  file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml" _gearcore_version_line REGEX "^version *= *\"")
  string(REGEX REPLACE "^version *= *\"([^\"]+)\".*" "\\1" _gearcore_version_full "${_gearcore_version_line}")
  string(REGEX MATCH "^[0-9]+(\\.[0-9]+)*" _gearcore_version "${_gearcore_version_full}")
  if(NOT _gearcore_version)
    message(FATAL_ERROR "no 'version = \"...\"' line in pyproject.toml")
  endif()
endif()
project(gearcore VERSION ${_gearcore_version} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# The Python extension is built by scikit-build-core; tests and the bench binary only on request,
# so that `pip install .` needs neither GoogleTest nor the benchmark sources.
if(DEFINED SKBUILD)
  set(_gearcore_python_default ON)
else()
  set(_gearcore_python_default OFF)
endif()
option(GEARCORE_BUILD_PYTHON "Build the pybind11 extension gearcore._core" ${_gearcore_python_default})
option(GEARCORE_BUILD_TESTS "Build the GoogleTest suite" OFF)
option(GEARCORE_BUILD_BENCH "Build the standalone benchmark binary" OFF)
option(GEARCORE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(GEARCORE_WARNINGS_AS_ERRORS "Turn compiler warnings into errors (CI)" OFF)

find_package(SUNDIALS 6.4 REQUIRED COMPONENTS cvode nvecserial sunmatrixdense sunlinsoldense)
find_package(Threads REQUIRED)

# SUNDIALS 7 exports SUNDIALS::cvode etc.; 6.x only the _shared/_static flavours.
set(GEARCORE_SUNDIALS_LIBS "")
foreach(_c cvode nvecserial sunmatrixdense sunlinsoldense sunnonlinsolfixedpoint sunnonlinsolnewton)
  if(TARGET SUNDIALS::${_c})
    list(APPEND GEARCORE_SUNDIALS_LIBS SUNDIALS::${_c})
  elseif(TARGET SUNDIALS::${_c}_shared)
    list(APPEND GEARCORE_SUNDIALS_LIBS SUNDIALS::${_c}_shared)
  elseif(TARGET SUNDIALS::${_c}_static)
    list(APPEND GEARCORE_SUNDIALS_LIBS SUNDIALS::${_c}_static)
  endif()
endforeach()

if(GEARCORE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Warnings for every target built from this repository. Headers of pybind11, GoogleTest, SUNDIALS
# and Eigen come in through imported targets, whose include directories CMake marks SYSTEM: their
# warnings are not ours and never become errors.
add_library(gearcore_warnings INTERFACE)
target_compile_options(gearcore_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wnon-virtual-dtor -Wcast-align -Woverloaded-virtual
  -Wimplicit-fallthrough
  $<$<BOOL:${GEARCORE_WARNINGS_AS_ERRORS}>:-Werror>)

add_library(gearcore STATIC
  cpp/src/errors.cpp
  cpp/src/operating_point.cpp
  cpp/src/gear_geometry.cpp
  cpp/src/mesh_stiffness.cpp
  cpp/src/contact_law.cpp
  cpp/src/model_config.cpp
  cpp/src/config_entries.cpp
  cpp/src/gear_pair_model.cpp
  cpp/src/simulation.cpp
  cpp/src/speed_profile.cpp
  cpp/src/runup.cpp
  cpp/src/small_nvector.cpp
  cpp/src/cvode_integrator.cpp
  cpp/src/quasi_static.cpp
  cpp/src/iso_dynamic_factor.cpp
  cpp/src/sweep.cpp
)
target_include_directories(gearcore PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp/include)
target_link_libraries(gearcore PUBLIC ${GEARCORE_SUNDIALS_LIBS} Threads::Threads PRIVATE gearcore_warnings)

if(GEARCORE_BUILD_PYTHON)
  find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core
    bindings/core_module.cpp
    bindings/register_config.cpp
    bindings/register_options.cpp
    bindings/register_result.cpp
    bindings/register_simulation.cpp
    bindings/register_runup.cpp
    bindings/register_excitation.cpp
    bindings/register_iso.cpp
  )
  target_compile_definitions(_core PRIVATE GEARCORE_VERSION="${_gearcore_version_full}")
  target_link_libraries(_core PRIVATE gearcore gearcore_warnings)
  install(TARGETS _core LIBRARY DESTINATION gearcore)
endif()

if(GEARCORE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  find_package(Eigen3 3.4 REQUIRED NO_MODULE)  # the tests' independent reference solutions only
  add_executable(gearcore_tests
    tests/cpp/test_mesh_stiffness.cpp
    tests/cpp/test_contact_law.cpp
    tests/cpp/test_config.cpp
    tests/cpp/test_simulation.cpp
    tests/cpp/test_state_jacobian.cpp
    tests/cpp/test_runup.cpp
    tests/cpp/test_seed_checks.cpp
  )
  target_link_libraries(gearcore_tests PRIVATE gearcore gearcore_warnings Eigen3::Eigen GTest::gtest GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(gearcore_tests DISCOVERY_TIMEOUT 60)
endif()

if(GEARCORE_BUILD_BENCH)
  add_executable(gearcore_bench bench/gearcore_bench.cpp)
  target_link_libraries(gearcore_bench PRIVATE gearcore gearcore_warnings)
endif()
