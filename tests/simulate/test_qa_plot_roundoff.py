"""``simulate --plot`` with a housing at rounding level (the lumped model under in-phase
planets) says so in the waterfall and Lw figures, not only in a stderr line: a PNG looked at
later must not read as physics."""

from __future__ import annotations

from matplotlib.figure import Figure

from gearwhine.cli import main


def test_rounding_level_housing_is_marked_in_the_figures(tmp_path, monkeypatch, capsys):
    titles: dict[str, list[str]] = {}
    save = Figure.savefig

    def spy(self, fname, *a, **k):
        titles[str(fname).rsplit("/", 1)[-1]] = [ax.get_title() for ax in self.axes]
        return save(self, fname, *a, **k)

    monkeypatch.setattr(Figure, "savefig", spy)
    assert main(["simulate", "neufond2019", "--speeds-rpm", "1000:3000:1000", "--torque-nm",
                 "100", "--model", "lumped", "--positions", "16", "--out",
                 str(tmp_path / "S.h5"), "--plot", str(tmp_path / "p")]) == 0
    assert "rounding level" in capsys.readouterr().err
    for name in ("waterfall.png", "lw_vs_speed.png"):
        assert any("AT ROUNDING LEVEL" in t and "not physics" in t for t in titles[name]), (
            name, titles[name])
    assert not any("ROUNDING" in t for t in titles["dte_vs_mesh_frequency.png"])
