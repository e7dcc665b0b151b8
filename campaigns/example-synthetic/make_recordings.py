"""Regenerate the SYNTHETIC recordings of the example-synthetic campaign (deterministic).

    python3 campaigns/example-synthetic/make_recordings.py [--out DIR]

Nothing here was measured. Each run is a short speed sweep of the seed planetary set
(Neufond et al. 2019, DOI 10.1177/0954406219853313: Zs = 27, Zr = 108, three planets, ring
fixed, sun input, carrier output) seen by two radial housing accelerometers (0 and 90 deg) and
a 1-pulse-per-revolution tacho on the sun shaft.

Signal model (kinematics of DESIGN.md, "Kinematics cheat sheet")
----------------------------------------------------------------
* sun speed f_s(t) ramps linearly between the run's end speeds; sun angle theta_s = 2 pi int f_s;
* carrier angle theta_c = theta_s Zs / (Zs + Zr) = theta_s / 5; mesh angle Zr theta_c, i.e. the
  mesh is sun order 21.6 (1080 Hz at 3000 rpm);
* acceleration = sum over mesh harmonics h = 1..3 of A_h |H(h f_mesh)| sin(h Zr theta_c + phi_h),
  multiplied by a planet-pass window (each of the 3 planets raises the level as it passes the
  sensor: sidebands at h f_mesh +/- k 3 f_c), plus a sun-order-1 unbalance line and white
  noise. |H| is a housing magnification with two modes (1.4 kHz, zeta 0.04; 2.9 kHz,
  zeta 0.05); amplitudes grow with output torque (static transmission error grows with load).
  Levels are a few m/s^2 near resonance, typical of a gearbox housing;
* accelerometers: 10.2 mV/(m/s^2) (100 mV/g) into a +/-10 V, 16-bit ADC (WAV, HDF5, MCAP, TDMS,
  MDF4 runs); the CSV run is written in physical units by pandas.

Each format gets its own run so every reader is exercised; the seeds are fixed, and the writers
are deterministic (HDF5 without time stamps, MDF4 with a fixed header time), so running this
script again reproduces the files byte for byte.
"""

from __future__ import annotations

import argparse
import json
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ZS, ZR, N_PLANETS = 27, 108, 3
SENSITIVITY_V = 0.0102  # V per m/s^2 (100 mV/g)
ADC_FULL_SCALE_V = 10.0
SENSORS = (("acc_000deg", 0.0), ("acc_090deg", 90.0))
MODES = ((1400.0, 0.04, 2.5), (2900.0, 0.05, 1.5))  # (f_n Hz, zeta, gain)
HARMONICS = ((1, 1.0, 0.0), (2, 0.45, 1.1), (3, 0.2, 2.3))  # (h, relative amplitude, phase)

RUNS = (
    # name, file, fs, duration, rpm start, rpm end, torque, seed
    ("runup-50Nm-wav", "runup_50Nm.wav", 10240, 3.0, 600.0, 3000.0, 50.0, 1),
    ("runup-100Nm-h5", "runup_100Nm.h5", 10240, 3.0, 600.0, 3000.0, 100.0, 2),
    ("rundown-50Nm-mcap", "rundown_50Nm.mcap", 10240, 3.0, 3000.0, 600.0, 50.0, 3),
    ("runup-25Nm-csv", "runup_25Nm.csv", 5120, 2.0, 600.0, 2400.0, 25.0, 4),
    ("runup-75Nm-tdms", "runup_75Nm.tdms", 10240, 2.0, 600.0, 3000.0, 75.0, 5),
    ("runup-50Nm-mdf4", "runup_50Nm.mf4", 10240, 2.0, 900.0, 3000.0, 50.0, 6),
)


def housing_gain(f_hz: np.ndarray) -> np.ndarray:
    """|H(f)|: 1 (rigid-body level) plus two single-DOF resonances, dimensionless."""
    g = np.ones_like(f_hz)
    for fn, zeta, gain in MODES:
        r = f_hz / fn
        g = g + gain * r**2 / np.sqrt((1 - r**2) ** 2 + (2 * zeta * r) ** 2) * 2 * zeta
    return g


def synthesize(fs: float, duration: float, rpm0: float, rpm1: float, torque_nm: float,
               seed: int) -> dict[str, np.ndarray]:
    """Physical signals: accelerations in m/s^2, tacho in V, sun speed in rpm."""
    rng = np.random.default_rng(seed)
    n = int(round(fs * duration))
    t = np.arange(n) / fs
    f_sun = (rpm0 + (rpm1 - rpm0) * t / duration) / 60.0
    theta_s = 2 * np.pi * np.cumsum(f_sun) / fs
    theta_c = theta_s * ZS / (ZS + ZR)
    f_mesh = ZR * f_sun * ZS / (ZS + ZR)
    load = (torque_nm / 50.0) ** 0.8
    out: dict[str, np.ndarray] = {}
    for name, angle_deg in SENSORS:
        alpha = np.deg2rad(angle_deg)
        # Planet-pass window: a Gaussian bump (width 25 deg) as each planet passes the sensor.
        window = np.full(n, 0.6)
        for k in range(N_PLANETS):
            d = np.angle(np.exp(1j * (theta_c + 2 * np.pi * k / N_PLANETS - alpha)))
            window += 0.8 * np.exp(-0.5 * (d / np.deg2rad(25.0)) ** 2)
        acc = np.zeros(n)
        for h, amp, phase in HARMONICS:
            acc += 0.8 * load * amp * housing_gain(h * f_mesh) * np.sin(
                h * ZR * theta_c + phase + alpha)
        acc *= window
        acc += 0.15 * np.sin(theta_s + alpha)  # sun unbalance, order 1
        acc += 0.05 * rng.standard_normal(n)
        out[name] = acc
    pulse = (np.mod(theta_s, 2 * np.pi) < 2 * np.pi * 0.1).astype(np.float64)
    out["tacho"] = 5.0 * pulse + 0.02 * rng.standard_normal(n)
    out["rpm"] = 60.0 * f_sun
    return out


