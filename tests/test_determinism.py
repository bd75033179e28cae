"""Determinism: the same key gives bitwise the same output on the CPU, in this process and
in a fresh one; a batch member equals its single run (tolerances in each test)."""

import hashlib
import os
import subprocess
import sys

import jax
import numpy as np
from helpers import CWRU

import jaxbearing as jb


SNIPPET = """
import hashlib, jax
jax.config.update("jax_enable_x64", True)
import numpy as np, jaxbearing as jb
model = jb.BearingModel.default(jb.get_bearing("cwru-6205-de"),
                                (jb.InnerRaceFault(width=0.03, depth=5e-6),))
sig = jb.simulate(model, jb.OperatingConditions.from_rpm(1797.0), duration=0.01,
                  fs=48000.0, key=jax.random.key(7), noise_std=0.5)
print(hashlib.sha256(np.asarray(sig.acceleration).tobytes()).hexdigest())
"""


def _digest(x) -> str:
    return hashlib.sha256(np.asarray(x).tobytes()).hexdigest()


def test_simulate_is_bitwise_reproducible_across_processes():
    model = jb.BearingModel.default(CWRU, (jb.InnerRaceFault(width=0.03, depth=5e-6),))
    sig = jb.simulate(model, jb.OperatingConditions.from_rpm(1797.0), duration=0.01,
                      fs=48_000.0, key=jax.random.key(7), noise_std=0.5)
    here = _digest(sig.acceleration)
    again = _digest(jb.simulate(model, jb.OperatingConditions.from_rpm(1797.0),
                                duration=0.01, fs=48_000.0, key=jax.random.key(7),
                                noise_std=0.5).acceleration)
    env = os.environ | {"JAX_PLATFORMS": "cpu"}
    fresh = subprocess.run([sys.executable, "-c", SNIPPET], capture_output=True, text=True,
                           check=True, timeout=300, env=env).stdout.strip()
    assert here == again == fresh
    other = jb.simulate(model, jb.OperatingConditions.from_rpm(1797.0), duration=0.01,
                        fs=48_000.0, key=jax.random.key(8), noise_std=0.5)
    assert _digest(other.acceleration) != here  # the key matters


def test_rul_samples_same_key_bitwise_and_key_matters():
    rng = np.random.default_rng(0)
    post = {"m": 3.8 + 0.05 * rng.normal(size=200), "log_c": np.full(200, -22.33),
            "s": np.full(200, 0.02), "a0": np.full(200, 0.01)}
    a = jb.rul_samples(post, 1500.0, 0.05, 75.0, key=jax.random.key(3))
    b = jb.rul_samples(post, 1500.0, 0.05, 75.0, key=jax.random.key(3))
    c = jb.rul_samples(post, 1500.0, 0.05, 75.0, key=jax.random.key(4))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_rul_samples_chunking_does_not_change_the_answer(monkeypatch):
    # Samples run in chunks (bounded memory); each sample's path depends only on its own
    # key, so one sample per chunk gives bitwise the answer of one chunk for all.
    import jaxbearing.prognosis._rul as rul_module

    rng = np.random.default_rng(1)
    post = {"m": 3.8 + 0.05 * rng.normal(size=7), "log_c": np.full(7, -22.33),
            "s": np.full(7, 0.02), "a0": np.full(7, 0.01)}
    whole = jb.rul_samples(post, 1500.0, 0.05, 75.0, key=jax.random.key(5))
    monkeypatch.setattr(rul_module, "CHUNK_POINTS", 1)
    one_by_one = jb.rul_samples(post, 1500.0, 0.05, 75.0, key=jax.random.key(5))
    assert np.all(np.isfinite(whole)) and np.array_equal(whole, one_by_one)


def test_diagnose_batch_member_equals_single_diagnosis():
    rng = np.random.default_rng(2)
    xs = rng.normal(size=(3, 24_000))
    t = np.arange(24_000) / 12_000.0
    xs[1] += 3.0 * (np.sin(2 * np.pi * 107.4 * t) > 0.995) * np.sin(2 * np.pi * 3000 * t)
    batch = jb.diagnose_batch(xs, 12_000.0, 1797.0 / 60, CWRU)
    for x, b in zip(xs, batch):
        single = jb.diagnose(x, 12_000.0, 1797.0 / 60, CWRU)
        assert single.fault == b.fault and single.band_hz == b.band_hz
        for k in single.scores:  # dB; the batch is one vmapped program
            assert abs(single.scores[k] - b.scores[k]) <= 1e-9
