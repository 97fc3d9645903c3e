# The firmware (issue 6, docs/firmware.md): host-side unit tests of its logic, the real ELF in
# simavr, its build checks, and hardware-in-the-loop flights of duav_run --hw against duav_hil.
target_link_libraries(test_firmware_logic PRIVATE duav_firmware_logic)
foreach(t test_firmware_sim test_firmware_hil)
  if(TARGET duav_hil_core)
    target_link_libraries(${t} PRIVATE duav_hil_core)
    get_filename_component(fw_dir "${DUAV_FIRMWARE_ELF}" DIRECTORY)
    target_compile_definitions(${t} PRIVATE DUAV_CRC_PROBE_ELF="${fw_dir}/crc_probe.elf"
      DUAV_CRC_PROBE_PORTABLE_ELF="${fw_dir}/crc_probe_portable.elf")
  else()
    target_compile_definitions(${t} PRIVATE DUAV_NO_FIRMWARE_BUILD)
  endif()
endforeach()

if(NOT TARGET duav_firmware)
  return()
endif()

# The firmware as CI builds it: its size report (flash, static RAM) and the checks that fail the
# build (heap allocator linked, budgets exceeded), run again on the built ELF.
add_test(NAME firmware.size
  COMMAND ${CMAKE_COMMAND} -DELF=${DUAV_FIRMWARE_ELF} -DAVR_SIZE=avr-size -DAVR_NM=avr-nm
          -DMCU=atmega2560 -DFLASH_BUDGET=253952 -DRAM_SIZE=8192 -DSTACK_RESERVE=1024
          -P ${PROJECT_SOURCE_DIR}/firmware/cmake/check_elf.cmake)
# A warning fails the firmware build: the same project, built with a source that warns.
add_test(NAME firmware.warning_fails_build
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}/firmware
          -DBINARY_DIR=${CMAKE_CURRENT_BINARY_DIR}/firmware_warning_probe
          -P ${PROJECT_SOURCE_DIR}/firmware/cmake/warning_probe.cmake)
set_tests_properties(firmware.size firmware.warning_fails_build PROPERTIES
  LABELS "firmware" TIMEOUT 120)

# Hardware in the loop through real processes: duav_run --hw flying duav.elf in duav_hil.
set(DUAV_PYTHON "${DUAV_VENV}/bin/python")
add_test(NAME firmware.hil
  COMMAND ${DUAV_PYTHON} -m pytest -q -s -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/integration/firmware)
set_tests_properties(firmware.hil PROPERTIES
  ENVIRONMENT "DUAV_RUN=$<TARGET_FILE:duav_run>;DUAV_HIL=$<TARGET_FILE:duav_hil>;DUAV_FIRMWARE_ELF=${DUAV_FIRMWARE_ELF}"
  LABELS "integration;firmware" TIMEOUT 600 RUN_SERIAL TRUE)
