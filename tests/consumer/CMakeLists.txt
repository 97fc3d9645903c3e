# A project outside duav that uses it as an installed package (test package.cmake_consumer):
#   cmake -S tests/consumer -B B -DCMAKE_PREFIX_PATH=<duav install prefix> && cmake --build B
cmake_minimum_required(VERSION 3.20)
project(duav_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(duav 0.1 REQUIRED)

add_executable(duav_consumer main.cpp)
target_compile_options(duav_consumer PRIVATE -Wall -Wextra -Werror)
target_link_libraries(duav_consumer PRIVATE duav::runner duav::lcmtypes)

# What else the package says, for the test to check: the Python package and the types jar.
file(WRITE "${CMAKE_BINARY_DIR}/duav_paths.txt" "${DUAV_PYTHONPATH}\n${DUAV_LCMTYPES_JAR}\n")
