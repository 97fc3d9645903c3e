# cmake --install: the libraries as an exported package (find_package(duav), cmake/duavConfig.cmake.in),
# the public and generated headers, the generated LCM types (C++ headers, the duav Python package,
# the jar) and the programs.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(DUAV_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/duav" CACHE STRING
    "Where duavConfig.cmake is installed, relative to the prefix")
set(DUAV_INSTALL_PYTHONDIR "${CMAKE_INSTALL_LIBDIR}/python3/site-packages" CACHE STRING
    "Where the duav Python package is installed, relative to the prefix (for PYTHONPATH)")

# duav_<part> is exported as duav::<part>, the alias the build tree already uses.
set(_duav_exported duav_core duav_protocol duav_telemetry duav_serial duav_runner duav_all
    duav_lcmtypes)
foreach(target ${_duav_exported})
  string(REGEX REPLACE "^duav_" "" name ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name})
endforeach()
install(TARGETS ${_duav_exported} EXPORT duavTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(EXPORT duavTargets NAMESPACE duav:: DESTINATION ${DUAV_INSTALL_CMAKEDIR})

install(DIRECTORY include/duav DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN "*.in" EXCLUDE)
install(FILES "${PROJECT_BINARY_DIR}/generated/duav/version.hpp"
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/duav)
install(FILES ${DUAV_LCM_CPP_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/duav)

# The Python package as pip would install it (python/duav/ and the generated *_t modules, which
# duav/__init__.py imports), without its console scripts: PYTHONPATH=<prefix>/${DUAV_INSTALL_PYTHONDIR}.
install(DIRECTORY python/duav DESTINATION ${DUAV_INSTALL_PYTHONDIR}
  PATTERN "*_t.py" EXCLUDE PATTERN "__pycache__" EXCLUDE PATTERN "*.egg-info" EXCLUDE)
set(_duav_python_types ${DUAV_LCM_PYTHON_SOURCES})
list(FILTER _duav_python_types INCLUDE REGEX "_t\\.py$")
install(FILES ${_duav_python_types} DESTINATION ${DUAV_INSTALL_PYTHONDIR}/duav)

set(DUAV_INSTALLED_JAR "")
if(TARGET duav_lcmtypes_jar)
  install_jar(duav_lcmtypes_jar DESTINATION ${CMAKE_INSTALL_DATADIR}/java)
  set(DUAV_INSTALLED_JAR "\${PACKAGE_PREFIX_DIR}/${CMAKE_INSTALL_DATADIR}/java/duav_lcmtypes.jar")
endif()

# duav_run links liblcm.so where the venv keeps it: keep that path in the installed program.
set_target_properties(duav_run PROPERTIES INSTALL_RPATH_USE_LINK_PATH TRUE)
install(TARGETS duav_run RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

configure_package_config_file(cmake/duavConfig.cmake.in
  "${PROJECT_BINARY_DIR}/duavConfig.cmake"
  INSTALL_DESTINATION ${DUAV_INSTALL_CMAKEDIR}
  PATH_VARS DUAV_INSTALL_PYTHONDIR)
# 0.x: a minor version may break the API.
write_basic_package_version_file("${PROJECT_BINARY_DIR}/duavConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/duavConfig.cmake" "${PROJECT_BINARY_DIR}/duavConfigVersion.cmake"
        DESTINATION ${DUAV_INSTALL_CMAKEDIR})
