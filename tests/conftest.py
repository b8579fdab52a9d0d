"""Shared pytest settings.

Physics tests are marked ``slow``. They always run (CI included) in their short form; set
``CPSTEP_FULL=1`` to run their long form (longer walks, finer sweeps).
"""

from __future__ import annotations

import logging
import os

import matplotlib
import pytest

matplotlib.use("Agg")
logging.getLogger("drake").setLevel(logging.WARNING)


@pytest.fixture(scope="session")
def full_run() -> bool:
    """True when the long forms of the slow physics tests are asked for (CPSTEP_FULL=1)."""
    return os.environ.get("CPSTEP_FULL", "0") == "1"
