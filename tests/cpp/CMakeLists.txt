# C++ checks of the installed library (tests/test_cpp.py builds them against
# elregion.cmake_dir()): no heap allocation inside any built-in controller's calls (alloc_check),
# and the ros2_control plugin driven on stand-in ROS headers (ros2_check).
cmake_minimum_required(VERSION 3.18)
project(elregion_cpp_checks LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(elregion CONFIG REQUIRED)
add_executable(alloc_check alloc_check.cpp)
target_link_libraries(alloc_check PRIVATE elregion::core)

# The ros2_control plugin's own source (examples/ros2_control), compiled against stand-ins of
# the few ROS 2 headers it includes (ros2_stub/: ROS 2 is not installable here), and driven as
# the controller manager drives it.
set(ROS2_EXAMPLE "${CMAKE_CURRENT_SOURCE_DIR}/../../examples/ros2_control")
add_executable(ros2_check ros2_check.cpp "${ROS2_EXAMPLE}/src/elregion_controller.cpp")
target_include_directories(ros2_check PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/ros2_stub/include"
                           "${ROS2_EXAMPLE}/include")
target_link_libraries(ros2_check PRIVATE elregion::core)

# Not a check: the machine's own timing tail beside the hardware call's (docs/results/speed.md).
add_executable(machine_jitter machine_jitter.cpp)
