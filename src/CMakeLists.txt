# duav_core: plant, controllers, fuzzy system, references, metrics, command chain, config and the
# experiment loop. Sources are collected per folder so that each part lives in its own room.
file(GLOB_RECURSE DUAV_CORE_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp")
add_library(duav_core ${DUAV_CORE_SOURCES})
add_library(duav::core ALIAS duav_core)
target_include_directories(duav_core PUBLIC
  "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include;${PROJECT_BINARY_DIR}/generated>"
  "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
# yaml-cpp is private: only the config readers parse YAML, and no public header includes it
# (config_reader.hpp declares YAML::Node and nothing more). A target that includes yaml-cpp
# itself links it itself.
target_link_libraries(duav_core
  PUBLIC Eigen3::Eigen Threads::Threads
  PRIVATE yaml-cpp SUNDIALS::cvode_shared SUNDIALS::arkode_shared SUNDIALS::nvecserial_shared
          nlohmann_json::nlohmann_json)
set_target_properties(duav_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The other parts, each with its own CMakeLists.txt.
add_subdirectory(protocol)
add_subdirectory(telemetry)
add_subdirectory(serial)
add_subdirectory(runner)

# Everything an application or test may link.
add_library(duav_all INTERFACE)
add_library(duav::all ALIAS duav_all)
target_link_libraries(duav_all INTERFACE duav_core duav_protocol duav_telemetry duav_serial
  duav_runner)
