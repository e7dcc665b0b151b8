"""``gearset show`` checks the ``[housing]`` table too: a typo'd value or key there was shown
as a valid gear set (only ``modes``/``simulate --model full`` read the table)."""

from __future__ import annotations

import pytest

from gearwhine.cli import main
from gearwhine.simulate.gearset import bundled_gearset_path


@pytest.mark.parametrize("old, new, needle", [
    ('support = "flange"', 'support = "flang"', "support='flang' must be 'feet' or 'flange'"),
    ('support = "flange"', 'suport = "flange"', "unknown key 'suport'"),
    (None, None, None),
])
def test_gearset_show_checks_the_housing_table(tmp_path, capsys, old, new, needle):
    text = bundled_gearset_path("neufond2019").read_text(encoding="utf-8")
    if old is not None:
        assert old in text
        text = text.replace(old, new, 1)
    path = tmp_path / "gs.toml"
    path.write_text(text, encoding="utf-8")
    rc = main(["gearset", "show", str(path)])
    err = capsys.readouterr().err.strip().splitlines()
    if needle is None:
        assert rc == 0 and err == []
        return
    assert rc == 2 and len(err) == 1 and "gs.toml: [housing]" in err[0] and needle in err[0], err
