# duav as a package (issue 16): the Python package pip-installed into a fresh venv decodes a run.
set(_duav_package_dir "${CMAKE_CURRENT_SOURCE_DIR}/integration/package")
add_test(NAME package.python
  COMMAND ${DUAV_VENV}/bin/python -m pytest -q -p no:cacheprovider
    ${_duav_package_dir}/test_pip_install.py)
set_tests_properties(package.python PROPERTIES
  ENVIRONMENT "DUAV_RUN=$<TARGET_FILE:duav_run>" LABELS "integration;package" TIMEOUT 300)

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
