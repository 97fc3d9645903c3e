# The firmware seen from the host build (included by apps/duav_hil.cmake):
#   duav_firmware_logic  the firmware's hardware-free sources compiled for the host, for the unit
#                        tests (tests/unit/test_firmware_*.cpp); always built
#   duav_firmware        the AVR build of firmware/ (external project, avr-gcc, -Werror): duav.elf,
#                        duav.hex and the size report in <build>/firmware/
#   duav_hil_core        the simavr board, the rig around it and the pty bridge
#   duav_hil             the harness program
option(DUAV_BUILD_FIRMWARE "Build the ATmega2560 firmware (avr-gcc) and the simavr harness" ON)
set(DUAV_FIRMWARE_DIR "${PROJECT_SOURCE_DIR}/firmware")

add_library(duav_firmware_logic STATIC
  "${DUAV_FIRMWARE_DIR}/src/fw_app.c" "${DUAV_FIRMWARE_DIR}/src/fw_timing.c")
target_include_directories(duav_firmware_logic PUBLIC "${DUAV_FIRMWARE_DIR}/src")
target_link_libraries(duav_firmware_logic PUBLIC duav_protocol)
set_target_properties(duav_firmware_logic PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF)

if(NOT DUAV_BUILD_FIRMWARE)
  return()
endif()

find_program(DUAV_AVR_GCC avr-gcc)
if(NOT DUAV_AVR_GCC)
  message(FATAL_ERROR "avr-gcc not found: install gcc-avr avr-libc binutils-avr (scripts/setup.sh) "
                      "or configure with -DDUAV_BUILD_FIRMWARE=OFF")
endif()

include(ExternalProject)
set(DUAV_FIRMWARE_BINARY_DIR "${PROJECT_BINARY_DIR}/firmware")
set(DUAV_FIRMWARE_ELF "${DUAV_FIRMWARE_BINARY_DIR}/duav.elf" CACHE INTERNAL "The firmware ELF the host build produces")
set(DUAV_FIRMWARE_HEX "${DUAV_FIRMWARE_BINARY_DIR}/duav.hex")
ExternalProject_Add(duav_firmware
  SOURCE_DIR "${DUAV_FIRMWARE_DIR}"
  BINARY_DIR "${DUAV_FIRMWARE_BINARY_DIR}"
  CMAKE_ARGS
    "-DCMAKE_TOOLCHAIN_FILE=${DUAV_FIRMWARE_DIR}/cmake/avr-gcc.cmake"
    -DCMAKE_BUILD_TYPE=MinSizeRel
  BUILD_ALWAYS ON
  INSTALL_COMMAND ""
  BUILD_BYPRODUCTS "${DUAV_FIRMWARE_ELF}" "${DUAV_FIRMWARE_HEX}"
    "${DUAV_FIRMWARE_BINARY_DIR}/crc_probe.elf" "${DUAV_FIRMWARE_BINARY_DIR}/crc_probe_portable.elf"
  USES_TERMINAL_BUILD ON)

# simavr: `pkg-config simavr` fails on Debian (its .pc names libelf, which has no .pc there), so
# the libraries are found directly.
find_path(DUAV_SIMAVR_INCLUDE_DIR simavr/sim_avr.h)
find_library(DUAV_SIMAVR_LIB simavr)
find_library(DUAV_SIMAVRPARTS_LIB simavrparts)
find_library(DUAV_ELF_LIB elf)
if(NOT DUAV_SIMAVR_INCLUDE_DIR OR NOT DUAV_SIMAVR_LIB OR NOT DUAV_ELF_LIB)
  message(FATAL_ERROR "simavr not found: install simavr libsimavr-dev libelf-dev (scripts/setup.sh) "
                      "or configure with -DDUAV_BUILD_FIRMWARE=OFF")
endif()

add_library(duav_hil_core STATIC
  "${DUAV_FIRMWARE_DIR}/hil/board.cpp" "${DUAV_FIRMWARE_DIR}/hil/hil_rig.cpp"
  "${DUAV_FIRMWARE_DIR}/hil/pty_bridge.cpp")
target_include_directories(duav_hil_core PUBLIC "${DUAV_FIRMWARE_DIR}/hil")
target_include_directories(duav_hil_core SYSTEM PUBLIC "${DUAV_SIMAVR_INCLUDE_DIR}"
  "${DUAV_SIMAVR_INCLUDE_DIR}/simavr")
target_link_libraries(duav_hil_core PUBLIC duav_core duav_serial
  "${DUAV_SIMAVR_LIB}" "${DUAV_ELF_LIB}" Threads::Threads util)
target_compile_definitions(duav_hil_core PUBLIC DUAV_FIRMWARE_ELF="${DUAV_FIRMWARE_ELF}")
add_dependencies(duav_hil_core duav_firmware)

add_executable(duav_hil "${DUAV_FIRMWARE_DIR}/hil/duav_hil.cpp")
target_link_libraries(duav_hil PRIVATE duav_hil_core Boost::program_options
  nlohmann_json::nlohmann_json)
