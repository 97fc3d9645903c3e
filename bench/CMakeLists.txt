# Benchmarks are separate commands (scripts/bench.sh), never timed tests.
file(GLOB DUAV_BENCHES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp")
foreach(source ${DUAV_BENCHES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE duav::all)
endforeach()
target_compile_definitions(bench_output PRIVATE DUAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
