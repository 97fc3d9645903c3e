# duav_emulator: the rig's Arduino on a pseudo-terminal (docs/rig.md, "Emulator").
add_executable(duav_emulator ${CMAKE_CURRENT_LIST_DIR}/duav_emulator.cpp)
target_link_libraries(duav_emulator PRIVATE duav::all Boost::program_options)
