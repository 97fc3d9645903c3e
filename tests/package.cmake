# duav as a package (issue 16): the Python package pip-installed into a fresh venv decodes a run;
# a project of its own builds and runs against `cmake --install` of this build (find_package).
set(_duav_package_dir "${CMAKE_CURRENT_SOURCE_DIR}/integration/package")
add_test(NAME package.python
  COMMAND ${DUAV_VENV}/bin/python -m pytest -q -p no:cacheprovider
    ${_duav_package_dir}/test_pip_install.py)
set_tests_properties(package.python PROPERTIES
  ENVIRONMENT "DUAV_RUN=$<TARGET_FILE:duav_run>" LABELS "integration;package" TIMEOUT 300)
# Not under the sanitizers: their link flags are this build's own (add_link_options), not the
# exported targets'.
if(NOT DUAV_SANITIZE)
  add_test(NAME package.cmake_consumer
    COMMAND ${DUAV_VENV}/bin/python -m pytest -q -p no:cacheprovider
      ${_duav_package_dir}/test_cmake_consumer.py)
  set_tests_properties(package.cmake_consumer PROPERTIES
    ENVIRONMENT "DUAV_RUN=$<TARGET_FILE:duav_run>;DUAV_BUILD_DIR=${PROJECT_BINARY_DIR};DUAV_CMAKE=${CMAKE_COMMAND};DUAV_CXX_COMPILER=${CMAKE_CXX_COMPILER}"
    LABELS "integration;package" TIMEOUT 600)
endif()

# Every Python test imports the duav package from the venv: say early when it is not installed, or
# when it is another source tree's editable install (a venv shared between checkouts).
execute_process(
  COMMAND ${DUAV_VENV}/bin/python -c "import duav, pathlib; print(pathlib.Path(duav.__file__).resolve().parent)"
  RESULT_VARIABLE _duav_import OUTPUT_VARIABLE _duav_package OUTPUT_STRIP_TRAILING_WHITESPACE
  ERROR_QUIET)
file(REAL_PATH "${PROJECT_SOURCE_DIR}/python/duav" _duav_here)
if(NOT _duav_import EQUAL 0)
  message(WARNING "duav: the duav Python package is not installed in ${DUAV_VENV}: the Python "
    "tests will fail. Run `bash scripts/setup.sh` (or `${DUAV_VENV}/bin/python -m pip install "
    "--no-build-isolation -e ${PROJECT_SOURCE_DIR}`).")
elseif(_duav_package MATCHES "/python/duav$" AND NOT _duav_package STREQUAL _duav_here)
  message(WARNING "duav: ${DUAV_VENV} imports duav from ${_duav_package}, another source tree: "
    "the Python tests would test that code. Reinstall it from here (`${DUAV_VENV}/bin/python -m "
    "pip install --no-build-isolation -e ${PROJECT_SOURCE_DIR}`) or use a venv of this tree.")
endif()
# This tree's editable install holds the LCM modules lcm-gen wrote when it was installed: after a
# change to lcmtypes/ they are stale until it is reinstalled.
if(_duav_import EQUAL 0 AND _duav_package STREQUAL _duav_here)
  file(GLOB _duav_lcm_sources "${PROJECT_SOURCE_DIR}/lcmtypes/*.lcm")
  foreach(source ${_duav_lcm_sources})
    get_filename_component(_duav_type ${source} NAME_WE)
    set(_duav_module "${_duav_here}/${_duav_type}.py")
    if(NOT EXISTS "${_duav_module}" OR "${source}" IS_NEWER_THAN "${_duav_module}")
      message(WARNING "duav: ${_duav_module} is missing or older than ${source}: reinstall the "
        "duav Python package (`bash scripts/setup.sh`, or `${DUAV_VENV}/bin/python -m pip install "
        "--no-build-isolation -e ${PROJECT_SOURCE_DIR}`) so that Python sees the LCM types.")
    endif()
  endforeach()
endif()
