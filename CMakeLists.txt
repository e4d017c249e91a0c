# The compiled core osc._core (C++17: pinocchio, ProxSuite and Eigen headers from their wheels; nanobind).
# Built by scikit-build-core (pyproject.toml); `pip install --no-build-isolation -e .` rebuilds only what
# changed (see README, "Development").
cmake_minimum_required(VERSION 3.22)
project(qposc_core LANGUAGES NONE)

# the compiled core is the controller's only implementation: without a C++17 compiler there is nothing to install
include(CheckLanguage)
check_language(CXX)
if(NOT CMAKE_CXX_COMPILER)
  message(FATAL_ERROR "qposc: no C++ compiler found. The controller's core is C++17 (pinocchio, ProxSuite): install "
                      "a compiler (Debian/Ubuntu: apt install g++; macOS: xcode-select --install) and retry.")
endif()
enable_language(CXX)
if((CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 9) OR
   (CMAKE_CXX_COMPILER_ID MATCHES "Clang" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 10))
  message(FATAL_ERROR "qposc: ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} is too old for C++17; "
                      "use g++ >= 9 or clang >= 10")
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)

# pinocchio, ProxSuite, Eigen, cereal and urdfdom install their CMake packages under cmeel.prefix
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import os, sys; print(next(os.path.join(p, 'cmeel.prefix') for p in sys.path if os.path.isdir(os.path.join(p, 'cmeel.prefix', 'lib', 'cmake', 'pinocchio'))))"
  OUTPUT_VARIABLE QPOSC_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _cmeel_rc)
if(NOT _cmeel_rc EQUAL 0)
  message(FATAL_ERROR "pinocchio's CMake package (cmeel.prefix) was not found: install the build requirements of "
                      "pyproject.toml (pip install pin proxsuite cmeel-eigen cmeel-cereal cmeel-urdfdom-headers)")
endif()
list(APPEND CMAKE_PREFIX_PATH "${QPOSC_CMEEL_PREFIX}")
find_package(pinocchio CONFIG REQUIRED)
find_package(proxsuite CONFIG REQUIRED COMPONENTS proxsuite)
# coal (pinocchio's collision library, installed with it): the distances of the collision rows. Its shared library
# is the one the pin wheel brings (osc imports pinocchio first, which loads it; the RPATH finds it too)
find_package(coal CONFIG REQUIRED)

execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir OUTPUT_VARIABLE nanobind_ROOT
                OUTPUT_STRIP_TRAILING_WHITESPACE)
find_package(nanobind CONFIG REQUIRED)

set(CORE src/qposc_core)
# the controller core: Eigen only, except model.cpp (pinocchio) and solver.cpp (ProxSuite)
add_library(qposc_core_lib STATIC
  ${CORE}/model.cpp
  ${CORE}/solver.cpp
  ${CORE}/geometry.cpp
  ${CORE}/contact.cpp
  ${CORE}/formulation.cpp
  ${CORE}/controller.cpp
  ${CORE}/tasks/frame.cpp
  ${CORE}/tasks/posture.cpp
  ${CORE}/tasks/com.cpp
  ${CORE}/tasks/momentum.cpp
  ${CORE}/tasks/force.cpp
  ${CORE}/tasks/hybrid.cpp
  ${CORE}/tasks/impedance.cpp
  ${CORE}/tasks/limits.cpp
  ${CORE}/tasks/collision.cpp)
set_target_properties(qposc_core_lib PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(qposc_core_lib PUBLIC ${CORE})
# headers only: the extension links no pinocchio, Boost or ProxSuite library (it rebuilds the model from its
# parameters), so any pinocchio at run time works with it; its one shared library is coal's (the collision rows),
# the one the installed pin brings. pinocchio_headers would also link
# Boost::serialization: take its include directories and definitions alone.
get_target_property(QPOSC_PIN_INCLUDES pinocchio::pinocchio_headers INTERFACE_INCLUDE_DIRECTORIES)
get_target_property(QPOSC_PIN_DEFINITIONS pinocchio::pinocchio_headers INTERFACE_COMPILE_DEFINITIONS)
target_include_directories(qposc_core_lib SYSTEM PUBLIC ${QPOSC_PIN_INCLUDES})
target_compile_definitions(qposc_core_lib PUBLIC ${QPOSC_PIN_DEFINITIONS})
target_link_libraries(qposc_core_lib PUBLIC Eigen3::Eigen Boost::boost proxsuite::proxsuite coal::coal)
# no -march=native: the wheel must run on any x86-64, and SSE2 Eigen code keeps the QP bit-reproducible
target_compile_options(qposc_core_lib PRIVATE -Wall -Wno-deprecated-declarations)
target_compile_definitions(qposc_core_lib PUBLIC NDEBUG)

# the release module is stripped; -DQPOSC_NOSTRIP=ON keeps its symbols (perf, gdb)
option(QPOSC_NOSTRIP "keep the symbols of osc._core (profiling)" OFF)
set(QPOSC_NB_OPTIONS NB_STATIC)
if(QPOSC_NOSTRIP)
  list(APPEND QPOSC_NB_OPTIONS NOSTRIP)
endif()
nanobind_add_module(_core ${QPOSC_NB_OPTIONS}
  ${CORE}/bindings/module.cpp
  ${CORE}/bindings/tasks.cpp
  ${CORE}/bindings/py_task.cpp
  ${CORE}/bindings/arrays.cpp
  ${CORE}/bindings/numpy_api.cpp)
target_link_libraries(_core PRIVATE qposc_core_lib)
if(NOT APPLE)
  target_link_options(_core PRIVATE -Wl,--as-needed)
endif()
# coal's library sits in the cmeel prefix beside osc in site-packages
set_target_properties(_core PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib" BUILD_WITH_INSTALL_RPATH ON)
install(TARGETS _core LIBRARY DESTINATION osc)
