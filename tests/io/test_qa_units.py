"""A sensitivity per one unit applied to a channel declared in another (V/(m/s^2) on a channel
in g) is refused with one line naming the run and channel: it used to import silently,
every level 9.81 times (19.8 dB) off."""

from __future__ import annotations

import pytest
from _io_helpers import write_small_campaign

from gearwhine.cli import main


@pytest.mark.parametrize("sens_unit, ok", [
    ('"mV/g"', False),             # per g on a channel in m/s^2
    ('"V/(m/s^2)"', True),         # consistent
    ('"V / (m/s²)"', True),        # the same, typed with spaces and a superscript
    ('"V per m/s^2 (cal. 2026)"', True),  # free text: informational, not checked
])
def test_sensitivity_unit_must_match_the_channel_unit(sens_unit, ok, tmp_path, capsys):
    root = write_small_campaign(tmp_path / "c", channel_extra=f"sensitivity_unit = {sens_unit}")
    store = tmp_path / "s.h5"
    rc = main(["campaign", "import", str(root), "--store", str(store)])
    err = capsys.readouterr().err.strip().splitlines()
    if ok:
        assert rc == 0, err
        return
    assert rc == 2 and len(err) == 1, err
    assert "run 'run1'" in err[0] and "channel 'ch1'" in err[0]
    assert "sensitivity_unit='mV/g' is per g but unit='m/s^2'" in err[0]
    assert not store.exists()
