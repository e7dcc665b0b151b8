"""Benchmark of the correlate hot paths (prints figures; not a timed test).

A 60 s channel at 51.2 kHz, run-up 300 -> 3000 rpm (sun), mesh orders 21.6 / 43.2 / 64.8:

* order map (COT, anti-aliased, 0.05-order resolution up to order 80)  target >= 3 M samples/s
* Vold-Kalman, 1 order                                                 target >= 3 M samples/s
* Vold-Kalman, 3 orders jointly                                        target >= 1 M samples/s
* rpm from a 1-ppr tacho, rpm-frequency waterfall (for information)

Peak memory (tracemalloc, numpy buffers included) for 30 s and 60 s records shows that memory
grows linearly with the record length. Run: ``python3 bench/orders.py [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import time
import tracemalloc

import numpy as np

import gearwhine.correlate as gc

FS = 51200.0
ORDERS = [21.6, 43.2, 64.8]


def signal(duration_s: float, seed: int = 0):
    n = int(duration_s * FS)
    t = np.arange(n) / FS
    rpm = 300.0 + 2700.0 * t / duration_s
    revs = gc.revolutions_from_rpm(rpm, FS)
    rng = np.random.default_rng(seed)
    x = sum(a * np.sin(2 * np.pi * o * revs + i) for i, (o, a) in
            enumerate(zip(ORDERS, (1.0, 0.5, 0.25), strict=True)))
    x += 0.01 * rng.standard_normal(n)
    tacho = np.tanh(40 * np.sin(2 * np.pi * revs + 0.3))
    return x, rpm, tacho


def timed(fn, repeat: int):
    """Best wall time and best process CPU time of ``repeat`` runs (the CPU time is the
    figure that does not depend on other jobs sharing the machine; FFTs may use 2 threads)."""
    best = np.inf
    best_cpu = np.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return best, best_cpu


def peak_mib(fn) -> float:
    tracemalloc.start()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="15 s record instead of 60 s")
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    dur = 15.0 if a.quick else 60.0
    x, rpm, tacho = signal(dur)
    n = x.size
    cases = {
        "order map (COT, res 0.05, max order 80)": (
            lambda x=x, rpm=rpm: gc.order_map(x, FS, rpm, order_resolution=0.05,
                                              max_order=80.0), 3.0),
        "Vold-Kalman 1 order (5 Hz, waveform)": (
            lambda x=x, rpm=rpm: gc.vold_kalman(x, FS, rpm, ORDERS[:1], bandwidth_hz=5.0), 3.0),
        "Vold-Kalman 3 orders jointly (5 Hz, waveforms)": (
            lambda x=x, rpm=rpm: gc.vold_kalman(x, FS, rpm, ORDERS, bandwidth_hz=5.0), 1.0),
        "rpm from 1-ppr tacho": (lambda t=tacho: gc.rpm_from_tacho(t, FS), None),
        "rpm-frequency waterfall (2 Hz, 50 %)": (
            lambda x=x, rpm=rpm: gc.rpm_frequency_map(x, FS, rpm, freq_resolution_hz=2.0,
                                                      max_freq_hz=5000.0), None),
    }
    print(f"record: {dur:g} s at {FS / 1e3:g} kHz = {n / 1e6:.2f} M samples, 300->3000 rpm")
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'case':48s} {'wall s':>7s} {'M S/s':>7s} {'cpu s':>7s} {'M S/s':>7s} "
          f"{'target':>6s} {'ratio':>6s}")
    for name, (fn, target) in cases.items():
        dt, cpu = timed(fn, a.repeat)
        rate = n / dt / 1e6
        tgt = f"{target:g}" if target else "-"
        ratio = f"{rate / target:.2f}" if target else "-"
        print(f"{name:48s} {dt:7.3f} {rate:7.2f} {cpu:7.3f} {n / cpu / 1e6:7.2f} {tgt:>6s} "
              f"{ratio:>6s}")
    print("(ratio = wall-clock rate / target)")
    # accuracy at this size, as a sanity check of what was timed
    m = gc.order_map(x, FS, rpm, order_resolution=0.05, max_order=80.0)
    c = gc.order_cuts(m, ORDERS)
    err = 20 * np.log10(c.amplitude / (np.array([1.0, 0.5, 0.25]) / np.sqrt(2)))
    print(f"order map: max |level error| of the 3 orders {np.max(np.abs(err)):.4f} dB")
    print("peak memory (tracemalloc) vs record length:")
    for name, key in (("order map", "order map (COT, res 0.05, max order 80)"),
                      ("VKF 3 orders", "Vold-Kalman 3 orders jointly (5 Hz, waveforms)")):
        figs = []
        for d in (dur / 2, dur):
            xs, rs, _ = signal(d)
            fn = {
                "order map": lambda xs=xs, rs=rs: gc.order_map(xs, FS, rs, order_resolution=0.05,
                                                               max_order=80.0),
                "VKF 3 orders": lambda xs=xs, rs=rs: gc.vold_kalman(xs, FS, rs, ORDERS,
                                                                    bandwidth_hz=5.0),
            }[name]
            figs.append((d, peak_mib(fn), xs.nbytes / 2**20))
        (d1, p1, s1), (d2, p2, s2) = figs
        print(f"  {name:14s} {d1:4g} s: {p1:8.1f} MiB ({p1 / s1:5.2f} x input)   "
              f"{d2:4g} s: {p2:8.1f} MiB ({p2 / s2:5.2f} x input)   ratio {p2 / p1:.2f} "
              f"(linear = {d2 / d1:.2f})")
        del key


if __name__ == "__main__":
    main()
