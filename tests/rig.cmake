# The rig through real processes (issue 5, docs/rig.md): duav_run --hw flies duav_emulator over
# a pseudo-terminal. What can be proven in virtual time is proven there (test_serial's RigProcess
# and RigExperiment tests); these keep what needs the real program, its signals, its lock and
# the real scheduler. Nothing is shared between flights (each has its own pty, lock file and
# output folder, and publishes no LCM), and their timeouts (1 s lost link, 2 s watchdog) hold
# on a loaded machine, so they run in parallel with the rest of the suite.
# Three entries of one file, so that ctest -j runs them side by side: the flights and the
# command line; the four signals; the identification and tuning experiments.
set(_rig_env "DUAV_RUN=$<TARGET_FILE:duav_run>;DUAV_EMULATOR=$<TARGET_FILE:duav_emulator>")
foreach(entry "integration|not signal and not identification and not tune_zn"
              "signals|signal" "experiments|identification or tune_zn")
  string(REPLACE "|" ";" entry "${entry}")
  list(GET entry 0 name)
  list(GET entry 1 selection)
  add_test(NAME rig.${name}
    COMMAND ${DUAV_VENV}/bin/python -m pytest -q -p no:cacheprovider -k "${selection}"
      ${CMAKE_CURRENT_SOURCE_DIR}/integration/rig/test_rig.py)
  set_tests_properties(rig.${name} PROPERTIES ENVIRONMENT "${_rig_env}"
    LABELS "integration;rig" TIMEOUT 300)
endforeach()
# The emulator flies the config's rig effects (docs/model.md, "Rig effects").
add_test(NAME rig.effects
  COMMAND ${DUAV_VENV}/bin/python -m pytest -q -p no:cacheprovider
    ${CMAKE_CURRENT_SOURCE_DIR}/integration/rig/test_rig_effects.py)
set_tests_properties(rig.effects PROPERTIES ENVIRONMENT "${_rig_env}"
  LABELS "integration;rig" TIMEOUT 300)
# A rig run's record survives the next run into its folder (issue 14; README, outputs).
add_test(NAME rig.outputs
  COMMAND ${DUAV_VENV}/bin/python -m pytest -q -p no:cacheprovider
    ${CMAKE_CURRENT_SOURCE_DIR}/integration/rig/test_rig_outputs.py)
set_tests_properties(rig.outputs PROPERTIES ENVIRONMENT "${_rig_env}"
  LABELS "integration;rig" TIMEOUT 300)
