# The compiled kernel of taskqp: the lexicographic cascade, the weighted QP and
# a dense Goldfarb-Idnani QP solver, in C++17 with Eigen, bound with nanobind.
# Built by scikit-build-core from pip-only build requirements (pyproject.toml).
#
# pyproject.toml keeps the build directory (build/<wheel tag>), so a second
# `pip install` (another extra, an editable install after a plain one) only
# recompiles what changed; see docs/guides/building.rst.
# 3.21: file(COPY_FILE ... ONLY_IF_DIFFERENT), for the header mirrors below.
cmake_minimum_required(VERSION 3.21...3.31)
project(${SKBUILD_PROJECT_NAME} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# ccache, when the machine has it, makes a build in a fresh clone or after
# `git clean` cheap too. Paths are hashed relative to the source tree, so two
# clones share the cache. -C cmake.define.TASKQP_CCACHE=OFF turns it off.
option(TASKQP_CCACHE "Compile through ccache when it is found" ON)
# (env, not cmake -E env: a cmake from PyPI moves with the build environment, and a
# changed compile command would recompile everything.)
find_program(TASKQP_CCACHE_PROGRAM ccache)
find_program(TASKQP_ENV_PROGRAM env)
if(TASKQP_CCACHE AND TASKQP_CCACHE_PROGRAM AND TASKQP_ENV_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER
      "${TASKQP_ENV_PROGRAM};CCACHE_BASEDIR=${CMAKE_SOURCE_DIR};${TASKQP_CCACHE_PROGRAM}")
  message(STATUS "taskqp: compiling through ${TASKQP_CCACHE_PROGRAM}")
endif()

# The header mirrors (cmake/mirror.cmake): the paths of the build requirements' and
# the linked libraries' headers stay put from one pip install to the next.
include(cmake/mirror.cmake)
set(TASKQP_DEPS "${CMAKE_BINARY_DIR}/deps")

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "import nanobind, os; print(os.path.dirname(nanobind.__file__))"
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE _nanobind_dir COMMAND_ERROR_IS_FATAL ANY)
taskqp_mirror("${_nanobind_dir}" "${TASKQP_DEPS}/nanobind")
set(nanobind_DIR "${TASKQP_DEPS}/nanobind/cmake" CACHE PATH "nanobind's CMake files (mirrored)" FORCE)
find_package(nanobind CONFIG REQUIRED)

# Eigen's headers: the cmeel-eigen wheel of the build environment (a build
# requirement), mirrored with its CMake files (coal's CMake package asks for
# Eigen3 too), else an Eigen the system provides.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import os, sys; print(next((os.path.join(p, 'cmeel.prefix') for p in sys.path if os.path.isfile(os.path.join(p, 'cmeel.prefix', 'include', 'eigen3', 'Eigen', 'Core'))), ''))"
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE _eigen_prefix)
if(NOT _eigen_prefix STREQUAL "")
  taskqp_mirror("${_eigen_prefix}/include/eigen3" "${TASKQP_DEPS}/eigen/include/eigen3")
  taskqp_mirror("${_eigen_prefix}/share/eigen3/cmake" "${TASKQP_DEPS}/eigen/share/eigen3/cmake")
  set(Eigen3_DIR "${TASKQP_DEPS}/eigen/share/eigen3/cmake" CACHE PATH "Eigen's CMake files (mirrored)" FORCE)
