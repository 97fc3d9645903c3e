# Figures, the comparison table and the reproduction report (issue 4), through real duav_run
# processes and the plotting tool.
set(_duav_report_python "${DUAV_VENV}/bin/python")
set(_duav_report_dir "${CMAKE_CURRENT_SOURCE_DIR}/integration/report")
set(_duav_report_env
  "DUAV_RUN=$<TARGET_FILE:duav_run>"
  "DUAV_PLOT=${PROJECT_SOURCE_DIR}/scripts/duav_plot.py"
  "DUAV_PYTHON=${_duav_report_python}"
  "MPLBACKEND=Agg"
  "MPLCONFIGDIR=${CMAKE_CURRENT_BINARY_DIR}/mplconfig"
  "LC_ALL=C")

function(_duav_report_test name file timeout)
  add_test(NAME report.${name}
    COMMAND ${_duav_report_python} -m pytest -q -p no:cacheprovider ${_duav_report_dir}/${file})
  set_tests_properties(report.${name} PROPERTIES
    ENVIRONMENT "${_duav_report_env}" LABELS "integration;report" TIMEOUT ${timeout})
endfunction()

_duav_report_test(laws test_laws.py 300)
_duav_report_test(compare test_compare.py 300)
_duav_report_test(figures test_figures.py 300)
# The quick regeneration: the 7 showcase runs, one point of every sweep (about 40 runs), and
# the fingerprints of the showcase figures.
_duav_report_test(reproduction test_reproduction.py 900)

# The whole robustness study (4804 runs at 10 ms on RK4, about 2.5 min on 2 loaded cores) against
# the committed docs/robustness.md, number for number.
add_test(NAME report.robustness
  COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/robustness.sh --check)
set_tests_properties(report.robustness PROPERTIES
  ENVIRONMENT "DUAV_BUILD_DIR=${PROJECT_BINARY_DIR};DUAV_PYTHON=${_duav_report_python};MPLBACKEND=Agg;MPLCONFIGDIR=${CMAKE_CURRENT_BINARY_DIR}/mplconfig;LC_ALL=C"
  LABELS "integration;report" TIMEOUT 900)
