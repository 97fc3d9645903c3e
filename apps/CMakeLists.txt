# duav_run: main.cpp dispatches to one file per mode (simulation, rig, compare, ...).
file(GLOB DUAV_RUN_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/duav_run/*.cpp")
add_executable(duav_run ${DUAV_RUN_SOURCES})
# yaml-cpp: --compare reads the runs' effective configs back to compare them (mode_compare.cpp).
target_link_libraries(duav_run PRIVATE duav::all Boost::program_options yaml-cpp)

# Further applications (e.g. the Arduino emulator) add themselves through apps/*.cmake.
file(GLOB _duav_app_fragments CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cmake")
foreach(fragment ${_duav_app_fragments})
  include(${fragment})
endforeach()
