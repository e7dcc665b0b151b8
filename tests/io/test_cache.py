"""The cache of model results: keys, hits, atomic writes, corruption, the CLI."""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from gearwhine.cli import main
from gearwhine.errors import GearwhineInputError
from gearwhine.io import cache


def _npz_codec():
    def encode(v, path: Path) -> None:
        np.savez(path, v=v)

    def decode(path: Path):
        with np.load(path) as z:
            return z["v"]

    return {"encode": encode, "decode": decode, "suffix": ".npz"}


class _Counter:
    def __init__(self, value):
        self.value = value
        self.calls = 0

    def __call__(self):
        self.calls += 1
        return self.value


def test_hit_after_miss_and_keys_follow_every_part(tmp_path):
    v = np.arange(10.0)
    comp = _Counter(v)
    ev: list = []
    kw = dict(root=tmp_path, on_event=ev.append, **_npz_codec())
    a = cache.get_or_compute("test", {"x": 1.0, "name": "a"}, comp, **kw)
    b = cache.get_or_compute("test", {"name": "a", "x": 1.0}, comp, **kw)  # order-free
    assert comp.calls == 1 and [e.status for e in ev] == ["miss", "hit"]
    assert_array_equal(a, v) and assert_array_equal(b, v)
    # any change of a part is another entry: a float one ulp away, an array element
    cache.get_or_compute("test", {"x": np.nextafter(1.0, 2.0), "name": "a"}, comp, **kw)
    assert comp.calls == 2
    k1 = cache.cache_key("test", {"a": np.zeros(3)})
    k2 = cache.cache_key("test", {"a": np.array([0.0, 0.0, 1e-300])})
    assert k1 != k2 and k1 == cache.cache_key("test", {"a": np.zeros(3)})
    assert cache.cache_key("other", {"a": np.zeros(3)}) != k1
    info = cache.cache_info(tmp_path)
    assert info["kinds"]["test"]["entries"] == 2 and info["temporary_files"] == 0


def test_corrupt_entry_is_detected_by_its_hash_and_rebuilt(tmp_path):
    v = np.linspace(0.0, 1.0, 1000)
    comp = _Counter(v)
    ev: list = []
    kw = dict(root=tmp_path, on_event=ev.append, **_npz_codec())
    cache.get_or_compute("test", {"k": 1}, comp, **kw)
    payload = ev[-1].path
    raw = bytearray(payload.read_bytes())
    raw[len(raw) // 2] ^= 0xFF  # one flipped byte inside the array data
    payload.write_bytes(bytes(raw))
    with pytest.warns(UserWarning, match="hash check"):
        out = cache.get_or_compute("test", {"k": 1}, comp, **kw)
    assert ev[-1].status == "rebuilt" and comp.calls == 2
    assert_array_equal(out, v)
    # the rebuilt entry is valid again: a plain hit, no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cache.get_or_compute("test", {"k": 1}, comp, **kw)
    assert ev[-1].status == "hit" and comp.calls == 2
    # a damaged manifest counts as corrupt too
    man = payload.with_name(payload.name + ".json")
    man.write_text("{not json", encoding="utf-8")
    with pytest.warns(UserWarning, match="hash check"):
        cache.get_or_compute("test", {"k": 1}, comp, **kw)
    assert ev[-1].status == "rebuilt" and comp.calls == 3


def test_interrupted_write_leaves_no_entry(tmp_path):
    def encode_then_die(v, path: Path) -> None:
        path.write_bytes(b"half a payload")
        raise KeyboardInterrupt  # the user's ctrl-C in the middle of the write

    with pytest.raises(KeyboardInterrupt):
        cache.get_or_compute("test", {"k": 2}, lambda: np.ones(3), encode=encode_then_die,
                             decode=lambda p: None, root=tmp_path)
    assert cache.cache_info(tmp_path)["entries"] == 0
    assert not [p for p in tmp_path.rglob("*") if p.is_file()]  # temp file removed
    # a run killed harder (no cleanup) leaves a temp file and a payload without manifest:
    # neither counts, the next run recomputes, clear() removes the leftovers
    key = cache.cache_key("test", {"k": 2})
    folder = tmp_path / "test" / key[:2]
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{key}.tmp-123.npz").write_bytes(b"x")
    (folder / f"{key}.npz").write_bytes(b"y")
    comp = _Counter(np.ones(3))
    ev: list = []
    out = cache.get_or_compute("test", {"k": 2}, comp, root=tmp_path, on_event=ev.append,
                               **_npz_codec())
    assert comp.calls == 1 and ev[-1].status in ("miss", "rebuilt")
    assert_array_equal(out, np.ones(3))
    assert cache.cache_info(tmp_path)["temporary_files"] == 1
    assert cache.clear(tmp_path) == 1
    assert not [p for p in tmp_path.rglob("*") if p.is_file()]


def test_disabled_cache_computes_and_writes_nothing(tmp_path):
    comp = _Counter(np.zeros(2))
    for _ in range(2):
        cache.get_or_compute("test", {"k": 3}, comp, root=tmp_path, enabled=False,
                             **_npz_codec())
    assert comp.calls == 2 and not any(tmp_path.iterdir())


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "c"))
    assert cache.default_cache_dir() == tmp_path / "c"
    monkeypatch.delenv(cache.CACHE_ENV)
    if os.name == "posix" and os.uname().sysname == "Linux":
        monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
        assert cache.default_cache_dir() == tmp_path / "xdg" / "gearwhine"
        monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")  # the XDG rule
        assert cache.default_cache_dir() == Path.home() / ".cache" / "gearwhine"


