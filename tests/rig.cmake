# The rig through real processes (issue 5, docs/rig.md): duav_run --hw flies duav_emulator over
# a pseudo-terminal. Real time: run alone, so that parallel tests do not starve the loop.
if(TARGET duav_emulator)
  add_test(NAME rig.integration
    COMMAND ${DUAV_VENV}/bin/python -m pytest -q -p no:cacheprovider
      ${CMAKE_CURRENT_SOURCE_DIR}/integration/rig/test_rig.py)
  set_tests_properties(rig.integration PROPERTIES
    ENVIRONMENT "DUAV_RUN=$<TARGET_FILE:duav_run>;DUAV_EMULATOR=$<TARGET_FILE:duav_emulator>"
    LABELS "integration;rig" TIMEOUT 900 RUN_SERIAL TRUE)
  # The emulator flies the config's rig effects (docs/model.md, "Rig effects").
  add_test(NAME rig.effects
    COMMAND ${DUAV_VENV}/bin/python -m pytest -q -s -p no:cacheprovider
      ${CMAKE_CURRENT_SOURCE_DIR}/integration/rig/test_rig_effects.py)
  set_tests_properties(rig.effects PROPERTIES
    ENVIRONMENT "DUAV_RUN=$<TARGET_FILE:duav_run>;DUAV_EMULATOR=$<TARGET_FILE:duav_emulator>"
    LABELS "integration;rig" TIMEOUT 300 RUN_SERIAL TRUE)
  # A rig run's record survives the next run into its folder (issue 14; README, outputs).
  add_test(NAME rig.outputs
    COMMAND ${DUAV_VENV}/bin/python -m pytest -q -p no:cacheprovider
      ${CMAKE_CURRENT_SOURCE_DIR}/integration/rig/test_rig_outputs.py)
  set_tests_properties(rig.outputs PROPERTIES
    ENVIRONMENT "DUAV_RUN=$<TARGET_FILE:duav_run>;DUAV_EMULATOR=$<TARGET_FILE:duav_emulator>"
    LABELS "integration;rig" TIMEOUT 300 RUN_SERIAL TRUE)
endif()
