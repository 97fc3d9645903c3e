# Each tests/unit/test_<area>.cpp is one GoogleTest executable; its tests are discovered by CTest.
file(GLOB DUAV_UNIT_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.cpp")
foreach(source ${DUAV_UNIT_TESTS})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE duav::all GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    DUAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}" DUAV_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endforeach()
# The tests that build or read YAML trees themselves (duav::core keeps yaml-cpp private).
target_link_libraries(test_serial PRIVATE yaml-cpp)
target_link_libraries(test_sweep PRIVATE yaml-cpp)

# Integration tests (real processes: duav_run, lcm-logger, the emulator) add themselves through
# tests/*.cmake.
file(GLOB _duav_test_fragments CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cmake")
foreach(fragment ${_duav_test_fragments})
  include(${fragment})
endforeach()
