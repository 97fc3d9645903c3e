# The libFuzzer targets, a project of their own because they need clang (-fsanitize=fuzzer) while
# the product builds with the system compiler. Configured and built by tests/fuzz.cmake (as part
# of the main build, when clang++ is installed) and by fuzz/run.sh TARGET:
#   fuzz_config    the config loader (fuzz_config.cpp)
#   fuzz_decoder   the protocol's receive path (fuzz_decoder.c)
cmake_minimum_required(VERSION 3.20)
project(duav_fuzz LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_C_STANDARD 11)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
endif()

find_package(yaml-cpp REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
set(DUAV_SOURCE "${CMAKE_CURRENT_SOURCE_DIR}/..")

# vptr is off as in the main build's sanitizer flags: yaml-cpp is not built with them.
add_compile_options(-g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined
  -fno-sanitize=vptr -fno-sanitize-recover=undefined -Wall -Wextra -Werror)
add_link_options(-fsanitize=fuzzer,address,undefined)

# What parse_config reaches: the config reader and loader, and the controllers and references it
# builds and validates (whole folders, so that a new controller or reader file needs no edit here),
# and the plant model, whose hover solve checks plant.effects (hover_pwm_us).
file(GLOB _duav_fuzz_config_sources CONFIGURE_DEPENDS
  ${DUAV_SOURCE}/src/core/config/*.cpp
  ${DUAV_SOURCE}/src/core/control/*.cpp
  ${DUAV_SOURCE}/src/core/fuzzy/*.cpp
  ${DUAV_SOURCE}/src/core/reference/*.cpp)
list(APPEND _duav_fuzz_config_sources ${DUAV_SOURCE}/src/core/plant/plant_model.cpp)
add_executable(fuzz_config fuzz_config.cpp ${_duav_fuzz_config_sources})
target_include_directories(fuzz_config PRIVATE ${DUAV_SOURCE}/include)
target_link_libraries(fuzz_config PRIVATE yaml-cpp Eigen3::Eigen)

add_executable(fuzz_decoder fuzz_decoder.c
  ${DUAV_SOURCE}/src/protocol/protocol.c ${DUAV_SOURCE}/src/protocol/device.c)
target_include_directories(fuzz_decoder PRIVATE ${DUAV_SOURCE}/include)
