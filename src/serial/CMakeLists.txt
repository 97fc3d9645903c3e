# duav_serial: the host side of the rig link (serial port, protocol link, calibration,
# RigProcess, the hardware: config section) and the emulated Arduino of duav_emulator.
add_library(duav_serial STATIC serial_port.cpp rig_link.cpp calibration.cpp rig_process.cpp
  rig_params.cpp emulator.cpp realtime.cpp virtual_link.cpp)
add_library(duav::serial ALIAS duav_serial)
target_link_libraries(duav_serial PUBLIC duav_core duav_protocol PRIVATE yaml-cpp)
set_target_properties(duav_serial PROPERTIES POSITION_INDEPENDENT_CODE ON)
