# duav_core: plant, controllers, fuzzy system, references, metrics, command chain, config and the
# experiment loop. Sources are collected per folder so that each part lives in its own room.
file(GLOB_RECURSE DUAV_CORE_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp")
add_library(duav_core ${DUAV_CORE_SOURCES})
add_library(duav::core ALIAS duav_core)
target_include_directories(duav_core PUBLIC
  "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include;${PROJECT_BINARY_DIR}/generated>"
  "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_link_libraries(duav_core
  PUBLIC Eigen3::Eigen Threads::Threads
  PUBLIC yaml-cpp
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::arkode_shared SUNDIALS::nvecserial_shared nlohmann_json::nlohmann_json)
set_target_properties(duav_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Further parts (telemetry, protocol, serial) bring their own CMakeLists.txt.
foreach(part protocol telemetry serial runner)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt")
    add_subdirectory(${part})
  endif()
endforeach()

# Everything an application or test may link.
add_library(duav_all INTERFACE)
add_library(duav::all ALIAS duav_all)
target_link_libraries(duav_all INTERFACE duav_core)
foreach(lib duav_protocol duav_telemetry duav_serial duav_runner)
  if(TARGET ${lib})
    target_link_libraries(duav_all INTERFACE ${lib})
  endif()
endforeach()
