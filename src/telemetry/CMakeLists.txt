# LCM publishing and log writing (include/duav/lcm_sinks.hpp), and the transport of
# controller.type: external (include/duav/lcm_controller_link.hpp).
add_library(duav_telemetry lcm_sinks.cpp controller_link.cpp)
add_library(duav::telemetry ALIAS duav_telemetry)
# PUBLIC: tests and tools decode the same generated types with the same LCM library.
target_link_libraries(duav_telemetry PUBLIC duav_core lcm duav_lcmtypes)
set_target_properties(duav_telemetry PROPERTIES POSITION_INDEPENDENT_CODE ON)
