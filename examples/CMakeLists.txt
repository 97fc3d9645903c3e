# Examples of external controllers (docs/offboard.md). The C++ one links only LCM and the
# generated types, as a controller outside this project would.
add_executable(offboard_pid offboard_pid.cpp)
target_link_libraries(offboard_pid PRIVATE lcm duav_lcmtypes)
