cmake_minimum_required(VERSION 3.20)
project(duav VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 11)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DUAV_WERROR "Treat compiler warnings as errors" OFF)
option(DUAV_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(DUAV_BUILD_TESTS "Build the test suite" ON)
option(DUAV_BUILD_BENCH "Build the benchmarks" ON)

add_compile_options(-Wall -Wextra)
if(DUAV_WERROR)
  add_compile_options(-Werror)
endif()
if(DUAV_SANITIZE)
  # vptr is off: LCM 1.5.3's C++ header (lcm-cpp-impl.hpp, the member-function subscription
  # callback) trips it in a ten-line program that only subscribes and handles one message, and
  # the instrumented callback then misroutes the call. Every other UBSan check stays fatal.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=vptr -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# The project's Python environment carries LCM 1.5.3 (lcmConfig.cmake, lcm-gen, lcm-logger, ...).
set(DUAV_VENV "${CMAKE_CURRENT_SOURCE_DIR}/.venv" CACHE PATH "Project Python virtual environment")
file(GLOB _duav_site_packages "${DUAV_VENV}/lib/python3*/site-packages")
if(_duav_site_packages)
  list(APPEND CMAKE_PREFIX_PATH ${_duav_site_packages})
endif()

find_package(SUNDIALS 6 CONFIG REQUIRED COMPONENTS cvode arkode)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS program_options)
find_package(Threads REQUIRED)
find_package(lcm REQUIRED)
include(GNUInstallDirs)

configure_file(include/duav/version.hpp.in "${CMAKE_CURRENT_BINARY_DIR}/generated/duav/version.hpp" @ONLY)
include(cmake/telemetry_fields.cmake)

add_subdirectory(lcmtypes)
add_subdirectory(src)
add_subdirectory(apps)
add_subdirectory(examples)
include(cmake/install.cmake)

if(DUAV_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(DUAV_BUILD_BENCH)
  add_subdirectory(bench)
endif()
