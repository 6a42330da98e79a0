cmake_minimum_required(VERSION 3.18)
project(gearcore VERSION 0.1.0 LANGUAGES CXX)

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

find_package(SUNDIALS 6.4 REQUIRED COMPONENTS cvode nvecserial sunmatrixdense sunlinsoldense)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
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

add_library(gearcore STATIC
  cpp/src/errors.cpp
  cpp/src/gear_geometry.cpp
  cpp/src/mesh_stiffness.cpp
  cpp/src/contact_law.cpp
  cpp/src/model_config.cpp
  cpp/src/config_entries.cpp
  cpp/src/gear_pair_model.cpp
  cpp/src/simulation.cpp
  cpp/src/small_nvector.cpp
  cpp/src/cvode_integrator.cpp
  cpp/src/quasi_static.cpp
  cpp/src/iso_dynamic_factor.cpp
  cpp/src/sweep.cpp
)
target_include_directories(gearcore PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp/include)
target_link_libraries(gearcore PUBLIC ${GEARCORE_SUNDIALS_LIBS} Eigen3::Eigen Threads::Threads)
target_compile_options(gearcore PRIVATE -Wall -Wextra -Wpedantic)

if(GEARCORE_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core bindings/core_module.cpp)
  target_link_libraries(_core PRIVATE gearcore)
  install(TARGETS _core LIBRARY DESTINATION gearcore)
endif()

if(GEARCORE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_executable(gearcore_tests
    tests/cpp/test_mesh_stiffness.cpp
    tests/cpp/test_contact_law.cpp
    tests/cpp/test_config.cpp
    tests/cpp/test_simulation.cpp
    tests/cpp/test_seed_checks.cpp
  )
  target_link_libraries(gearcore_tests PRIVATE gearcore GTest::gtest GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(gearcore_tests DISCOVERY_TIMEOUT 60)
endif()

if(GEARCORE_BUILD_BENCH)
  add_executable(gearcore_bench bench/gearcore_bench.cpp)
  target_link_libraries(gearcore_bench PRIVATE gearcore)
endif()
