"""The public API itself: every parameter of every public function is documented, the
catalogue lists every module, records are frozen and their arrays read-only."""

from __future__ import annotations

import dataclasses
import inspect
import pkgutil
import re

import numpy as np
import pytest

import gearwhine.correlate as gc

PUBLIC_FUNCS = [getattr(gc, n) for n in gc.__all__ if inspect.isfunction(getattr(gc, n))]
RECORDS = [getattr(gc, n) for n in gc.__all__ if dataclasses.is_dataclass(getattr(gc, n))]


def _documented(doc: str) -> set[str]:
    """Names in the numpydoc ``Parameters`` section (``a : type`` or ``a, b : type``)."""
    lines = doc.splitlines()
    try:
        start = next(i for i, ln in enumerate(lines) if ln.strip() == "Parameters") + 2
    except StopIteration:
        return set()
    names: set[str] = set()
    for ln in lines[start:]:
        if ln.strip() in ("Returns", "Yields", "Raises", "Examples", "Notes", "References"):
            break
        m = re.match(r"^(\w+(?:, \w+)*)\s*(?::|$)", ln)
        if m and not ln.startswith(" "):
            names.update(n.strip() for n in m.group(1).split(","))
    return names


@pytest.mark.parametrize("fn", PUBLIC_FUNCS, ids=lambda f: f.__name__)
def test_every_parameter_is_documented(fn):
    doc = inspect.getdoc(fn) or ""
    assert doc, f"{fn.__name__} has no docstring"
    params = [p for p in inspect.signature(fn).parameters if p not in ("self",)]
    missing = [p for p in params if p not in _documented(doc)]
    assert not missing, f"{fn.__name__}: parameters not in the Parameters section: {missing}"


def test_catalogue_names_every_module():
    doc = gc.__doc__
    for m in pkgutil.iter_modules(gc.__path__):
        if not m.name.startswith("_"):
            assert f"``{m.name}``" in doc, m.name


@pytest.mark.parametrize("cls", RECORDS, ids=lambda c: c.__name__)
def test_records_are_frozen_slotted_kw_only(cls):
    params = cls.__dataclass_params__
    assert params.frozen
    assert hasattr(cls, "__slots__")
    assert all(f.kw_only for f in dataclasses.fields(cls))


def test_result_arrays_are_read_only():
    fs = 4096.0
    x = np.sin(2 * np.pi * 100 * np.arange(8192) / fs)
    rpm = np.full(x.size, 600.0)
    m = gc.order_map(x, fs, rpm, order_resolution=0.5, max_order=20.0)
    w = gc.rpm_frequency_map(x, fs, rpm, freq_resolution_hz=8.0)
    v = gc.vold_kalman(x, fs, rpm, [10.0], bandwidth_hz=5.0)
    for arr in (m.amplitude, m.order, m.density, w.amplitude, w.freq_hz, v.envelope,
                v.waveform, v.rpm):
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[0] = 0


def test_docstring_examples_run():
    # the Examples sections are runnable documentation: a sine reads A/sqrt2, etc.
    import doctest
    import importlib

    for m in pkgutil.iter_modules(gc.__path__):
        mod = importlib.import_module(f"gearwhine.correlate.{m.name}")
        res = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert res.failed == 0, m.name
