"""Design sweeps on a real 2-process LocalCluster: equal to in-process, exactly once, resumable.

Each variant is the lumped seed set on a coarse contact grid and 10 speeds (~0.15 s).
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed", reason="needs the batch extra (dask distributed)")

from gearwhine.batch.spec import expand_variants, parse_sweep_spec
from gearwhine.batch.sweep import METRICS, compute_variant, run_sweep, setup_sweep
from gearwhine.io.sweep_h5 import read_sweep
from tests.batch._specs import SPEC, write_coarse_gearset

REPO = Path(__file__).resolve().parents[2]


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def spec_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("spec")
    write_coarse_gearset(d)
    (d / "spec.toml").write_text(SPEC)
    return d


@pytest.fixture(scope="module")
def spec(spec_dir):
    return parse_sweep_spec(SPEC, source="spec.toml", base_dir=spec_dir)


@pytest.fixture(scope="module")
def reference(spec):
    """The same variants run one by one in this process."""
    setup = setup_sweep(spec)
    return {v.variant_id: compute_variant(setup, v) for v in expand_variants(spec)}


def _assert_same(got, ref) -> None:
    assert got.status == ref.status and got.error == ref.error and got.notes == ref.notes
    for m in METRICS:
        # the same code on the same machine with single-threaded BLAS: bit-identical is what
        # we expect; 1e-12 relative is the bound (a different BLAS kernel path)
        np.testing.assert_allclose(got.metrics[m], ref.metrics[m], rtol=1e-12, atol=0.0,
                                   equal_nan=True, err_msg=m)
    np.testing.assert_allclose(got.lw_db, ref.lw_db, rtol=1e-12, atol=0, equal_nan=True)
    np.testing.assert_allclose(got.dte_pp_um, ref.dte_pp_um, rtol=1e-12, atol=0,
                               equal_nan=True)


def test_sweep_equals_in_process_then_resumes(tmp_path, spec_dir, spec, reference,
                                               dask_client) -> None:
    out, csv = tmp_path / "sweep.h5", tmp_path / "sweep.csv"
    rep = run_sweep(spec, out, csv=csv, client=dask_client, flush_s=0.0)
    assert (rep.total, rep.already, rep.computed, rep.errors) == (6, 0, 6, 2)
    stored = read_sweep(out)
    assert set(stored.results) == set(reference)
    for vid, ref in reference.items():
        _assert_same(stored.results[vid], ref)
    # the failing variants are rows with their message; the others completed
    errs = [r for r in stored.results.values() if r.status == "error"]
    assert len(errs) == 2 and all("not small errors" in r.error for r in errs)
    assert sum(r.status == "ok" for r in stored.results.values()) == 4
    lines = csv.read_text().splitlines()
    assert lines[0].startswith("variant_id,operating.output_torque_nm,"
                               "errors.planet_position_error_um[1],status,lw_mean_db,lw_max_db,"
                               "dte_max_um,critical_speed_rpm")
    assert len(lines) == 7

    # re-run: nothing computed, both files byte-identical and not even rewritten
    sha, mtime, csv_sha = _sha(out), out.stat().st_mtime_ns, _sha(csv)
    rep2 = run_sweep(spec, out, csv=csv, client=dask_client)
    assert (rep2.computed, rep2.already, rep2.file_changed) == (0, 6, False)
    assert _sha(out) == sha and out.stat().st_mtime_ns == mtime and _sha(csv) == csv_sha

    # one more [vary] value: only its 3 variants run; the finished rows are kept bit for bit
    grown = parse_sweep_spec(SPEC.replace("[80.0, 100.0]", "[80.0, 90.0, 100.0]"),
                             base_dir=spec_dir)
    rep3 = run_sweep(grown, out, csv=csv, client=dask_client)
    assert (rep3.total, rep3.already, rep3.computed) == (9, 6, 3)
    again = read_sweep(out)
    assert len(again.results) == 9
    for vid in reference:
        a, b = again.results[vid], stored.results[vid]
        assert a.metrics.keys() == b.metrics.keys()
        assert all(np.array_equal(a.metrics[m], b.metrics[m], equal_nan=True) for m in METRICS)
        assert np.array_equal(a.lw_db, b.lw_db, equal_nan=True) and a.elapsed_s == b.elapsed_s


def test_killed_worker_every_variant_exactly_once(tmp_path, spec, reference,
                                                  dask_client) -> None:
    killed = []
    stop = threading.Event()

    def killer() -> None:
        # SIGKILL the first worker seen running a variant (mid-task: the scheduler must retry)
        while not stop.is_set() and not killed:
            busy = [w for w, keys in dask_client.processing().items()
                    if any("variant-" in str(k) for k in keys)]
            if busy:
                for pid in dask_client.run(os.getpid, workers=busy[:1]).values():
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
            time.sleep(0.01)

    th = threading.Thread(target=killer, daemon=True)
    th.start()
    out = tmp_path / "sweep.h5"
    try:
        rep = run_sweep(spec, out, client=dask_client, flush_s=0.0)
    finally:
        stop.set()
        th.join()
    assert killed, "no worker was seen running a variant"
    assert not rep.lost and rep.computed == 6
    import h5py

    with h5py.File(out, "r") as f:
        ids = [x.decode() for x in f["results/variant_id"][()]]
        table_ids = [x.decode() for x in f["table/variant_id"][()]]
    assert sorted(ids) == sorted(reference) and len(set(ids)) == len(ids) == 6
    assert len(table_ids) == len(set(table_ids)) == 6
    stored = read_sweep(out)
    for vid, ref in reference.items():
        _assert_same(stored.results[vid], ref)
    # the nanny restarted the killed worker: a new process
    dask_client.wait_for_workers(2, timeout=60)
    assert not set(killed) & set(dask_client.run(os.getpid).values())


@pytest.mark.slow
def test_killed_client_loses_nothing_written(tmp_path, spec_dir, spec, reference,
                                             dask_client) -> None:
    # the CLI as a separate client process on the test cluster (--scheduler), killed hard
    spec_file = spec_dir / "spec.toml"
    out = tmp_path / "sweep.h5"
    env = {**os.environ, "PYTHONPATH": str(REPO), "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "gearwhine.cli", "sweep", str(spec_file), "--out", str(out),
         "--scheduler", dask_client.scheduler.address, "--flush-s", "0"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        t0 = time.monotonic()
        n = 0
        while time.monotonic() - t0 < 90 and proc.poll() is None:
            if out.exists():
                try:
                    n = len(read_sweep(out).results)
                except Exception:  # only complete files may ever be seen
                    raise AssertionError("a reader saw an incomplete sweep file") from None
                if n >= 2:
                    break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)   # the client process (the cluster is ours)
        proc.wait()
    stored = read_sweep(out)                  # the last complete file, readable
    k = len(stored.results)
    assert 2 <= k <= 6
    for vid, res in stored.results.items():
        _assert_same(res, reference[vid])
    rep = run_sweep(spec, out, client=dask_client)
    assert (rep.already, rep.computed) == (k, 6 - k)
    assert set(read_sweep(out).results) == set(reference)
