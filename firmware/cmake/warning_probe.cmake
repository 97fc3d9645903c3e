# ctest firmware.warning_fails_build (cmake -P): configures the firmware with one extra source
# that draws a warning and expects the build to fail, so that "warnings are errors" is a tested
# property of the firmware build rather than a flag someone may drop.
# Inputs: SOURCE_DIR (firmware/), BINARY_DIR (scratch).
file(REMOVE_RECURSE "${BINARY_DIR}")
execute_process(
  COMMAND "${CMAKE_COMMAND}" -S "${SOURCE_DIR}" -B "${BINARY_DIR}"
          "-DCMAKE_TOOLCHAIN_FILE=${SOURCE_DIR}/cmake/avr-gcc.cmake" -DCMAKE_BUILD_TYPE=MinSizeRel
          "-DDUAV_FW_EXTRA_SOURCES=${SOURCE_DIR}/cmake/warning_probe.c"
  RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "configuring the firmware failed")
endif()
execute_process(COMMAND "${CMAKE_COMMAND}" --build "${BINARY_DIR}"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0)
  message(FATAL_ERROR "the firmware built although a source warns: -Werror is not in effect")
endif()
if(NOT "${out}${err}" MATCHES "unused-variable")
  message(FATAL_ERROR "the firmware build failed, but not on the probe's warning:\n${out}${err}")
endif()
message(STATUS "a warning failed the firmware build, as it must")
file(REMOVE_RECURSE "${BINARY_DIR}")
