"""Fixtures of the io tests: a private copy of the example campaign."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # the _io_strategies / _io_helpers modules

from _io_helpers import EXAMPLE  # noqa: E402


@pytest.fixture
def example_campaign(tmp_path) -> Path:
    """A private copy of campaigns/example-synthetic (tests may modify it)."""
    dst = tmp_path / "example-synthetic"
    shutil.copytree(EXAMPLE, dst, ignore=shutil.ignore_patterns("make_*.py", "__pycache__"))
    return dst