def test_fingerprint_refuses_what_it_cannot_hash():
    with pytest.raises(GearwhineInputError, match="anonymous"):
        cache.fingerprint({"damping": lambda f: 0.02})
    with pytest.raises(GearwhineInputError, match="fingerprint"):
        cache.fingerprint({"x": object()})
    assert cache.fingerprint({"x": float("nan")}) == cache.fingerprint({"x": float("nan")})


def test_modal_basis_round_trips_bit_exact(tmp_path):
    ev: list = []
    kw = dict(model="lumped", root=tmp_path, on_event=ev.append)
    a = cache.cached_modal_basis("neufond2019", **kw)
    b = cache.cached_modal_basis("neufond2019", **kw)
    assert [e.status for e in ev] == ["miss", "hit"]
    for name in ("freq_hz", "zeta", "r", "energy_ratio", "obs_shapes", "surface_shapes",
                 "mesh_compliance_m_per_n", "mesh_stiffness_n_per_m"):
        assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.mode_type == b.mode_type and a.obs_names == b.obs_names
    # another f_max is another entry
    cache.cached_modal_basis("neufond2019", fmax_hz=5000.0, **kw)
    assert ev[-1].status == "miss"


def test_cache_cli_info_and_clear(tmp_path, capsys):
    cache.get_or_compute("test", {"k": 4}, lambda: np.ones(2), root=tmp_path, **_npz_codec())
    assert main(["cache", "--dir", str(tmp_path), "info", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["entries"] == 1 and d["kinds"]["test"]["entries"] == 1
    assert main(["cache", "--dir", str(tmp_path), "clear", "--kind", "test"]) == 0
    assert "removed 1 test entries" in capsys.readouterr().out
    assert main(["cache", "--dir", str(tmp_path), "info"]) == 0
    assert "0 entries" in capsys.readouterr().out
    assert main(["cache", "--dir", str(tmp_path), "clear", "--kind", "../x"]) == 2


class _ModelWarning(UserWarning):
    pass


def test_warnings_of_the_computation_come_back_on_a_hit(tmp_path):
    def compute():
        warnings.warn("planet 2 carries no load", _ModelWarning, stacklevel=1)
        return np.ones(2)

    kw = dict(root=tmp_path, **_npz_codec())
    with pytest.warns(_ModelWarning, match="planet 2 carries no load"):
        cache.get_or_compute("test", {"k": 5}, compute, **kw)
    with pytest.warns(_ModelWarning, match=r"planet 2 carries no load \(from the cache\)"):
        cache.get_or_compute("test", {"k": 5}, compute, **kw)


def test_sector_influence_files_live_in_the_shared_cache(monkeypatch, tmp_path):
    # one cache folder for every model result: the gear-sector FE influence files of
    # io.sector_cache go to $GEARWHINE_CACHE/sector, and `cache info|clear` see them
    from gearwhine.io import sector_cache

    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "c"))
    assert sector_cache.default_cache_dir() == tmp_path / "c" / "sector"
    d = tmp_path / "c" / "sector"
    d.mkdir(parents=True)
    key = "ab" * 32
    (d / f"{key}.npz").write_bytes(b"x" * 10)
    (d / "notes.npz").write_bytes(b"user file")  # not named by a key: never counted or removed
    info = cache.cache_info()
    assert info["kinds"]["sector"] == {"entries": 1, "bytes": 10}
    assert cache.clear(kind="sector") == 1
    assert not (d / f"{key}.npz").exists() and (d / "notes.npz").exists()


def test_cache_is_pruned_least_recently_used_first(tmp_path, monkeypatch, capsys):
    kw = dict(root=tmp_path, **_npz_codec())
    monkeypatch.setenv(cache.CACHE_MAX_ENV, "0")          # no limit while filling
    for k in range(4):
        cache.get_or_compute("test", {"k": k}, lambda: np.zeros(12_500), **kw)  # ~100 kB
    mans = {json.loads(m.read_text())["parts"]["k"]: m
            for m in (tmp_path / "test").glob("??/*.json")}
    for k, m in mans.items():
        os.utime(m, (1_000_000 + k, 1_000_000 + k))        # k = 0 oldest ... 3 newest
    one = cache.cache_info(tmp_path)["bytes"] / 4
    # a hit makes entry 0 the most recently used
    ev: list = []
    cache.get_or_compute("test", {"k": 0}, lambda: None, on_event=ev.append, **kw)
    assert ev[0].status == "hit"
    # a fifth write with room for three entries: the two least recently used (1, 2) go,
    # the hit one (0), the newest (3) and the one just written (4) stay
    monkeypatch.setenv(cache.CACHE_MAX_ENV, f"{3.5 * one / 1e6}")
    cache.get_or_compute("test", {"k": 4}, lambda: np.zeros(12_500), **kw)
    left = sorted(json.loads(m.read_text())["parts"]["k"]
                  for m in (tmp_path / "test").glob("??/*.json"))
    assert left == [0, 3, 4]
    assert cache.cache_info(tmp_path)["bytes"] <= 3.5 * one
    # by hand: down to one entry (the oldest go), then a bad limit is one line, exit 2
    assert main(["cache", "--dir", str(tmp_path), "prune", "--max-mb",
                 f"{1.5 * one / 1e6}"]) == 0
    assert "removed 2 entries" in capsys.readouterr().out
    assert cache.cache_info(tmp_path)["entries"] == 1
    assert main(["cache", "--dir", str(tmp_path), "prune", "--max-mb", "-1"]) == 2
    monkeypatch.setenv(cache.CACHE_MAX_ENV, "lots")
    with pytest.raises(GearwhineInputError, match="GEARWHINE_CACHE_MAX_MB"):
        cache.max_cache_bytes()
