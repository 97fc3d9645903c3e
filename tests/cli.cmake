# duav_run as a user runs it: bad input, and every config in configs/ run briefly.
set(DUAV_PYTHON "${DUAV_VENV}/bin/python")
add_test(NAME cli.bad_input
  COMMAND ${DUAV_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli/test_bad_input.py)
add_test(NAME cli.configs
  COMMAND ${DUAV_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli/test_configs.py)
add_test(NAME cli.outputs
  COMMAND ${DUAV_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli/test_outputs.py)
set_tests_properties(cli.bad_input cli.configs cli.outputs PROPERTIES
  ENVIRONMENT "DUAV_RUN=$<TARGET_FILE:duav_run>" LABELS integration TIMEOUT 300)
