"""Sharding on JAX's own machinery: `simulate_batch`, the swarm's objective
(`IdentificationProblem.batch_loss`) and the degradation sweep spread their batch over the
devices of a `jax.sharding.Mesh` (`jax.shard_map`), and give the records of one device;
NUTS chains run one per device (NumPyro's `chain_method="parallel"`) and sample the
posterior the vectorised chains sample.

Several CPU devices exist only if XLA is told so before JAX starts, so each check runs in
a fresh Python process: four devices forced by `XLA_FLAGS`, and two processes joined by
`jax.distributed.initialize` (coordinator on 127.0.0.1), as on a cluster.
"""

import json
import os
import socket
import subprocess
import sys
import textwrap

import numpy as np


MEMBERS = """
import jax, jax.numpy as jnp, numpy as np
jax.config.update("jax_enable_x64", True)
import jaxbearing as jb

g = jb.get_bearing("cwru-6205-de")
widths = jnp.linspace(0.03, 0.06, {n})


def member(w):
    return (jb.BearingModel.default(g, faults=(jb.OuterRaceFault(w, 5e-6),)),
            jb.OperatingConditions.constant(29.95, 1000.0))


model, operating = jax.vmap(member)(widths)
keys = jax.random.split(jax.random.key(3), {n})
noise = jnp.linspace(0.0, 1.0, {n})


def run(mesh, dtype="float64"):
    return jb.simulate_batch(model, operating, duration=0.002, fs=48000.0, key=keys,
                             noise_std=noise, mesh=mesh,
                             config=jb.SimulationConfig(dtype=dtype)).acceleration
"""

FOUR_DEVICES = """
import json, os
os.environ["XLA_FLAGS"] = "--xla_force_host_platform_device_count=4"
{members}
import equinox as eqx
assert jax.device_count() == 4
mesh = jax.make_mesh((4,), ("batch",))
out = {{}}
# 6 members over 4 devices: padded to 8, the padding dropped
one, four = run(None), run(mesh)
out["simulate_batch"] = [float(jnp.max(jnp.abs(four - one))), float(jnp.max(jnp.abs(one))),
                         list(four.shape)]
one, four = run(None, "float32"), run(mesh, "float32")
out["simulate_batch_float32"] = [float(jnp.max(jnp.abs(four - one))),
                                 float(jnp.max(jnp.abs(one)))]
model0 = jb.BearingModel.default(g)
op0 = jb.OperatingConditions.constant(29.95, 1000.0)
lengths = np.linspace(0.2e-3, 1.0e-3, 5)


def sweep(mesh):
    return jb.simulate_degradation(model0, op0, lengths, 5e-6, duration=0.002, fs=48000.0,
                                   key=jax.random.key(1), keep_signals=True, mesh=mesh)


d1, d4 = sweep(None), sweep(mesh)
out["degradation"] = [float(np.max(np.abs(d4.acceleration - d1.acceleration))),
                      float(np.max(np.abs(d1.acceleration))), bool(np.all(d4.ok))]
measured = np.random.default_rng(0).normal(size=600)
faulty = jb.BearingModel.default(g, faults=(jb.OuterRaceFault(0.04, 5e-6),))


def problem(mesh):
    return jb.make_problem(faulty, op0, measured, 12000.0, band=(2000.0, 5000.0),
                           target_hz=107.0, key=jax.random.key(0), duration=0.02,
                           mesh=mesh)


p1 = problem(None)
lo, hi = jnp.asarray(p1.lower), jnp.asarray(p1.upper)
xs = jnp.stack([lo + f * (hi - lo) for f in (0.1, 0.3, 0.5, 0.7, 0.9)])  # 5 particles
l1 = eqx.filter_jit(p1.batch_loss)(xs)
l4 = eqx.filter_jit(problem(mesh).batch_loss)(xs)
out["batch_loss"] = [float(jnp.max(jnp.abs(l4 - l1))), float(jnp.max(jnp.abs(l1)))]
# NUTS chains: NumPyro's "parallel" puts one chain on each device
import warnings
cycles = np.linspace(0.0, 1000.0, 12)
crack = np.asarray(jb.paris_crack(cycles, 3.8, 1.5e-10, 75.0, 0.01)) * (
    1 + 0.01 * np.random.default_rng(1).normal(size=12))
out["nuts"] = {{}}
for method in ("vectorized", "parallel"):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        post = jb.run_nuts(cycles, crack, 75.0, key=jax.random.key(2), num_warmup=200,
                           num_samples=200, num_chains=4, chain_method=method)
    out["nuts"][method] = {{
        "m": [post.summary["m"]["mean"], post.summary["m"]["std"],
              post.summary["m"]["n_eff"]],
        "draws": int(post.samples["m"].shape[0]),
        "warnings": [str(w.message) for w in caught]}}
print("RESULT " + json.dumps(out))
"""

