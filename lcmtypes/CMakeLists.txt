# The duav LCM message types (package duav), generated at build time with the venv's lcm-gen 1.5.3:
#   C++    -> target duav_lcmtypes (header-only, include "duav/state_t.hpp", ...)
#   Python -> ${DUAV_LCMTYPES_PYTHON_DIR}/duav/ (the types alone, installed by cmake --install; the
#             duav Python package of pyproject.toml generates its own copy when pip builds it)
#   Java   -> ${DUAV_LCMTYPES_JAR} (duav_lcmtypes.jar, for lcm-spy), when a JDK is found
include(${LCM_USE_FILE})

file(GLOB DUAV_LCM_TYPES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.lcm")
list(SORT DUAV_LCM_TYPES)

# lcm_wrap_types has one DESTINATION for every language, so each language gets its own call.
set(DUAV_LCMTYPES_CPP_DIR "${CMAKE_CURRENT_BINARY_DIR}/cpp")
set(DUAV_LCMTYPES_PYTHON_DIR "${CMAKE_CURRENT_BINARY_DIR}/python"
    CACHE INTERNAL "Directory that holds the generated Python package duav")
set(DUAV_LCMTYPES_JAVA_DIR "${CMAKE_CURRENT_BINARY_DIR}/java")
file(MAKE_DIRECTORY "${DUAV_LCMTYPES_CPP_DIR}" "${DUAV_LCMTYPES_PYTHON_DIR}"
     "${DUAV_LCMTYPES_JAVA_DIR}")

# CPP11: constants as constexpr (inline in C++17), so tests may take their address.
lcm_wrap_types(CPP_HEADERS DUAV_LCM_CPP_HEADERS CPP11 DESTINATION "${DUAV_LCMTYPES_CPP_DIR}"
               ${DUAV_LCM_TYPES})
lcm_add_library(duav_lcmtypes CPP ${DUAV_LCM_CPP_HEADERS})
target_include_directories(duav_lcmtypes INTERFACE "$<BUILD_INTERFACE:${DUAV_LCMTYPES_CPP_DIR}>"
  "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
add_library(duav::lcmtypes ALIAS duav_lcmtypes)

lcm_wrap_types(PYTHON_SOURCES DUAV_LCM_PYTHON_SOURCES DESTINATION "${DUAV_LCMTYPES_PYTHON_DIR}"
               ${DUAV_LCM_TYPES})
add_custom_target(duav_lcmtypes_python ALL DEPENDS ${DUAV_LCM_PYTHON_SOURCES})
# For the install rules (cmake/install.cmake).
set(DUAV_LCM_CPP_HEADERS "${DUAV_LCM_CPP_HEADERS}" PARENT_SCOPE)
set(DUAV_LCM_PYTHON_SOURCES "${DUAV_LCM_PYTHON_SOURCES}" PARENT_SCOPE)

find_package(Java 11 COMPONENTS Development)
if(Java_FOUND)
  include(UseJava)
  lcm_wrap_types(JAVA_SOURCES DUAV_LCM_JAVA_SOURCES DESTINATION "${DUAV_LCMTYPES_JAVA_DIR}"
                 ${DUAV_LCM_TYPES})
  get_target_property(DUAV_LCM_JAR lcm-java JAR_FILE)
  add_jar(duav_lcmtypes_jar
    SOURCES ${DUAV_LCM_JAVA_SOURCES}
    INCLUDE_JARS "${DUAV_LCM_JAR}"
    OUTPUT_NAME duav_lcmtypes
    OUTPUT_DIR "${CMAKE_CURRENT_BINARY_DIR}")
  set(DUAV_LCMTYPES_JAR "${CMAKE_CURRENT_BINARY_DIR}/duav_lcmtypes.jar"
      CACHE INTERNAL "The duav LCM types jar, for lcm-spy")
  set(DUAV_LCM_JAR "${DUAV_LCM_JAR}" CACHE INTERNAL "LCM's own lcm.jar")
  message(STATUS "duav: LCM types jar ${DUAV_LCMTYPES_JAR}")
else()
  set(DUAV_LCMTYPES_JAR "" CACHE INTERNAL "The duav LCM types jar, for lcm-spy")
  message(STATUS "duav: no JDK found, the LCM types jar for lcm-spy is not built")
endif()
