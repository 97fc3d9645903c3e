# duav_run --identify and --tune-zn draw their figures with the scripts of this source tree, run
# by the project's Python (both can be overridden at run time with $DUAV_SCRIPTS and $DUAV_PYTHON).
set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/duav_run/mode_identify.cpp
                    ${CMAKE_CURRENT_SOURCE_DIR}/duav_run/mode_tune_zn.cpp
  APPEND PROPERTY COMPILE_DEFINITIONS
    DUAV_ANALYSIS_SCRIPTS="${PROJECT_SOURCE_DIR}/scripts"
    DUAV_ANALYSIS_PYTHON="${DUAV_VENV}/bin/python")
