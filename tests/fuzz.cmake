# The libFuzzer targets (fuzz/CMakeLists.txt), built with clang as a project of their own when
# clang is installed, and the config loader's run briefly as a test (fuzz.config: 5 s from its
# seed corpus and what earlier runs added in <build>/fuzz/config_corpus). Long runs:
# fuzz/run.sh config [SECONDS] for the config loader, fuzz/run.sh decoder [SECONDS] [RUNS] for
# the decoder.
find_program(DUAV_CLANGXX clang++)
find_program(DUAV_CLANG clang)
if(NOT DUAV_CLANGXX OR NOT DUAV_CLANG)
  message(STATUS "clang not found: the fuzz targets and tests fuzz.* are skipped")
  return()
endif()
include(ExternalProject)
set(DUAV_FUZZ_BUILD "${PROJECT_BINARY_DIR}/fuzz")
set(_duav_fuzz_args -DCMAKE_CXX_COMPILER=${DUAV_CLANGXX} -DCMAKE_C_COMPILER=${DUAV_CLANG})
if(CMAKE_CXX_COMPILER_LAUNCHER)
  list(APPEND _duav_fuzz_args -DCMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}
    -DCMAKE_C_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER})
endif()
ExternalProject_Add(duav_fuzz
  SOURCE_DIR "${PROJECT_SOURCE_DIR}/fuzz"
  BINARY_DIR "${DUAV_FUZZ_BUILD}"
  CMAKE_GENERATOR "${CMAKE_GENERATOR}"
  CMAKE_ARGS ${_duav_fuzz_args}
  BUILD_ALWAYS ON
  INSTALL_COMMAND ""
  EXCLUDE_FROM_ALL OFF)

add_test(NAME fuzz.config COMMAND bash ${PROJECT_SOURCE_DIR}/fuzz/run.sh config 5)
set_tests_properties(fuzz.config PROPERTIES
  ENVIRONMENT "DUAV_FUZZ_BUILD=${DUAV_FUZZ_BUILD};DUAV_FUZZ_PREBUILT=1" LABELS fuzz TIMEOUT 120)
