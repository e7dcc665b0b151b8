"""``gearwhine cache``: a typo'd --kind or a bad $GEARWHINE_CACHE_MAX_MB is one line, exit 2
(they used to report "removed 0 entries" and "size limit: none", exit 0)."""

from __future__ import annotations

from gearwhine.cli import main


def test_cache_clear_unknown_kind_and_bad_size_limit(tmp_path, capsys, monkeypatch) -> None:
    (tmp_path / "modal").mkdir()
    assert main(["cache", "--dir", str(tmp_path), "clear", "--kind", "modl"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--kind 'modl'" in err[0] and "modal" in err[0], err
    assert (tmp_path / "modal").is_dir()
    # a known kind with no entries is fine
    assert main(["cache", "--dir", str(tmp_path), "clear", "--kind", "excitation"]) == 0
    capsys.readouterr()

    monkeypatch.setenv("GEARWHINE_CACHE_MAX_MB", "2GB")
    assert main(["cache", "--dir", str(tmp_path), "info"]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "$GEARWHINE_CACHE_MAX_MB='2GB'" in err[0], err
    assert "size limit: none" not in captured.out
