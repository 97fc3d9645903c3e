# The duav firmware for the Arduino Mega 2560, built with avr-gcc (toolchain file
# cmake/avr-gcc.cmake). The host build (firmware/firmware.cmake) builds it as an external project;
# on its own:
#   cmake -S firmware -B build-fw -G Ninja -DCMAKE_TOOLCHAIN_FILE=firmware/cmake/avr-gcc.cmake
#   cmake --build build-fw        # -> build-fw/duav.elf, duav.hex, duav.map; prints the size
cmake_minimum_required(VERSION 3.20)
project(duav_firmware VERSION 1.0 LANGUAGES C)

if(NOT CMAKE_C_COMPILER_ID STREQUAL "GNU" OR NOT CMAKE_SYSTEM_PROCESSOR STREQUAL "avr")
  message(FATAL_ERROR "Configure firmware/ with -DCMAKE_TOOLCHAIN_FILE=${CMAKE_CURRENT_SOURCE_DIR}/cmake/avr-gcc.cmake")
endif()

set(DUAV_FW_MCU atmega2560)
set(DUAV_FW_F_CPU 16000000 CACHE STRING "CPU clock in Hz (the Mega's crystal)")
set(DUAV_FW_BAUD 1000000 CACHE STRING "UART0 baud rate; must match duav_run --baud")
set(DUAV_FW_PWM_FRAME_US 2500 CACHE STRING "ESC pulse period in us (2500 = 400 Hz, 20000 = 50 Hz)")
set(DUAV_FW_SAMPLE_PERIOD_MS 1 CACHE STRING "ADC sample period in ms")
# The Mega's stk500v2 bootloader occupies the top 8 KiB of the 256 KiB flash.
set(DUAV_FW_FLASH_BUDGET 253952 CACHE STRING "Flash bytes available to the application")
# 8 KiB SRAM; the rest after .data, .bss and .noinit is the stack, which must keep this much.
set(DUAV_FW_STACK_RESERVE 1024 CACHE STRING "SRAM bytes kept free for the stack")

set(DUAV_PROTOCOL_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../src/protocol")
set(DUAV_INCLUDE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../include")

# Only for the test that a warning fails the build (cmake/warning_probe.cmake).
set(DUAV_FW_EXTRA_SOURCES "" CACHE STRING "Additional sources (tests only)")
mark_as_advanced(DUAV_FW_EXTRA_SOURCES)

# Every AVR program here: C11, -Os, warnings are errors in every build, not only in CI.
function(duav_fw_program target)
  target_include_directories(${target} PRIVATE src "${DUAV_INCLUDE_DIR}")
  set_target_properties(${target} PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF)
  target_compile_definitions(${target} PRIVATE F_CPU=${DUAV_FW_F_CPU}UL)
  target_compile_options(${target} PRIVATE
    -mmcu=${DUAV_FW_MCU} -Os -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes
    -ffunction-sections -fdata-sections)
  target_link_options(${target} PRIVATE
    -mmcu=${DUAV_FW_MCU} -Wl,--gc-sections -Wl,--fatal-warnings)
endfunction()

# The protocol sources are the host's own (shared with duav_run and duav_emulator), unchanged.
add_executable(duav.elf
  src/main.c src/fw_app.c src/fw_timing.c
  "${DUAV_PROTOCOL_DIR}/protocol.c" "${DUAV_PROTOCOL_DIR}/device.c" ${DUAV_FW_EXTRA_SOURCES})
duav_fw_program(duav.elf)
target_compile_definitions(duav.elf PRIVATE
  DUAV_FW_BAUD=${DUAV_FW_BAUD}UL
  DUAV_FW_PWM_FRAME_US=${DUAV_FW_PWM_FRAME_US}u
  DUAV_FW_SAMPLE_PERIOD_MS=${DUAV_FW_SAMPLE_PERIOD_MS}u
  DUAV_FW_VERSION_MAJOR=${PROJECT_VERSION_MAJOR}u
  DUAV_FW_VERSION_MINOR=${PROJECT_VERSION_MINOR}u)
target_link_options(duav.elf PRIVATE "-Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/duav.map")

# The CRC on the chip (probe/crc_probe.c, run by test_firmware_sim): the firmware's byte step
# (avr-libc) and the portable one, from the same protocol.c.
add_executable(crc_probe.elf probe/crc_probe.c "${DUAV_PROTOCOL_DIR}/protocol.c")
add_executable(crc_probe_portable.elf probe/crc_probe.c "${DUAV_PROTOCOL_DIR}/protocol.c")
duav_fw_program(crc_probe.elf)
duav_fw_program(crc_probe_portable.elf)
target_compile_definitions(crc_probe_portable.elf PRIVATE DUAV_CRC16_PORTABLE)

# duav.hex for avrdude; then the size report and the checks (no heap, within the budgets).
add_custom_command(TARGET duav.elf POST_BUILD
  COMMAND "${DUAV_AVR_OBJCOPY}" -O ihex -R .eeprom "$<TARGET_FILE:duav.elf>"
          "${CMAKE_CURRENT_BINARY_DIR}/duav.hex"
  COMMAND "${CMAKE_COMMAND}" -DELF=$<TARGET_FILE:duav.elf> -DAVR_SIZE=${DUAV_AVR_SIZE}
          -DAVR_NM=${DUAV_AVR_NM} -DMCU=${DUAV_FW_MCU} -DFLASH_BUDGET=${DUAV_FW_FLASH_BUDGET}
          -DRAM_SIZE=8192 -DSTACK_RESERVE=${DUAV_FW_STACK_RESERVE}
          -P "${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_elf.cmake"
  BYPRODUCTS "${CMAKE_CURRENT_BINARY_DIR}/duav.hex" "${CMAKE_CURRENT_BINARY_DIR}/duav.map"
  VERBATIM)
