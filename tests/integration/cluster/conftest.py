"""The cluster tests' Slurm: single_node_slurm.py's, once per session, skipped with the reason
when this machine cannot run it (not root, or munge/slurm-wlm missing)."""
import pytest

from single_node_slurm import unavailable_reason, single_node_slurm


@pytest.fixture(scope="session")
def slurm():
    reason = unavailable_reason()
    if reason:
        pytest.skip(reason)
    with single_node_slurm() as cluster:
        yield cluster
