# The telemetry field table (python/duav/columns.csv, docs/telemetry.md "Telemetry fields") as the
# C++ X-macro DUAV_TELEMETRY_FIELDS, which the CSV writer (src/core/output/csv_sink.cpp) and the
# LCM sinks (src/telemetry/lcm_sinks.cpp) expand. Generated when CMake configures, and again
# whenever the table or its reader changes. python/duav/columns.py needs only Python's standard
# library: the project's venv runs it (as it runs the tests), else any Python 3.9 or later.
if(EXISTS "${DUAV_VENV}/bin/python")
  set(_duav_fields_python "${DUAV_VENV}/bin/python")
else()
  find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter)
  set(_duav_fields_python "${Python3_EXECUTABLE}")
endif()
set(_duav_fields_table "${PROJECT_SOURCE_DIR}/python/duav/columns.csv")
set(_duav_fields_reader "${PROJECT_SOURCE_DIR}/python/duav/columns.py")
set_property(DIRECTORY "${PROJECT_SOURCE_DIR}" APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  "${_duav_fields_table}" "${_duav_fields_reader}")
execute_process(
  COMMAND "${_duav_fields_python}" "${_duav_fields_reader}"
          --cpp "${PROJECT_BINARY_DIR}/generated/duav/telemetry_fields.inc"
  RESULT_VARIABLE _duav_fields_result
  ERROR_VARIABLE _duav_fields_error)
if(NOT _duav_fields_result EQUAL 0)
  message(FATAL_ERROR "duav: the telemetry field table is not valid:\n${_duav_fields_error}")
endif()
