"""Shared fixtures and helpers for the mjsat tests."""

from __future__ import annotations

import os

# mjsat's matrices are small (at most 80 × 3961): OpenBLAS threads only contend, and on
# two shared cores they made DeePC's tests several times slower. numpy is not imported
# yet when pytest loads this file, so the setting takes effect.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest

from tests.support import run_mjsat


@pytest.fixture
def run_cli():
    """Run ``python -m mjsat ARGS`` in a subprocess (``cwd=`` a folder to run it in);
    returns CompletedProcess."""
    return run_mjsat
