# controller.type: external through real processes (issue 17, docs/offboard.md): duav_run with a
# controller in another process over LCM, in a network namespace the tests make (udpm, ttl=0);
# needs root and iproute2 like the telemetry bus tests. The lockstep runs are CPU-bound; the rig
# tests fly duav_emulator and (where the AVR toolchain built it) the firmware in duav_hil in real
# time: alone.
set(_duav_offboard_env
  "DUAV_RUN=$<TARGET_FILE:duav_run>" "DUAV_EMULATOR=$<TARGET_FILE:duav_emulator>"
  "DUAV_LCMTYPES_PYTHON=${DUAV_LCMTYPES_PYTHON_DIR}")
if(TARGET duav_hil)
  list(APPEND _duav_offboard_env "DUAV_HIL=$<TARGET_FILE:duav_hil>"
       "DUAV_FIRMWARE_ELF=${DUAV_FIRMWARE_ELF}")
endif()
add_test(NAME offboard.integration
  COMMAND ${DUAV_VENV}/bin/python -m pytest -q -p no:cacheprovider
    ${CMAKE_CURRENT_SOURCE_DIR}/integration/offboard)
set_tests_properties(offboard.integration PROPERTIES
  ENVIRONMENT "${_duav_offboard_env}"
  LABELS "integration;offboard" TIMEOUT 600 RUN_SERIAL TRUE)
