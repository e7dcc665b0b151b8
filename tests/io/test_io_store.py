"""The campaign store: atomic, idempotent, change-detecting, bit-exact."""

from __future__ import annotations

import hashlib
import os
import re

import h5py
import numpy as np
import pytest
from _io_helpers import bench_signals, write_small_campaign
from scipy.io import wavfile

from gearwhine.errors import GearwhineInputError
from gearwhine.io import load_recording
from gearwhine.io._raw import ClippingWarning
from gearwhine.io.load import load_raw
from gearwhine.io.store import (
    count_tacho_pulses,
    import_campaign,
    list_runs,
    load_run,
    load_run_raw,
    run_info,
)


def _digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _leftovers(directory) -> list[str]:
    return [p.name for p in directory.iterdir() if p.name.endswith((".importing", ".tmp"))]


@pytest.fixture
def example_store(example_campaign, tmp_path):
    store = tmp_path / "store.h5"
    report = import_campaign(example_campaign, store)
    return example_campaign, store, report


def test_import_example_campaign(example_store) -> None:
    campaign, store, report = example_store
    assert report.store_changed and len(report.added) == 6 and not report.unchanged
    runs = list_runs(store)
    assert {r.name for r in runs} == set(report.added)
    for r in runs:
        assert r.synthetic and r.campaign == "example-synthetic"
        assert r.channels == ("acc_000deg", "acc_090deg", "tacho")
        assert r.tacho_channel == "tacho" and r.pulses_per_rev == 1
        rec = load_recording(f"{store}:{r.name}")
        assert rec.metadata["output_torque_nm"] == r.output_torque_nm
        acc = rec.channel("acc_000deg")
        assert acc.unit == "m/s^2" and acc.sensor.angle_deg == 0.0
        # A physically sensible housing level: between 0.1 and 100 m/s^2 rms.
        assert 0.1 < float(np.sqrt(np.mean(acc.data**2))) < 100.0


def test_store_keeps_raw_codes_bit_exact(example_store) -> None:
    campaign, store, _ = example_store
    _, codes = wavfile.read(campaign / "recordings" / "runup_50Nm.wav")
    raw = load_run_raw(store, "runup-50Nm-wav")
    for k, c in enumerate(raw.channels):
        assert c.raw.dtype == np.int16 and c.raw.tobytes() == codes[:, k].tobytes()
    # The same float64 values as loading the source file with the manifest's mapping.
    from gearwhine.io.campaign import load_manifest
    from gearwhine.io.store import prepare_run

    m = load_manifest(campaign)
    for run in m.runs:
        fresh, _ = prepare_run(run, m)
        stored = load_run(store, run.name)
        for a, b in zip(fresh.to_recording(warn=False).channels, stored.channels, strict=True):
            assert a.data.tobytes() == b.data.tobytes(), (run.name, a.name)


def test_reimport_unchanged_does_not_touch_the_store(example_store) -> None:
    campaign, store, _ = example_store
    before = (_digest(store), os.stat(store).st_mtime_ns)
    report = import_campaign(campaign, store)
    assert not report.store_changed and len(report.unchanged) == 6 and not report.added
    assert (_digest(store), os.stat(store).st_mtime_ns) == before


def test_changed_source_is_detected_and_needs_update(example_store) -> None:
    campaign, store, _ = example_store
    csv = campaign / "recordings" / "runup_25Nm.csv"
    lines = csv.read_text().splitlines()
    cells = lines[100].split(",")
    cells[1] = "0.123456"
    lines[100] = ",".join(cells)
    csv.write_text("\n".join(lines) + "\n")
    before = _digest(store)
    with pytest.raises(GearwhineInputError, match=re.escape(
            "run 'runup-25Nm-csv': source file 'recordings/runup_25Nm.csv' changed")):
        import_campaign(campaign, store)
    assert _digest(store) == before and not _leftovers(store.parent)
    report = import_campaign(campaign, store, update=True)
    assert report.updated == ("runup-25Nm-csv",) and len(report.unchanged) == 5
    assert "source file" in report.changes[0]
    assert load_recording(f"{store}:runup-25Nm-csv").channel("acc_000deg").data[99] == 0.123456
    # The other runs were copied over unchanged, bit for bit.
    assert len(list_runs(store)) == 6


