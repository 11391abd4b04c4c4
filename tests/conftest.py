"""Shared fixtures and helpers for the mjsat tests."""

from __future__ import annotations

import subprocess
import sys

import pytest



@pytest.fixture
def run_cli():
    """Run ``python -m mjsat ARGS`` in a subprocess; returns CompletedProcess."""

    def run(*args: str, cwd=None) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "mjsat", *args], capture_output=True,
                              text=True, cwd=cwd, timeout=300)

    return run
