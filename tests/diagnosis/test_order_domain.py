"""Diagnosis under variable speed: a run-up made by an independent impulse model (each
impact at a fixed shaft angle, ringing at a fixed resonance), an Ottawa-layout file with
its encoder, and a speed profile given as CSV."""

import json

import numpy as np
import pytest
import scipy.io
from helpers import CWRU

import jaxbearing as jb
from jaxbearing.cli import main


FS = 12_000.0


def run_up(kind, duration=2.0, fs=FS, f0=20.0, f1=40.0, seed=0, snr=4.0):
    """A 20 -> 40 Hz run-up with impacts every 2 pi / order of shaft (or ball) angle,
    each a 3 kHz decaying sine; inner race amplitude-modulated by the shaft angle, ball
    by the cage angle; white noise at 1/snr of the impacts' RMS."""
    n = int(duration * fs)
    t = np.arange(n) / fs
    speed = f0 + (f1 - f0) * t / duration
    angle = jb.angle_from_speed(t, speed)
    order = {"outer_race": float(CWRU.bpfo_order), "inner_race": float(CWRU.bpfi_order),
             "ball": 2 * float(CWRU.bsf_order)}[kind]
    # Impact times: where order * angle crosses multiples of 2 pi.
    count = np.floor(order * angle / (2 * np.pi))
    hits = np.nonzero(np.diff(count) > 0)[0] + 1
    x = np.zeros(n)
    ring = np.exp(-np.arange(200) / fs * 900) * np.sin(2 * np.pi * 3000 * np.arange(200) / fs)
    for k in hits:
        if kind == "inner_race":
            amp = 1 + 0.8 * np.cos(angle[k])
        elif kind == "ball":
            amp = 1 + 0.8 * np.cos(float(CWRU.cage_order) * angle[k])
        else:
            amp = 1.0
        end = min(n, k + ring.size)
        x[k:end] += amp * ring[: end - k]
    x += np.random.default_rng(seed).normal(size=n) * np.std(x) / snr
    return t, x, angle, speed


@pytest.mark.parametrize("kind", ["outer_race", "inner_race", "ball"])
def test_run_up_is_named_in_the_order_domain_and_not_in_the_time_domain(kind):
    t, x, angle, speed = run_up(kind)
    res = jb.diagnose_order_domain(x, FS, angle, CWRU)
    assert res.fault == kind
    ev = res.evidence[kind]
    assert ev["first_line_order"] == pytest.approx(ev["theoretical_order"], rel=2e-3)
    assert res.shaft_hz == pytest.approx(30.0, rel=1e-3)  # the mean speed
    # At the mean speed, the swept lines give no comb in the time domain.
    timed = jb.diagnose(x, FS, 30.0, CWRU)
    assert timed.p_values[kind] > 1e-3


def test_order_domain_noise_is_normal():
    t = np.arange(24_000) / FS
    angle = jb.angle_from_speed(t, 20 + 10 * t)
    x = np.random.default_rng(1).normal(size=t.size)
    assert jb.diagnose_order_domain(x, FS, angle, CWRU).fault == "normal"


def test_angular_resample_low_passes_before_it_resamples():
    # A 2 kHz tone at 20 kHz, shaft at 10 Hz, 64 samples per revolution (Nyquist order
    # 32 = 320 Hz): the tone lies far above and must not fold into the orders.
    fs = 20_000.0
    t = np.arange(40_000) / fs
    angle = 2 * np.pi * 10.0 * t
    x = np.sin(2 * np.pi * 2000.0 * t)
    _, clean = jb.angular_resample(x, angle, 64)
    _, folded = jb.angular_resample(x, angle, 64, antialias=False)
    assert np.mean(np.asarray(clean) ** 2) < 1e-6
    assert np.mean(np.asarray(folded) ** 2) > 0.01


