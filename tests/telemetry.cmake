# LCM telemetry through real processes (issue 3), read with the duav Python package installed in
# .venv (scripts/setup.sh). The bus tests make their own network namespace
# (lo with multicast, 224.0.0.0/4 routed over lo, ttl=0): they need root and iproute2 and fail,
# rather than skip, without them.
set(_duav_python "${DUAV_VENV}/bin/python")
get_target_property(_duav_lcm_gen lcm-gen IMPORTED_LOCATION_RELEASE)
get_filename_component(_duav_lcm_bin "${_duav_lcm_gen}" DIRECTORY)
set(_duav_telemetry_dir "${CMAKE_CURRENT_SOURCE_DIR}/integration/telemetry")
set(_duav_telemetry_env
  "DUAV_RUN=$<TARGET_FILE:duav_run>"
  "DUAV_LCMTYPES_JAR=${DUAV_LCMTYPES_JAR}"
  "DUAV_LCM_JAR=${DUAV_LCM_JAR}"
  "DUAV_LCM_BIN=${_duav_lcm_bin}"
  "DUAV_CONFIGS=${PROJECT_SOURCE_DIR}/configs")

function(_duav_telemetry_test name file)
  add_test(NAME telemetry.${name}
    COMMAND ${_duav_python} -m pytest -q -p no:cacheprovider ${_duav_telemetry_dir}/${file})
  set_tests_properties(telemetry.${name} PROPERTIES
    ENVIRONMENT "${_duav_telemetry_env}" LABELS "integration;telemetry" TIMEOUT 300 ${ARGN})
endfunction()

_duav_telemetry_test(python_reader test_lcmlog.py)
_duav_telemetry_test(no_bus test_no_bus.py)
# The telemetry field table (python/duav/columns.csv) against the CSV header, the LCM log as
# duav-plot reads it, lcmtypes/, files of the former column names and the docs.
_duav_telemetry_test(columns test_columns.py)
# Real-time runs on a real bus: alone, so that a busy machine does not make the logger drop
# datagrams.
_duav_telemetry_test(bus test_bus.py RUN_SERIAL TRUE)
if(DUAV_LCMTYPES_JAR)
  _duav_telemetry_test(types_jar test_types_jar.py)
endif()
