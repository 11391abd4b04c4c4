"""Shared fixtures and helpers for the mjsat tests."""

from __future__ import annotations

import os
import subprocess
import sys

# mjsat's matrices are small (at most 80 × 3961): OpenBLAS threads only contend, and on
# two shared cores they made DeePC's tests several times slower. numpy is not imported
# yet when pytest loads this file, so the setting takes effect.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest


@pytest.fixture
def run_cli():
    """Run ``python -m mjsat ARGS`` in a subprocess; returns CompletedProcess."""

    def run(*args: str, cwd=None) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "mjsat", *args],
            capture_output=True,
            text=True,
            cwd=cwd,
            timeout=300,
        )

    return run