def test_angle_from_tacho_is_nan_outside_the_pulses_and_resampling_drops_the_ends():
    fs = 10_000.0
    t = np.arange(20_000) / fs
    angle = 2 * np.pi * 25.0 * t + 1.0
    tacho = (np.mod(angle, 2 * np.pi) < np.pi).astype(float)
    est = jb.angle_from_tacho(t, tacho, 1)
    finite = np.isfinite(est)
    assert not finite[0] and not finite[-1] and finite[t.size // 2]
    edges = np.nonzero(finite)[0]
    inner = np.isfinite(est)
    offset = np.mean(est[inner] - angle[inner])
    assert np.max(np.abs(est[inner] - angle[inner] - offset)) < 1e-3
    grid, values = jb.angular_resample(np.sin(angle), est, 32)
    assert np.all(np.isfinite(np.asarray(values)))
    assert grid[0] == pytest.approx(est[edges[0]])


def test_ottawa_file_is_order_tracked_from_its_encoder(tmp_path, capsys):
    # The Ottawa layout: Channel_1 accelerometer, Channel_2 encoder (1024 pulses per
    # revolution) at 200 kHz. Made here from the run-up model at 200 kHz.
    fs = 200_000.0
    t, x, angle, _ = run_up("outer_race", duration=2.0, fs=fs)
    encoder = (np.mod(angle * 1024, 2 * np.pi) < np.pi).astype(float)
    path = tmp_path / "O-A-1.mat"
    scipy.io.savemat(path, {"Channel_1": x[:, None], "Channel_2": encoder[:, None]})
    assert main(["diagnose", str(path), "--bearing", "cwru-6205-de", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["domain"] == "order" and out["fault"] == "outer_race"
    assert out["rpm"] == pytest.approx(30.0 * 60, rel=2e-3)
    assert out["p_values"]["outer_race"] < out["alpha"] / 3


def test_npz_tacho_channel_drives_order_tracking(tmp_path, capsys):
    # A user's own run-up with a once-per-revolution tacho, as an .npz.
    t, x, angle, _ = run_up("outer_race", duration=2.0)
    tacho = (np.mod(angle, 2 * np.pi) < 0.3).astype(float)
    path = tmp_path / "runup_tacho.npz"
    np.savez(path, acceleration=x, fs=FS, tacho=tacho, pulses_per_rev=1)
    assert main(["diagnose", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["domain"] == "order" and out["fault"] == "outer_race"
    np.savez(path, acceleration=x, fs=FS, tacho=tacho[:-5])
    assert main(["diagnose", str(path)]) == 2
    assert "'tacho'" in capsys.readouterr().err


def test_speed_profile_csv_drives_order_tracking(tmp_path, capsys):
    t, x, _, speed = run_up("inner_race")
    npz = tmp_path / "runup.npz"
    np.savez(npz, acceleration=x, fs=FS)
    profile = tmp_path / "speed.csv"
    rows = ["t_s,rpm"] + [f"{ti:.6f},{si * 60:.6f}" for ti, si in zip(t[::600], speed[::600])]
    rows.append(f"{t[-1]:.6f},{speed[-1] * 60:.6f}")
    profile.write_text("\n".join(rows) + "\n")
    png = tmp_path / "runup.png"
    assert main(["diagnose", str(npz), "--speed-profile", str(profile), "--json",
                 "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fault"] == "inner_race" and out["domain"] == "order"
    assert png.stat().st_size > 10_000  # the order spectrum that was tested
    assert main(["diagnose", str(npz), "--speed-profile", str(profile)]) == 0
    assert "order-tracked" in capsys.readouterr().out
    # Bad profiles: one line each, exit 2.
    (tmp_path / "bad.csv").write_text("time,speed\n0,1\n")
    assert main(["diagnose", str(npz), "--speed-profile", str(tmp_path / "bad.csv")]) == 2
    assert "t_s,rpm" in capsys.readouterr().err
    (tmp_path / "short.csv").write_text("t_s,rpm\n0,1200\n0.5,1300\n")
    assert main(["diagnose", str(npz), "--speed-profile", str(tmp_path / "short.csv")]) == 2
    assert "covers" in capsys.readouterr().err
    assert main(["diagnose", str(npz), "--speed-profile", str(profile), "--rpm", "1800"]) == 2
    assert "not both" in capsys.readouterr().err


def test_order_domain_takes_every_method():
    _, x, angle, _ = run_up("outer_race", duration=1.0)
    settings = jb.DiagnosisSettings(methods=("kurtogram", "full_band", "med"))
    res = jb.diagnose_order_domain(x, FS, angle, CWRU, settings)
    assert res.fault == "outer_race" and res.method in settings.methods
    assert set(res.evidence["outer_race"]) >= {"method", "p_value", "first_line_order"}