def test_changed_manifest_entry_is_detected(example_store) -> None:
    campaign, store, _ = example_store
    p = campaign / "campaign.toml"
    p.write_text(p.read_text().replace("output_torque_nm = 100.0", "output_torque_nm = 90.0"))
    with pytest.raises(GearwhineInputError, match="run 'runup-100Nm-h5': its manifest entry "
                                                  "changed"):
        import_campaign(campaign, store)
    report = import_campaign(campaign, store, update=True)
    assert report.updated == ("runup-100Nm-h5",)
    assert run_info(store, "runup-100Nm-h5").output_torque_nm == 90.0


def test_run_names_never_collide_silently(tmp_path) -> None:
    a = write_small_campaign(tmp_path / "a")
    b = write_small_campaign(tmp_path / "b")
    (b / "campaign.toml").write_text((b / "campaign.toml").read_text().replace(
        'name = "small"', 'name = "other"'))
    store = tmp_path / "s.h5"
    import_campaign(a, store)
    before = _digest(store)
    with pytest.raises(GearwhineInputError, match="already holds a run of that name from "
                                                  "campaign 'small'"):
        import_campaign(b, store)
    assert _digest(store) == before


def test_failed_import_leaves_no_store_and_no_temp(tmp_path) -> None:
    # The second run's file has NaN samples: nothing is written, not even the first run.
    root = write_small_campaign(tmp_path / "c", extra_run="""
[[runs]]
name = "run2"
file = "bad.csv"
output_torque_nm = 100.0
direction = "run-up"
date = 2026-01-01
[runs.tacho]
channel = "tacho"
pulses_per_rev = 1
""")
    (root / "bad.csv").write_text("time_s,acc [m/s^2],tacho [V]\n0,1,0\n0.1,nan,5\n0.2,1,0\n")
    store = tmp_path / "s.h5"
    with pytest.raises(GearwhineInputError, match=r"run 'run2': .*bad\.csv: line 3, column "
                                                  r"'acc \[m/s\^2\]': missing or NaN"):
        import_campaign(root, store)
    assert not store.exists() and not _leftovers(tmp_path)


def test_failed_import_leaves_existing_store_exactly(example_store, tmp_path) -> None:
    campaign, store, _ = example_store
    root = write_small_campaign(tmp_path / "c", tacho="ch1")  # tacho mapped twice
    before = _digest(store)
    with pytest.raises(GearwhineInputError):
        import_campaign(root, store)
    assert _digest(store) == before and not _leftovers(store.parent)


def test_sample_rate_mismatch(tmp_path) -> None:
    root = write_small_campaign(tmp_path / "c")
    p = root / "campaign.toml"
    p.write_text(p.read_text().replace("sample_rate_hz = 10240.0", "sample_rate_hz = 10000.0"))
    with pytest.raises(GearwhineInputError, match=r"run 'run1': run1\.wav: sample-rate mismatch"
                                                  r": the file is sampled at 10240 Hz"):
        import_campaign(root, tmp_path / "s.h5")


def test_tacho_without_pulses(tmp_path) -> None:
    root = write_small_campaign(tmp_path / "c")
    s = bench_signals()
    codes = np.column_stack([np.round(s["acc"] * 0.0102 / 10 * 32768),
                             np.full(s["acc"].size, 16000)]).astype(np.int16)  # flat tacho
    wavfile.write(root / "run1.wav", 10240, codes)
    with pytest.raises(GearwhineInputError, match="run 'run1': run1.wav: tacho channel 'tacho' "
                                                  "has no pulses"):
        import_campaign(root, tmp_path / "s.h5")
    assert not (tmp_path / "s.h5").exists()


def test_tacho_pulse_count_truth() -> None:
    s = bench_signals(n=10240)  # 1 s of a 25 Hz, 1-pulse-per-rev tacho, high at t = 0
    # 25 pulses, but the first is already high at t = 0: 24 rising edges.
    assert count_tacho_pulses(s["tacho"]) == 24
    rng = np.random.default_rng(0)
    noisy = s["tacho"] + 0.3 * rng.standard_normal(s["tacho"].size)  # 6 % of the 5 V swing
    # Hysteresis at 40/60 % of the range rejects noise far below the swing.
    assert count_tacho_pulses(noisy) == 24
    assert count_tacho_pulses(np.zeros(100)) == 0