def adc16(volts: np.ndarray) -> np.ndarray:
    """Codes of a +/-10 V 16-bit converter (saturating)."""
    return np.clip(np.round(volts / ADC_FULL_SCALE_V * 32768.0), -32768, 32767).astype(np.int16)


def raw_recording(sig: dict[str, np.ndarray], fs: float, run: str):
    """ADC codes as a gearwhine RawRecording: channels ai0, ai1 (accelerometers), ai2 (tacho)."""
    from gearwhine.io._raw import RawChannel, RawRecording

    scale = ADC_FULL_SCALE_V / 32768.0
    volts = [sig[name] * SENSITIVITY_V for name, _ in SENSORS] + [sig["tacho"]]
    chans = tuple(
        RawChannel(name=f"ai{k}", raw=adc16(v), unit="V", quantity="voltage", scale=scale,
                   full_scale=(-32768.0, 32767.0))
        for k, v in enumerate(volts)
    )
    return RawRecording(sample_rate_hz=fs, channels=chans,
                        metadata={"synthetic": True, "generator": "make_recordings.py",
                                  "run": run})


def write_all(out: Path) -> dict[str, dict[str, float]]:
    """Write every run's file into ``out``; returns a summary per file."""
    out.mkdir(parents=True, exist_ok=True)
    summary = {}
    for name, fname, fs, dur, rpm0, rpm1, torque, seed in RUNS:
        sig = synthesize(fs, dur, rpm0, rpm1, torque, seed)
        path = out / fname
        if fname.endswith(".wav"):
            from gearwhine.io.wav import write_wav

            codes = raw_recording(sig, fs, name)
            # Write the ADC codes as a 16-bit PCM WAV; the sidecar gives the 10 V full scale.
            from gearwhine.io._raw import RawChannel, RawRecording

            pcm = RawRecording(sample_rate_hz=fs, channels=tuple(
                RawChannel(name=c.name, raw=c.raw.astype(np.float64) / 32768.0)
                for c in codes.channels))
            write_wav(path, pcm, bits=16, sidecar=False, normalise=False)
            _write_wav_sidecar(path)
        elif fname.endswith(".h5"):
            from gearwhine.io.hdf5 import write_recording_hdf5

            write_recording_hdf5(path, raw_recording(sig, fs, name))
        elif fname.endswith(".mcap"):
            from gearwhine.io.mcap import write_mcap

            step = int(fs // 10)  # the optional JSON rpm topic, at 10 Hz
            t = np.arange(0, len(sig["rpm"]), step) / fs
            write_mcap(path, raw_recording(sig, fs, name),
                       rpm=(t, sig["rpm"][::step]))
        elif fname.endswith(".csv"):
            import pandas as pd

            df = pd.DataFrame({
                "time_s": np.arange(len(sig["tacho"])) / fs,
                "acc_000deg [m/s^2]": sig["acc_000deg"],
                "acc_090deg [m/s^2]": sig["acc_090deg"],
                "tacho [V]": sig["tacho"],
            })
            df.to_csv(path, index=False, float_format="%.6g", lineterminator="\n")
        elif fname.endswith(".tdms"):
            from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

            codes = raw_recording(sig, fs, name)
            with TdmsWriter(path) as w:
                objs = [RootObject(properties={"synthetic": "true"}),
                        GroupObject("bench", properties={})]
                for c in codes.channels:
                    # Volts as float32 (a common DAQ setting), with the waveform increment.
                    objs.append(ChannelObject("bench", c.name, c.physical().astype(np.float32),
                                              properties={"wf_increment": 1.0 / fs,
                                                          "unit_string": "V"}))
                w.write_segment(objs)
        elif fname.endswith(".mf4"):
            from asammdf import MDF, Signal

            codes = raw_recording(sig, fs, name)
            t = np.arange(codes.n_samples) / fs
            mdf = MDF(version="4.10")
            mdf.header.start_time = datetime(2026, 12, 1, 9, 0, tzinfo=UTC)
            # Volts as float32; the MDF master channel carries the time stamps.
            mdf.append([Signal(c.physical().astype(np.float32), t, name=c.name, unit="V")
                        for c in codes.channels], comment="synthetic example run")
            mdf.save(path, overwrite=True)
            mdf.close()
        summary[fname] = {
            "bytes": path.stat().st_size,
            "acc_rms_m_s2": round(float(np.sqrt(np.mean(sig["acc_000deg"] ** 2))), 4),
            "acc_peak_m_s2": round(float(np.max(np.abs(sig["acc_000deg"]))), 4),
        }
    return summary


def _write_wav_sidecar(path: Path) -> None:
    lines = [
        "# SYNTHETIC recording (make_recordings.py): WAV sidecar naming the DAQ channels.",
        "full_scale = 10.0  # V at normalised full scale (+/-10 V, 16-bit ADC)",
        'raw_unit = "V"',
        "start_time = 2026-12-01T09:00:00",
        "",
        "[metadata]",
        "synthetic = true",
        'generator = "make_recordings.py"',
    ]
    path.with_name(path.name + ".toml").write_text("\n".join(lines) + "\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Regenerate the example-synthetic recordings.")
    ap.add_argument("--out", default=str(HERE / "recordings"), help="output folder")
    args = ap.parse_args(argv)
    summary = write_all(Path(args.out))
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
