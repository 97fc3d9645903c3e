# duav_run --compare writes its figures through the plotting tool of this source tree, run by
# the project's Python (both can be overridden at run time with $DUAV_PLOT and $DUAV_PYTHON).
set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/duav_run/mode_compare.cpp APPEND PROPERTY
  COMPILE_DEFINITIONS
    DUAV_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/duav_plot.py"
    DUAV_PLOT_PYTHON="${DUAV_VENV}/bin/python")