def test_clipped_channel_refused_unless_accepted(tmp_path) -> None:
    root = write_small_campaign(tmp_path / "c")
    s = bench_signals()
    acc = np.clip(np.round(s["acc"] * 20000), -32768, 32767)  # saturates the ADC
    codes = np.column_stack([acc, np.round(s["tacho"] / 10 * 32768)]).astype(np.int16)
    wavfile.write(root / "run1.wav", 10240, codes)
    with pytest.raises(GearwhineInputError, match="channel 'acc' is clipped"):
        import_campaign(root, tmp_path / "s.h5")
    p = root / "campaign.toml"
    p.write_text(p.read_text().replace("sensitivity = 0.0102",
                                       "sensitivity = 0.0102\naccept_clipped = true"))
    with pytest.warns(ClippingWarning, match="'acc' is clipped"):
        report = import_campaign(root, tmp_path / "s.h5")
    assert report.warnings and run_info(tmp_path / "s.h5", "run1").clipped_channels == ("acc",)
    with pytest.warns(ClippingWarning, match="'acc' is clipped"):  # loading it warns again
        assert load_recording(f"{tmp_path / 's.h5'}:run1").channel("acc").clipped


def test_store_path_member_errors(example_store) -> None:
    _, store, _ = example_store
    with pytest.raises(GearwhineInputError, match="no run 'nope' in this store"):
        load_recording(f"{store}:nope")
    with pytest.raises(GearwhineInputError, match=r"is a campaign store; name a run"):
        load_recording(store)
    assert load_raw(f"{store}:runup-100Nm-h5").n_samples == 30720
    with h5py.File(store) as f:
        assert f.attrs["gearwhine_format"] == "campaign_store"
        assert "SYNTHETIC" in f["campaigns/example-synthetic"].attrs["manifest_toml"]


def test_gearset_reference_is_validated_and_stored(tmp_path) -> None:
    root = write_small_campaign(tmp_path / "c")
    p = root / "campaign.toml"
    text = p.read_text()
    p.write_text(text.replace("synthetic = true", 'synthetic = true\ngearset = "bundled:nope"'))
    with pytest.raises(GearwhineInputError, match=r"gearset='bundled:nope'.*no bundled gear set"):
        import_campaign(root, tmp_path / "s.h5")
    p.write_text(text.replace("synthetic = true",
                              'synthetic = true\ngearset = "bundled:neufond2019"'))
    import_campaign(root, tmp_path / "s.h5")
    with h5py.File(tmp_path / "s.h5") as f:
        assert "[" in f["campaigns/small"].attrs["gearset_toml"]  # the TOML text, kept


def test_concurrent_import_is_refused(tmp_path) -> None:
    from gearwhine.io.store import _Lock

    root = write_small_campaign(tmp_path / "c")
    store = tmp_path / "s.h5"
    with _Lock(store), pytest.raises(GearwhineInputError, match="another import into this "
                                                                "store is running"):
        import_campaign(root, store)
    assert not store.exists()
    import_campaign(root, store)  # the lock is released
    assert [r.name for r in list_runs(store)] == ["run1"]


def test_import_leaves_no_lock_file_and_refuses_a_concurrent_import(example_store) -> None:
    import fcntl

    from gearwhine.io.store import _Lock

    campaign, store, _ = example_store
    lock = store.with_name(store.name + ".lock")
    # Nothing but the store is left beside it after an import.
    assert not lock.exists()
    # While one import holds the lock, another one is refused with a message naming the lock.
    with _Lock(store):
        assert lock.exists()
        fd = os.open(lock, os.O_RDWR)
        try:
            with pytest.raises(BlockingIOError):
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        finally:
            os.close(fd)
        with pytest.raises(GearwhineInputError, match="another import"):
            import_campaign(campaign, store)
    assert not lock.exists()
