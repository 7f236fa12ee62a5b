# elregion's compiled core (elregion._core), built by `pip install .` through scikit-build-core.
# Pinocchio is used header-only from the pin wheel in the build environment (its headers and
# Boost's; Eigen from cmeel-eigen): no Pinocchio library is linked, so the extension does not
# depend on where pin is installed at run time. The Python code is the reference (elregion/core.py).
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

# The cmeel prefix of the build environment: pin's headers, Boost's, and cmeel-eigen's Eigen.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE CMEEL_PREFIX ERROR_QUIET
  COMMAND_ERROR_IS_FATAL ANY)
if(NOT EXISTS "${CMEEL_PREFIX}/include/pinocchio/algorithm/aba.hpp")
  message(FATAL_ERROR "Pinocchio's headers not found under '${CMEEL_PREFIX}' (pip install pin)")
endif()
if(NOT EXISTS "${CMEEL_PREFIX}/include/eigen3/Eigen/Core")
  message(FATAL_ERROR "Eigen not found under '${CMEEL_PREFIX}' (pip install cmeel-eigen)")
endif()

# NOMINSIZE: nanobind would add -Os (after -O2), which slows Eigen and Pinocchio several-fold.
nanobind_add_module(_core NOMINSIZE NB_STATIC src/module.cpp src/plant.cpp src/arm.cpp
                    src/controllers.cpp src/loop.cpp src/afrbc.cpp src/measure.cpp)
target_include_directories(_core SYSTEM PRIVATE "${CMEEL_PREFIX}/include"
                           "${CMEEL_PREFIX}/include/eigen3")
# Pinocchio's own interface definitions (its boost::variant of joints is sized by these).
target_compile_definitions(_core PRIVATE BOOST_MPL_LIMIT_LIST_SIZE=30
                           BOOST_MPL_LIMIT_VECTOR_SIZE=30 BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS
                           BOOST_FUSION_INVOKE_MAX_ARITY=12)
install(TARGETS _core LIBRARY DESTINATION elregion)
# The bundled robots and configurations travel inside the package (elregion/resources.py).
install(DIRECTORY robots/ DESTINATION elregion/_data/robots)
install(DIRECTORY configs/ DESTINATION elregion/_data/configs)
