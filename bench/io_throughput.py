"""Load throughput and peak memory of every recording format.

    python3 bench/io_throughput.py [--seconds 60] [--channels 8] [--rate 51200]
                                   [--formats hdf5,mcap,...] [--text-seconds 6]

A run of ``--seconds`` x ``--channels`` at ``--rate`` (default 60 s, 8 channels, 51.2 kHz:
24.6 M samples, 197 MB as float64) is written to a temporary directory in each format, then
loaded with :func:`gearwhine.io.load_recording` in a fresh interpreter per format (so memory
figures do not mix). Printed per format: file size, load time, MB/s (float64 output bytes per
second), M samples/s, CPU seconds and M samples per CPU second (less disturbed than wall time
on a busy, shared machine), the tracemalloc peak of the load (Python and numpy allocations),
the growth of the process's peak RSS (``VmHWM``, reset before the load) over its RSS before
the load (includes C-library buffers such as HDF5's chunk cache and memory-mapped file pages),
and both as a multiple of the raw float64 size. Text formats (CSV) use ``--text-seconds`` of
the same signal, since a 60 s run is 0.5 GB of text; throughput is per sample, so it compares
directly. ``--repeat`` keeps the best of several loads.

Target (issue 2): HDF5 and MCAP loads >= 100 M samples/s with peak memory <= 2x raw size.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

ALL = ("hdf5", "hdf5-lzf", "hdf5-int16", "mcap", "mcap-lz4", "wav-f64", "wav-i24", "csv",
       "tdms", "mdf4")

_CHILD = r"""
import json, sys, time, tracemalloc, warnings
import numpy as np
from gearwhine.io import load_recording
path, n_expect = sys.argv[1], int(sys.argv[2])
import h5py, mcap.reader  # imported before the baseline so only the load itself is measured
for mod in ("nptdms", "asammdf", "pandas"):
    try:
        __import__(mod)
    except ImportError:
        pass
def _status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024
    raise KeyError(key)
try:  # reset the peak-RSS mark (Linux >= 4.0), so VmHWM is the peak of the load alone
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")
except OSError:
    pass
rss0 = _status("VmRSS")
tracemalloc.start()
t0 = time.perf_counter()
c0 = time.process_time()
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    rec = load_recording(path)
dt = time.perf_counter() - t0
cpu = time.process_time() - c0
_, peak = tracemalloc.get_traced_memory()
tracemalloc.stop()
rss1 = _status("VmHWM")
assert rec.n_samples * len(rec.channels) == n_expect, (rec.n_samples, len(rec.channels))
print(json.dumps({"seconds": dt, "cpu_seconds": cpu, "tracemalloc_peak": peak,
                  "rss_growth": rss1 - rss0}))
