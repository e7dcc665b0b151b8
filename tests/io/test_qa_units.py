"""A sensitivity per one unit applied to a channel declared in another (V/(m/s^2) on a channel
in g) is refused with one line naming the run and channel: it used to import silently,
every level 9.81 times (19.8 dB) off."""

from __future__ import annotations

import pytest
from _io_helpers import write_small_campaign

from gearwhine.cli import main


def _import_refused(root, tmp_path, capsys, ok):
    """Import the campaign; when it must fail: exit 2, one line naming run1, no store."""
    store = tmp_path / "s.h5"
    rc = main(["campaign", "import", str(root), "--store", str(store)])
    err = capsys.readouterr().err.strip().splitlines()
    if ok:
        assert rc == 0, err
    else:
        assert rc == 2 and len(err) == 1 and "run 'run1'" in err[0], err
    return store, err


@pytest.mark.parametrize("sens_unit, ok", [
    ('"mV/g"', False),             # per g on a channel in m/s^2
    ('"V/(m/s^2)"', True),         # consistent
    ('"V / (m/s²)"', True),        # the same, typed with spaces and a superscript
    ('"V per m/s^2 (cal. 2026)"', True),  # free text: informational, not checked
])
def test_sensitivity_unit_must_match_the_channel_unit(sens_unit, ok, tmp_path, capsys):
    root = write_small_campaign(tmp_path / "c", channel_extra=f"sensitivity_unit = {sens_unit}")
    store, err = _import_refused(root, tmp_path, capsys, ok)
    if ok:
        return
    assert "channel 'ch1'" in err[0]
    assert "sensitivity_unit='mV/g' is per g but unit='m/s^2'" in err[0]
    assert not store.exists()



@pytest.mark.parametrize("extra, ppr, ok", [
    ("speed_range_rpm = [6000.0, 9000.0]", 1, False),  # another run's range
    ("speed_range_rpm = [1400.0, 1600.0]", 2, False),  # a wrong pulses_per_rev: 750 rpm
    ("speed_range_rpm = [1400.0, 1600.0]", 1, True),   # the helper's tacho: 25 Hz, 1500 rpm
])
def test_speed_range_must_match_the_tacho(extra, ppr, ok, tmp_path, capsys):
    root = write_small_campaign(tmp_path / "c")
    text = (root / "campaign.toml").read_text()
    text = text.replace("sample_rate_hz = 10240.0", f"sample_rate_hz = 10240.0\n{extra}", 1)
    text = text.replace("pulses_per_rev = 1", f"pulses_per_rev = {ppr}", 1)
    (root / "campaign.toml").write_text(text)
    store, err = _import_refused(root, tmp_path, capsys, ok)
    if ok:
        return
    assert "speed_range_rpm=[" in err[0]
    assert f"({ppr} ppr)" in err[0] and "pulses_per_rev" in err[0] and not store.exists()
