"""Architecture checks: numerics stay free of plotting, file formats and rerun."""

from __future__ import annotations

import subprocess
import sys

import pytest

FORBIDDEN = ("matplotlib", "rerun", "h5py", "mcap")


@pytest.mark.parametrize("package", ["gearwhine.simulate", "gearwhine.correlate"])
def test_numerics_import_no_io_or_plotting(package: str) -> None:
    # A fresh interpreter: importing every module of the numerics packages must not pull in
    # matplotlib, rerun, h5py or mcap (DESIGN.md, "Layout").
    code = f"""
import importlib, pkgutil, sys
import {package} as pkg
for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
    importlib.import_module(m.name)
bad = sorted({{name.split(".")[0] for name in sys.modules}} & set({FORBIDDEN!r}))
print(",".join(bad))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"{package} imports {out.stdout.strip()}"


def test_cli_help_lists_commands() -> None:
    from gearwhine.cli import build_parser

    text = build_parser().format_help()
    assert "demo" in text


def test_cli_without_command_exits_2(capsys) -> None:
    from gearwhine.cli import main

    assert main([]) == 2


def test_package_has_version_and_all() -> None:
    import gearwhine

    assert gearwhine.__version__
    assert "__version__" in gearwhine.__all__
