"""Shared test settings and fixtures: headless plotting, hypothesis tuned for a noisy
shared machine, and a fresh py_trees blackboard around every test."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import py_trees  # noqa: E402
import pytest  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402

# Timing varies a lot on shared CI machines: no per-example deadline, and a modest
# example budget so property tests stay quick; the properties themselves are unchanged.
settings.register_profile("vinum", deadline=None, max_examples=60, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("vinum")


@pytest.fixture(autouse=True)
def _fresh_blackboard():
    """py_trees' blackboard is process-global: every test starts and ends with an empty one."""
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()
