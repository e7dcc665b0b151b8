"""Small bench-like recordings and campaigns shared by the io tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["EXAMPLE", "bench_signals", "write_small_campaign"]

EXAMPLE = Path(__file__).resolve().parents[2] / "campaigns" / "example-synthetic"


def bench_signals(n: int = 4096, fs: float = 10240.0, seed: int = 3) -> dict[str, np.ndarray]:
    """An accelerometer-like tone + noise (m/s^2) and a 1-pulse-per-rev 5 V tacho at 25 Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    acc = 2.0 * np.sin(2 * np.pi * 540.0 * t) + 0.05 * rng.standard_normal(n)
    tacho = np.where(np.mod(25.0 * t, 1.0) < 0.1, 5.0, 0.0)
    return {"t": t, "acc": acc, "tacho": tacho}


def write_small_campaign(root: Path, *, extra_run: str = "", tacho: str = "ch2",
                         channel_extra: str = "") -> Path:
    """A one-WAV-run campaign (int16, acc on ch1, tacho on ch2) plus optional TOML text."""
    from scipy.io import wavfile

    root.mkdir(parents=True, exist_ok=True)
    s = bench_signals()
    codes = np.column_stack([np.round(s["acc"] * 0.0102 / 10 * 32768),
                             np.round(s["tacho"] / 10 * 32768)]).astype(np.int16)
    wavfile.write(root / "run1.wav", 10240, codes)
    (root / "run1.wav.toml").write_text('full_scale = 10.0\nraw_unit = "V"\n')
    (root / "campaign.toml").write_text(f"""
schema_version = 1
[campaign]
name = "small"
synthetic = true
[bench]
name = "test bench"
[[runs]]
name = "run1"
file = "run1.wav"
output_torque_nm = 100.0
direction = "run-up"
date = 2026-01-01
sample_rate_hz = 10240.0
[runs.tacho]
channel = "tacho"
pulses_per_rev = 1
[runs.channels.ch1]
name = "acc"
quantity = "acceleration"
unit = "m/s^2"
sensitivity = 0.0102
{channel_extra}
[runs.channels.{tacho}]
name = "tacho"
quantity = "tacho"
unit = "V"
{extra_run}
""")
    return root
