# Sweeps, identification and reaction-curve tuning through real duav_run processes.
set(DUAV_PYTHON "${DUAV_VENV}/bin/python")
add_test(NAME analysis.sweep
  COMMAND ${DUAV_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/integration/analysis/test_sweep_cli.py)
add_test(NAME analysis.identify_tune
  COMMAND ${DUAV_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/integration/analysis/test_identify_tune_cli.py)
set_tests_properties(analysis.sweep analysis.identify_tune PROPERTIES
  ENVIRONMENT "DUAV_RUN=$<TARGET_FILE:duav_run>" LABELS integration TIMEOUT 600)