"""


def make_signal(seconds: float, channels: int, rate: float, seed: int = 1):
    """Gear-mesh-like content: a swept tone plus noise per channel, float64, plus int16 codes."""
    rng = np.random.default_rng(seed)
    n = int(round(seconds * rate))
    t = np.arange(n) / rate
    phase = 2 * np.pi * (200.0 * t + 0.5 * 30.0 * t**2)
    data = [np.sin((k + 1) * phase) + 0.1 * rng.standard_normal(n) for k in range(channels)]
    return data


def write_format(fmt: str, path: Path, data, rate: float) -> None:
    from gearwhine.io import Channel, Recording, write_recording
    from gearwhine.io._raw import RawChannel, RawRecording

    if fmt == "hdf5-int16":
        scale = 4.0 / 32768
        rec = RawRecording(sample_rate_hz=rate, channels=tuple(
            RawChannel(name=f"ch{k}", raw=np.round(x / scale).astype(np.int16), unit="V",
                       quantity="voltage", scale=scale)
            for k, x in enumerate(data)))
        write_recording(path, rec)
        return
    rec = Recording(sample_rate_hz=rate, channels=tuple(
        Channel(name=f"ch{k}", unit="m/s^2", quantity="acceleration", data=x)
        for k, x in enumerate(data)))
    if fmt == "hdf5":
        write_recording(path, rec)
    elif fmt == "hdf5-lzf":
        write_recording(path, rec, compression="lzf")
    elif fmt == "mcap":
        write_recording(path, rec)
    elif fmt == "mcap-lz4":
        write_recording(path, rec, compression="lz4")
    elif fmt == "wav-f64":
        write_recording(path, rec, bits=64)
    elif fmt == "wav-i24":
        write_recording(path, rec, bits=24)
    elif fmt == "csv":
        write_recording(path, rec)
    elif fmt == "tdms":
        from nptdms import ChannelObject, TdmsWriter

        with TdmsWriter(path) as w:
            w.write_segment([ChannelObject("g", f"ch{k}", x, properties={
                "wf_increment": 1.0 / rate, "unit_string": "m/s^2"}) for k, x in enumerate(data)])
    elif fmt == "mdf4":
        from asammdf import MDF, Signal

        t = np.arange(data[0].size) / rate
        mdf = MDF(version="4.10")
        mdf.append([Signal(x, t, name=f"ch{k}", unit="m/s^2") for k, x in enumerate(data)])
        mdf.save(path, overwrite=True)
        mdf.close()
    else:
        raise ValueError(fmt)


SUFFIX = {"hdf5": ".h5", "hdf5-lzf": ".h5", "hdf5-int16": ".h5", "mcap": ".mcap",
          "mcap-lz4": ".mcap", "wav-f64": ".wav", "wav-i24": ".wav", "csv": ".csv",
          "tdms": ".tdms", "mdf4": ".mf4"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--channels", type=int, default=8)
    ap.add_argument("--rate", type=float, default=51200.0)
    ap.add_argument("--text-seconds", type=float, default=6.0)
    ap.add_argument("--formats", default=",".join(ALL))
    ap.add_argument("--repeat", type=int, default=2, help="loads per format (best is kept)")
    args = ap.parse_args(argv)
    formats = [f for f in args.formats.split(",") if f]
    print(f"# {args.seconds:g} s x {args.channels} channels x {args.rate:g} Hz "
          f"(text formats: {args.text_seconds:g} s)")
    hdr = (f"{'format':<11} {'file MB':>8} {'load s':>7} {'MB/s':>7} {'Msamp/s':>8} "
           f"{'cpu s':>6} {'Ms/cpu-s':>8} "
           f"{'tracemalloc':>11} {'x raw':>6} {'RSS grow':>9} {'x raw':>6}")
    print(hdr)
    results = {}
    with tempfile.TemporaryDirectory(prefix="gw-io-bench-") as tmp:
        for fmt in formats:
            secs = args.text_seconds if fmt in ("csv",) else args.seconds
            data = make_signal(secs, args.channels, args.rate)
            n_total = sum(x.size for x in data)
            raw_bytes = 8 * n_total
            path = Path(tmp) / f"run-{fmt}{SUFFIX[fmt]}"
            t0 = time.perf_counter()
            write_format(fmt, path, data, args.rate)
            t_write = time.perf_counter() - t0
            del data
            best = None
            for _ in range(max(1, args.repeat)):
                out = subprocess.run([sys.executable, "-c", _CHILD, str(path), str(n_total)],
                                     capture_output=True, text=True, cwd=REPO)
                if out.returncode != 0:
                    print(f"{fmt:<11} FAILED: {out.stderr.strip().splitlines()[-1]}")
                    break
                r = json.loads(out.stdout)
                if best is None or r["seconds"] < best["seconds"]:
                    best = r
            if best is None:
                continue
            mbps = raw_bytes / best["seconds"] / 1e6
            msps = n_total / best["seconds"] / 1e6
            results[fmt] = {**best, "msamples_per_s": msps, "mb_per_s": mbps,
                            "raw_bytes": raw_bytes, "file_bytes": path.stat().st_size,
                            "write_s": t_write}
            print(f"{fmt:<11} {path.stat().st_size / 1e6:8.1f} {best['seconds']:7.3f} "
                  f"{mbps:7.0f} {msps:8.1f} {best['cpu_seconds']:6.3f} "
                  f"{n_total / best['cpu_seconds'] / 1e6:8.0f} "
                  f"{best['tracemalloc_peak'] / 1e6:9.0f}MB "
                  f"{best['tracemalloc_peak'] / raw_bytes:6.2f} "
                  f"{best['rss_growth'] / 1e6:7.0f}MB {best['rss_growth'] / raw_bytes:6.2f}",
                  flush=True)
            path.unlink()
    for fmt in ("hdf5", "mcap"):
        if fmt in results:
            r = results[fmt]
            ok_speed = r["msamples_per_s"] >= 100.0
            ok_mem = max(r["tracemalloc_peak"], r["rss_growth"]) <= 2 * r["raw_bytes"]
            print(f"target {fmt}: {r['msamples_per_s']:.0f} M samples/s "
                  f"({'>=' if ok_speed else '<'} 100), peak memory "
                  f"{max(r['tracemalloc_peak'], r['rss_growth']) / r['raw_bytes']:.2f}x raw "
                  f"({'<=' if ok_mem else '>'} 2x): {'PASS' if ok_speed and ok_mem else 'MISS'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