TWO_PROCESSES = """
import sys
import jax
pid, port, path = int(sys.argv[1]), sys.argv[2], sys.argv[3]
jax.config.update("jax_cpu_collectives_implementation", "gloo")
jax.distributed.initialize(coordinator_address="127.0.0.1:" + port, num_processes=2,
                           process_id=pid)  # before anything starts JAX's backend
{members}
assert jax.device_count() == 2 and jax.local_device_count() == 1
mesh = jax.make_mesh((2,), ("batch",))
x = run(mesh)  # 3 members over 2 processes: padded, and gathered before the cut
if pid == 0:
    np.save(path, np.asarray(x))
"""


def _python(code, *args, timeout=900):
    env = dict(os.environ)
    env.pop("XLA_FLAGS", None)
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_four_devices_give_the_records_of_one():
    proc = _python(FOUR_DEVICES.format(members=MEMBERS.format(n=6)))
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT ")][-1]
    out = json.loads(line[len("RESULT "):])
    diff, scale, shape = out["simulate_batch"]
    assert shape == [6, 96] and scale > 0
    assert diff <= 1e-12 * scale  # each device runs the same program on its members
    diff, scale = out["simulate_batch_float32"]  # float32's rounding, the same program
    assert scale > 0 and diff <= 1e-4 * scale
    diff, scale, ok = out["degradation"]
    assert ok and scale > 0 and diff <= 1e-12 * scale
    diff, scale = out["batch_loss"]
    assert scale > 0 and diff <= 1e-12 * scale
    # Four chains, one per device (NumPyro warns when it has too few devices and runs
    # them one after another). Their draws are not those of the vectorised chains to
    # rounding (vmapped and per-device arithmetic round differently, and NUTS amplifies
    # it), so the posteriors are compared: the means of m within 0.25 posterior standard
    # deviations (measured 0.04; the standard error of each mean is about 0.07).
    vec, par = out["nuts"]["vectorized"], out["nuts"]["parallel"]
    assert not any("devices" in w for w in par["warnings"]), par["warnings"]
    assert vec["draws"] == par["draws"] == 800
    assert min(vec["m"][2], par["m"][2]) > 100  # effective draws
    assert abs(vec["m"][0] - par["m"][0]) < 0.25 * vec["m"][1]


def test_two_processes_joined_by_jax_distributed(tmp_path):
    with socket.socket() as s:  # a free port for the coordinator
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code = TWO_PROCESSES.format(members=MEMBERS.format(n=3))
    path = tmp_path / "two.npy"
    env = dict(os.environ)
    env.pop("XLA_FLAGS", None)
    procs = [subprocess.Popen([sys.executable, "-c", code, str(i), str(port), str(path)],
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for i in (1, 0)]
    errs = [p.communicate(timeout=900)[1] for p in procs]
    assert all(p.returncode == 0 for p in procs), "\n".join(e[-2000:] for e in errs)
    namespace = {}
    exec(textwrap.dedent(MEMBERS.format(n=3)), namespace)  # the same members, one process
    one = np.asarray(namespace["run"](None))
    two = np.load(path)
    assert two.shape == one.shape == (3, 96)
    assert np.max(np.abs(two - one)) <= 1e-12 * np.max(np.abs(one))
