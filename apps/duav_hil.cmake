# duav_hil, the simavr harness that flies the real firmware, and the firmware build itself.
include("${PROJECT_SOURCE_DIR}/firmware/firmware.cmake")
