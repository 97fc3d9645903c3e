# The serial protocol: plain C11, shared verbatim with the AVR firmware (firmware/), so it must
# stay free of allocation, floating point and host headers.
add_library(duav_protocol STATIC protocol.c device.c)
add_library(duav::protocol ALIAS duav_protocol)
target_include_directories(duav_protocol PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>"
  "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
set_target_properties(duav_protocol PROPERTIES
  C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF POSITION_INDEPENDENT_CODE ON)
target_compile_options(duav_protocol PRIVATE -Wpedantic -Wconversion -Wshadow)
