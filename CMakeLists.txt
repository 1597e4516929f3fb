# The compiled kernel of taskqp: the lexicographic cascade, the weighted QP and
# a dense Goldfarb-Idnani QP solver, in C++17 with Eigen, bound with nanobind.
# Built by scikit-build-core from pip-only build requirements (pyproject.toml).
cmake_minimum_required(VERSION 3.18...3.31)
project(${SKBUILD_PROJECT_NAME} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)

# Eigen's headers: the cmeel-eigen wheel of the build environment (a build
# requirement), else an Eigen the system provides.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import os, sys; print(next((os.path.join(p, 'cmeel.prefix', 'include', 'eigen3') for p in sys.path if os.path.isfile(os.path.join(p, 'cmeel.prefix', 'include', 'eigen3', 'Eigen', 'Core'))), ''))"
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE TASKQP_EIGEN_DIR)
if(TASKQP_EIGEN_DIR STREQUAL "")
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  get_target_property(TASKQP_EIGEN_DIR Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
endif()
message(STATUS "taskqp: Eigen headers from ${TASKQP_EIGEN_DIR}")

nanobind_add_module(
  _kernel NB_STATIC
  cpp/bindings.cpp
  cpp/qp.cpp
  cpp/level_split.cpp
  cpp/cascade.cpp
  cpp/weighted.cpp
  cpp/se3.cpp
  cpp/frame_rows.cpp
  cpp/broad_phase.cpp
  cpp/damper_rows.cpp)
target_include_directories(_kernel SYSTEM PRIVATE "${TASKQP_EIGEN_DIR}")
target_include_directories(_kernel PRIVATE cpp)
# Small dense matrices: Eigen's run-time debug checks off, and by default the
# build machine's own vector instructions (3x faster products at these sizes).
# A wheel meant for other machines is built with -C cmake.define.TASKQP_NATIVE=OFF.
option(TASKQP_NATIVE "Compile for the build machine's CPU (-march=native)" ON)
target_compile_definitions(_kernel PRIVATE EIGEN_NO_DEBUG EIGEN_MPL2_ONLY)
target_compile_options(_kernel PRIVATE -O3)
if(TASKQP_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native TASKQP_HAS_MARCH_NATIVE)
  if(TASKQP_HAS_MARCH_NATIVE)
    target_compile_options(_kernel PRIVATE -march=native)
  endif()
endif()
install(TARGETS _kernel LIBRARY DESTINATION taskqp)

# The compiled collision scene (cpp/collision/): a module of its own, linked to coal,
# built when the build environment has coal's C++ library (the libcoal wheel, a build
# requirement). At run time taskqp uses it only if the coal it imports is the version
# it was built against (taskqp/collision_kernel.py); else the scene queries coal
# through pinocchio.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import os, sys; print(next((os.path.join(p, 'cmeel.prefix') for p in sys.path if os.path.isfile(os.path.join(p, 'cmeel.prefix', 'lib', 'cmake', 'coal', 'coalConfig.cmake'))), ''))"
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE TASKQP_CMEEL_PREFIX)
if(NOT TASKQP_CMEEL_PREFIX STREQUAL "")
  list(APPEND CMAKE_PREFIX_PATH "${TASKQP_CMEEL_PREFIX}")
  set(BOOST_ROOT "${TASKQP_CMEEL_PREFIX}")
  find_package(coal CONFIG QUIET)
endif()
if(coal_FOUND)
  message(STATUS "taskqp: compiled collision scene against coal ${coal_VERSION} (${TASKQP_CMEEL_PREFIX})")
  nanobind_add_module(
    _collision NB_STATIC
    cpp/collision/bindings.cpp
    cpp/collision/coal_scene.cpp
    cpp/broad_phase.cpp
    cpp/damper_rows.cpp)
  target_include_directories(_collision SYSTEM PRIVATE "${TASKQP_EIGEN_DIR}")
  target_include_directories(_collision PRIVATE cpp)
  target_link_libraries(_collision PRIVATE coal::coal)
  target_compile_definitions(_collision PRIVATE EIGEN_NO_DEBUG)
  target_compile_options(_collision PRIVATE -O3)
  if(TASKQP_NATIVE AND TASKQP_HAS_MARCH_NATIVE)
    target_compile_options(_collision PRIVATE -march=native)
  endif()
  # libcoal.so sits in site-packages/cmeel.prefix/lib, next to the taskqp package.
  set_target_properties(_collision PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib")
  install(TARGETS _collision LIBRARY DESTINATION taskqp)
else()
  message(STATUS "taskqp: no coal C++ library in the build environment; the collision scene queries coal through pinocchio")
endif()
