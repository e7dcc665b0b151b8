"""Campaign manifests: the example parses into frozen records; every mistake names its key."""

from __future__ import annotations

import dataclasses
import re

import pytest
from _io_helpers import EXAMPLE, write_small_campaign

from gearwhine.errors import GearwhineInputError
from gearwhine.io.campaign import Manifest, RunSpec, load_manifest


def test_example_manifest_is_labelled_synthetic_and_complete() -> None:
    m = load_manifest(EXAMPLE)
    assert isinstance(m, Manifest)
    assert m.campaign.name == "example-synthetic"
    assert m.campaign.synthetic is True
    assert "SYNTHETIC" in m.text
    assert m.bench.input_shaft == "sun" and m.bench.fixed_member == "ring"
    formats = {r.path.suffix for r in m.runs}
    assert formats == {".wav", ".h5", ".mcap", ".csv", ".tdms", ".mf4"}
    for r in m.runs:
        assert isinstance(r, RunSpec) and r.path.is_file()
        assert r.tacho.channel == "tacho" and r.tacho.pulses_per_rev == 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.runs[0].output_torque_nm = 1.0  # type: ignore[misc]


def test_defaults_merge_and_run_override() -> None:
    m = load_manifest(EXAMPLE / "campaign.toml")
    wav = m.run("runup-50Nm-wav")
    required = {c.source: c.name for c in wav.channels if c.required}
    assert required == {"ch1": "acc_000deg", "ch2": "acc_090deg", "ch3": "tacho"}
    h5 = m.run("runup-100Nm-h5")
    sens = {c.source: c.sensitivity for c in h5.channels}
    assert sens["ai0"] == 0.0102 and sens["ai2"] is None


def _edit(root, old, new):
    p = root / "campaign.toml"
    text = p.read_text()
    assert old in text
    p.write_text(text.replace(old, new, 1))


@pytest.mark.parametrize("old,new,message", [
    ('[bench]\nname = "test bench"', '[bench]\nname = "test bench"\nlocaton = "x"',
     "[bench]: unknown key 'locaton'"),
    ('synthetic = true', 'synthetic = true\ngear_set = "a.toml"',
     "[campaign]: unknown key 'gear_set'"),
    ('direction = "run-up"', 'direction = "run-up"\ntorque = 3',
     "run 'run1': unknown key 'torque'"),
    ('pulses_per_rev = 1', 'pulses_per_rev = 1\nedge = "rising"', "tacho: unknown key 'edge'"),
    ('sensitivity = 0.0102', 'sensitivity = 0.0102\nsensitivty_unit = "V"',
     "channel 'ch1': unknown key 'sensitivty_unit'"),
    ('schema_version = 1', 'schema_version = 1\n[extra]', "unknown key 'extra'"),
    ('unit = "m/s^2"', 'unit = "m/s2"', "channel 'ch1': unit='m/s2' is not a unit of accel"),
    ('unit = "V"', 'unit = "m/s^2"', "channel 'ch2': unit='m/s^2' is not a unit of tacho"),
    ('file = "run1.wav"', 'file = "run9.wav"', "run 'run1': file 'run9.wav' does not exist"),
    ('direction = "run-up"', 'direction = "up"', "direction='up' is not one of"),
    ('date = 2026-01-01', 'date = "2026-01-01"', "date='2026-01-01' must be a TOML date"),
    ('output_torque_nm = 100.0', 'output_torque_nm = "100"', "output_torque_nm='100' must be"),
    ('output_torque_nm = 100.0\n', '', "missing key 'output_torque_nm'"),
    ('pulses_per_rev = 1', 'pulses_per_rev = 0', "pulses_per_rev=0 must be an integer >= 1"),
    ('sensitivity = 0.0102', 'sensitivity = -1.0', "sensitivity=-1.0 must be finite and > 0"),
    ('quantity = "acceleration"', 'quantity = "accel"', "quantity='accel' is not one of"),
    ('schema_version = 1', 'schema_version = 2', "schema_version=2 is not supported"),
    ('name = "small"', 'name = "small campaign"', "name='small campaign' must match"),
])
def test_manifest_errors_name_the_key(tmp_path, old, new, message) -> None:
    root = write_small_campaign(tmp_path / "c")
    _edit(root, old, new)
    with pytest.raises(GearwhineInputError, match=re.escape(message)) as info:
        load_manifest(root)
    assert str(root / "campaign.toml") in str(info.value)
    assert "\n" not in str(info.value)


def test_duplicate_run_and_invalid_toml(tmp_path) -> None:
    root = write_small_campaign(tmp_path / "c")
    text = (root / "campaign.toml").read_text()
    run = text[text.index("[[runs]]"):]
    (root / "campaign.toml").write_text(text + run)
    with pytest.raises(GearwhineInputError, match="run 'run1' appears twice"):
        load_manifest(root)
    (root / "campaign.toml").write_text("[campaign\nname=")
    with pytest.raises(GearwhineInputError, match="invalid TOML"):
        load_manifest(root)
    with pytest.raises(FileNotFoundError):
        load_manifest(tmp_path / "nowhere")