endif()
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
get_target_property(TASKQP_EIGEN_DIR Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
message(STATUS "taskqp: Eigen ${Eigen3_VERSION} headers from ${TASKQP_EIGEN_DIR}")

# Small dense matrices: Eigen's run-time debug checks off, and by default the
# build machine's own vector instructions (3x faster products at these sizes).
# A wheel meant for other machines is built with -C cmake.define.TASKQP_NATIVE=OFF.
option(TASKQP_NATIVE "Compile for the build machine's CPU (-march=native)" ON)
set(TASKQP_CXX_FLAGS -O3)
if(TASKQP_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native TASKQP_HAS_MARCH_NATIVE)
  if(TASKQP_HAS_MARCH_NATIVE)
    list(APPEND TASKQP_CXX_FLAGS -march=native)
  endif()
endif()

# Every target of ours compiles with the same flags and definitions: nanobind's
# own -Os comes first on the line, these win.
function(taskqp_compile_like_kernel target)
  target_include_directories(${target} SYSTEM PRIVATE "${TASKQP_EIGEN_DIR}")
  target_include_directories(${target} PRIVATE cpp)
  target_compile_definitions(${target} PRIVATE EIGEN_NO_DEBUG)
  target_compile_options(${target} PRIVATE ${TASKQP_CXX_FLAGS})
endfunction()

# The broad phase and the damper rows serve both modules: compiled once.
add_library(taskqp_geometry OBJECT cpp/collision/broad_phase.cpp cpp/collision/damper_rows.cpp)
set_target_properties(taskqp_geometry PROPERTIES
  POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
taskqp_compile_like_kernel(taskqp_geometry)
target_compile_definitions(taskqp_geometry PRIVATE EIGEN_MPL2_ONLY)

# The cascade, the weighted QP and the frame rows serve the kernel and the one-call
# step (taskqp._step, below): compiled once, linked into both.
add_library(taskqp_solvers OBJECT
  cpp/kernel/qp.cpp
  cpp/kernel/level_split.cpp
  cpp/kernel/cascade.cpp
  cpp/kernel/weighted.cpp
  cpp/rows/se3.cpp
  cpp/rows/frame_rows.cpp)
set_target_properties(taskqp_solvers PROPERTIES
  POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
taskqp_compile_like_kernel(taskqp_solvers)
target_compile_definitions(taskqp_solvers PRIVATE EIGEN_MPL2_ONLY)

nanobind_add_module(
  _kernel NB_STATIC
  cpp/kernel/bindings.cpp)
taskqp_compile_like_kernel(_kernel)
target_compile_definitions(_kernel PRIVATE EIGEN_MPL2_ONLY)
target_link_libraries(_kernel PRIVATE taskqp_geometry taskqp_solvers)
install(TARGETS _kernel LIBRARY DESTINATION taskqp)

# The compiled collision scene (cpp/collision/): a module of its own, linked to
# coal, built when coal's C++ library (the libcoal wheel) is at hand. It is built
# against the libcoal and Boost of the environment it is installed into when that
# has them (build_support/cmeel_prefix.py; the backend then does not even install
# libcoal into the build environment), else against the build environment's. At
# run time taskqp uses it only if the coal it imports is the version it was built
# against (taskqp/kernel/collision.py); else the scene queries coal through pinocchio.
execute_process(
  COMMAND "${Python_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/build_support/cmeel_prefix.py" coal
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE _coal_found COMMAND_ERROR_IS_FATAL ANY)
if(NOT _coal_found STREQUAL "")
  list(GET _coal_found 0 TASKQP_CMEEL_PREFIX)
  list(GET _coal_found 1 _coal_from)
  list(PREPEND CMAKE_PREFIX_PATH "${TASKQP_CMEEL_PREFIX}")
  set(BOOST_ROOT "${TASKQP_CMEEL_PREFIX}")
  find_package(coal CONFIG QUIET PATHS "${TASKQP_CMEEL_PREFIX}" NO_DEFAULT_PATH)
endif()
if(coal_FOUND)
  message(STATUS "taskqp: compiled collision scene against coal ${coal_VERSION} of the ${_coal_from} environment (${TASKQP_CMEEL_PREFIX})")
  taskqp_mirror_prefix_headers("${TASKQP_CMEEL_PREFIX}")
  nanobind_add_module(
    _collision NB_STATIC
    cpp/collision/bindings.cpp
    cpp/collision/coal_scene.cpp)
  taskqp_compile_like_kernel(_collision)
  target_link_libraries(_collision PRIVATE taskqp_geometry coal::coal)
  # libcoal.so sits in site-packages/cmeel.prefix/lib, next to the taskqp package.
  set_target_properties(_collision PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib")
  install(TARGETS _collision LIBRARY DESTINATION taskqp)
else()
  message(STATUS "taskqp: no coal C++ library in the target or build environment; the collision scene queries coal through pinocchio")
endif()

# The one-call step (cpp/step/): a module of its own, linked to Pinocchio's C++
# library (the libpinocchio wheel), so that a Pinocchio which does not match the
# runtime's pin disables only it (taskqp/kernel/step.py) and the kernel keeps
# working. Built against the libpinocchio and Boost of the environment it is
# installed into when that has them (the pin wheel brings them), else against the
# build environment's (build_support/taskqp_backend.py then asks for libpinocchio).
# Pinocchio's CMake package also asks for urdfdom's headers, which no runtime
# environment has: the cmeel-urdfdom-headers build requirement brings them.
execute_process(
  COMMAND "${Python_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/build_support/cmeel_prefix.py" pinocchio
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE _pinocchio_found COMMAND_ERROR_IS_FATAL ANY)
execute_process(
  COMMAND "${Python_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/build_support/cmeel_prefix.py" urdfdom_headers
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE _urdfdom_headers_found COMMAND_ERROR_IS_FATAL ANY)
option(TASKQP_STEP "Build the one-call step (taskqp._step) when Pinocchio's C++ library is found" ON)
if(TASKQP_STEP AND NOT _pinocchio_found STREQUAL "")
  list(GET _pinocchio_found 0 TASKQP_PINOCCHIO_PREFIX)
  list(GET _pinocchio_found 1 _pinocchio_from)
  if(NOT _urdfdom_headers_found STREQUAL "")
    list(GET _urdfdom_headers_found 0 _urdfdom_headers_prefix)
    list(APPEND CMAKE_PREFIX_PATH "${_urdfdom_headers_prefix}")
  endif()
  list(PREPEND CMAKE_PREFIX_PATH "${TASKQP_PINOCCHIO_PREFIX}")
  set(BOOST_ROOT "${TASKQP_PINOCCHIO_PREFIX}")
  find_package(pinocchio CONFIG QUIET PATHS "${TASKQP_PINOCCHIO_PREFIX}" NO_DEFAULT_PATH)
endif()
if(pinocchio_FOUND)
  message(STATUS "taskqp: one-call step against pinocchio ${pinocchio_VERSION} of the ${_pinocchio_from} environment (${TASKQP_PINOCCHIO_PREFIX})")
  taskqp_mirror_prefix_headers("${TASKQP_PINOCCHIO_PREFIX}")
  nanobind_add_module(
    _step NB_STATIC
    cpp/step/bindings.cpp
    cpp/step/hard_check.cpp
    cpp/step/ik_loop.cpp
    cpp/step/step.cpp
    cpp/step/model_transfer.cpp
    cpp/step/solvers.cpp)
  # Not taskqp_compile_like_kernel's -march=native: these files share Pinocchio's
  # fixed-size Eigen types (Model, Data) with libpinocchio, built for any x86-64, and
  # wider vector instructions would change those types' alignment, hence their layout.
  # The solvers they call are the kernel's (native) objects: dynamic Eigen types only.
  target_include_directories(_step SYSTEM PRIVATE "${TASKQP_EIGEN_DIR}")
  target_include_directories(_step PRIVATE cpp)
  target_compile_definitions(_step PRIVATE EIGEN_NO_DEBUG)
  target_compile_options(_step PRIVATE -O2)
  # The solvers' factory (cpp/step/solvers.cpp) is compiled as the solvers are.
  set_source_files_properties(cpp/step/solvers.cpp PROPERTIES COMPILE_OPTIONS "${TASKQP_CXX_FLAGS}")
  # The position-level projection (its box QP compiled as the solvers are).
  target_sources(_step PRIVATE cpp/step/projection.cpp cpp/step/projection_bindings.cpp
                               cpp/step/projection_qp.cpp)
  set_source_files_properties(cpp/step/projection_qp.cpp PROPERTIES COMPILE_OPTIONS "${TASKQP_CXX_FLAGS}")
  target_link_libraries(_step PRIVATE taskqp_solvers pinocchio::pinocchio_default)
  set_target_properties(_step PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib")
  install(TARGETS _step LIBRARY DESTINATION taskqp)
else()
  message(STATUS "taskqp: no Pinocchio C++ library (libpinocchio) found; no one-call step, the kernel steps from Python")
endif()
