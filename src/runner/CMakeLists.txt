# duav_runner: wires a validated config into a process, a controller and the output sinks.
add_library(duav_runner runner.cpp)
add_library(duav::runner ALIAS duav_runner)
target_link_libraries(duav_runner PUBLIC duav_core duav_telemetry)
