# elregion's compiled core: the shared library elregion_core (libelregion: src/core, public
# headers in src/include/elregion; Eigen in its headers, Pinocchio and Boost.JSON only inside),
# installed with a CMake package for C++ programs (find_package(elregion) -> elregion::core),
# and the nanobind module elregion._core (src/python), which links it. The core links the `pin` wheel's Pinocchio library
# (pinocchio::pinocchio_default through the wheel's CMake config under its cmeel prefix) and calls
# its explicitly instantiated algorithms; the extension finds that library at run time through
# its RPATH into the installed cmeel prefix, so it needs the exact `pin` version it was built
# with (pyproject.toml pins it).
cmake_minimum_required(VERSION 3.18)
project(elregion_core LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
# -O2: as fast here as -O3 and quicker to compile; no -march, so the wheel runs on any x86-64.
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT COMMAND_ERROR_IS_FATAL ANY)
find_package(nanobind CONFIG REQUIRED)

# The cmeel prefix of the build environment: the pin wheel's Pinocchio (library, headers, CMake
# config) with its dependencies, and cmeel-eigen's Eigen.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE CMEEL_PREFIX ERROR_QUIET
  COMMAND_ERROR_IS_FATAL ANY)
list(APPEND CMAKE_PREFIX_PATH "${CMEEL_PREFIX}")
find_package(pinocchio CONFIG REQUIRED)

# Boost.JSON (the cmeel prefix's, a dependency of the pin wheel) reads specs and exported
# controller files, inside the library only.
set(Boost_USE_DEBUG_RUNTIME OFF)  # the cmeel build is a release one
find_package(boost_json CONFIG REQUIRED)
find_package(Threads REQUIRED)  # the deadline loop's thread (realtime.cpp)

# One compile job per core: on 2 cores the two longest units, the core's and Pinocchio's (about
# 50 s of CPU each), run side by side and the bindings follow, instead of ninja's default of
# three jobs on two cores, which left one unit to finish alone (with the -O1 below, the compile
# alone on this 2-core machine, old and new interleaved: 72.2 → 64.7 s and 62.5 → 52.8 s).
cmake_host_system_information(RESULT ELREGION_CORES QUERY NUMBER_OF_LOGICAL_CORES)
set_property(GLOBAL APPEND PROPERTY JOB_POOLS elregion_compile=${ELREGION_CORES})
set(CMAKE_JOB_POOL_COMPILE elregion_compile)

# The library C++ programs link (elregion::core): libelregion.so in the wheel's elregion/lib,
# beside its headers (elregion/include) and CMake package (elregion/cmake). The rest of the core
# sees Eigen only; the units that call Pinocchio are the object library elregion_pinocchio, with
# the SVD (linalg.cpp, Eigen only: its 15 s of CPU there balance the two units; how each target
# is compiled: ELREGION_UNITY below). The two are defined before the bindings, whose compile
# ninja then starts after theirs.
add_library(elregion_core SHARED $<TARGET_OBJECTS:elregion_pinocchio>
  src/core/plant.cpp src/core/fuzzy.cpp src/core/regions.cpp src/core/pull.cpp
  src/core/afrbc_parts.cpp src/core/afrbc.cpp src/core/baselines.cpp src/core/trajectory.cpp
  src/core/ik.cpp src/core/loop.cpp src/core/controller.cpp src/core/specs.cpp
  src/core/controller_file.cpp src/core/realtime.cpp src/core/safety.cpp)
add_library(elregion_pinocchio OBJECT src/core/model_io.cpp src/core/arm.cpp
            src/core/measure.cpp src/core/linalg.cpp)
target_include_directories(elregion_pinocchio PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src/include>")
target_link_libraries(elregion_pinocchio PUBLIC pinocchio::pinocchio_default)
set_target_properties(elregion_pinocchio PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(elregion_core PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src/include>"
  "$<INSTALL_INTERFACE:elregion/include>")
target_link_libraries(elregion_core PUBLIC Eigen3::Eigen
                      PRIVATE pinocchio::pinocchio_default Boost::json Threads::Threads)
set_target_properties(elregion_core PROPERTIES
  OUTPUT_NAME elregion EXPORT_NAME core
  BUILD_RPATH "${CMEEL_PREFIX}/lib"
  INSTALL_RPATH "$ORIGIN/../../cmeel.prefix/lib")

# NOMINSIZE: nanobind would add -Os (after -O2), which slows Eigen several-fold.
nanobind_add_module(_core NOMINSIZE NB_STATIC src/python/module.cpp src/python/common.cpp
                    src/python/bind_law.cpp src/python/bind_controllers.cpp
                    src/python/bind_paths.cpp)
target_include_directories(_core PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src/core")
# The bindings and nanobind's own library convert arguments and dispatch calls; the law and the
# loop they call are in elregion_core (-O2). -O1 here compiles them a quarter faster; the
# hardware call from Python (Controller.step, `elregion bench`) showed no difference.
target_compile_options(_core PRIVATE -O1)
target_compile_options(nanobind-static PRIVATE -O1)

# Two ways to compile the same sources. ELREGION_UNITY (on by default: every `pip install`)
# compiles each target as one translation unit: Eigen's and Pinocchio's templates are
# instantiated once instead of once per file, which cuts the CPU of a fresh build by 40 %. Off
# (the developers' loop, docs/getting-started.md: -Ccmake.define.ELREGION_UNITY=OFF), every file
# is its own unit, with the headers precompiled once per target, so touching one file
# recompiles that file alone.
option(ELREGION_UNITY "compile each target as one translation unit" ON)
if(ELREGION_UNITY)
  set_target_properties(elregion_pinocchio elregion_core _core nanobind-static PROPERTIES
    UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
else()
  target_precompile_headers(elregion_pinocchio PRIVATE <pinocchio/multibody/data.hpp>
                            <pinocchio/multibody/model.hpp> <Eigen/Dense>)
  target_precompile_headers(elregion_core PRIVATE <Eigen/Dense> <Eigen/SVD> <Eigen/Eigenvalues>
                            <vector> <string> <memory>)
endif()
target_link_libraries(_core PRIVATE elregion_core Boost::json)
set_target_properties(_core PROPERTIES
  BUILD_RPATH "${CMAKE_CURRENT_BINARY_DIR};${CMEEL_PREFIX}/lib"
  INSTALL_RPATH "$ORIGIN/lib;$ORIGIN/../cmeel.prefix/lib")
install(TARGETS _core LIBRARY DESTINATION elregion)
install(TARGETS elregion_core EXPORT elregionTargets LIBRARY DESTINATION elregion/lib)
install(DIRECTORY src/include/elregion DESTINATION elregion/include)
install(EXPORT elregionTargets NAMESPACE elregion:: DESTINATION elregion/cmake)
include(CMakePackageConfigHelpers)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/elregionConfigVersion.cmake"
  VERSION "${SKBUILD_PROJECT_VERSION}" COMPATIBILITY ExactVersion)
install(FILES cmake/elregionConfig.cmake "${CMAKE_CURRENT_BINARY_DIR}/elregionConfigVersion.cmake"
        DESTINATION elregion/cmake)
# The bundled robots and configurations travel inside the package (elregion/resources.py).
install(DIRECTORY robots/ DESTINATION elregion/_data/robots)
install(DIRECTORY configs/ DESTINATION elregion/_data/configs)
