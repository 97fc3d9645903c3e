# Sweeps on a cluster: a real single-node Slurm (munged, slurmctld, slurmd on the test's own
# config in a temporary folder; needs root, skips otherwise) and the real GNU parallel.
set(DUAV_PYTHON "${DUAV_VENV}/bin/python")
add_test(NAME cluster.slurm
  COMMAND ${DUAV_PYTHON} -m pytest -q -rs -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/integration/cluster/test_slurm.py)
add_test(NAME cluster.parallel
  COMMAND ${DUAV_PYTHON} -m pytest -q -rs -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/integration/cluster/test_parallel.py)
set_tests_properties(cluster.slurm cluster.parallel PROPERTIES
  ENVIRONMENT "DUAV_RUN=$<TARGET_FILE:duav_run>" LABELS integration TIMEOUT 600)
