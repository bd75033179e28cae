"""The 5-DOF model written the way a NumPy user would, for the benchmark peers.

Same physics as `jaxbearing.BearingModel` at constant speed and load with one outer-race
spall: smoothed contact and edges, slip table, effective depth, the shaft support about its
loaded static position. It is a transcription (it takes the constants from jaxbearing), for
speed comparisons: `tests/dynamics/test_reference_model.py` checks that this vector field
equals the JAX one, so the peers integrate the same model. The independent check of the
physics is `tests/independent_model.py`, which shares no code with jaxbearing.
The RHS body is plain Python on NumPy scalars/arrays, so Numba compiles the same source.
"""

import math

import numpy as np


def pack(model, speed_hz: float, load_n: float, xi: np.ndarray) -> np.ndarray:
    """All constants of the vector field in one float64 vector (numba-friendly); `xi` a
    `SlipTable`'s knot values, `(n_balls, knots)`."""
    p = model.params
    g = model.geometry
    (fault,) = model.faults
    import jax

    import jaxbearing as jb
    from jaxbearing.dynamics._switches import CONTACT_LENGTH, EDGE_HALF_WIDTH, EDGE_LENGTH

    sharp = float(model.smoothing.sharpness)
    operating = jb.OperatingConditions.constant(speed_hz, load_n)
    slip = jb.SlipTable(jax.numpy.asarray(xi, dtype=float))
    q0, _ = jb.static_equilibrium(model, operating, 0.0, slip)
    race_radius = (float(g.pitch_diameter) + float(g.ball_diameter)) / 2
    head = [
        float(p.ms), float(p.mp), float(p.mr), float(p.ks), float(p.kp), float(p.kr),
        float(p.kb), float(p.cs), float(p.cp), float(p.cr), float(p.c), float(p.slip),
        float(g.n_balls), float(g.cage_order), float(model.phase), speed_hz, load_n,
        float(fault.position), float(fault.width), float(fault.effective_depth(g)),
        CONTACT_LENGTH / sharp, EDGE_HALF_WIDTH * EDGE_LENGTH / (sharp * race_radius),
        float(xi.shape[1]),
        float(q0[0]), float(q0[1]),  # the shaft support's rest position (xs0, ys0)
    ]
    return np.concatenate([np.asarray(head), np.asarray(xi, dtype=float).ravel()])


def static_state(k: np.ndarray) -> np.ndarray:
    """The 10-state static equilibrium for constants `k` from `pack`: the shaft at its
    support point, the pedestal and resonator at -W/kp, at rest."""
    yp = -k[16] / k[4]
    return np.array([k[23], k[24], 0.0, yp, yp, 0.0, 0.0, 0.0, 0.0, 0.0])


def _smooth_positive(x):
    """Smoothed max(x, 0) in units of the contact length (jaxbearing's C2 polynomial)."""
    if x > 1.0:
        return x
    xc = max(x, -1.0)
    return (xc + 1.0) ** 3 * (3.0 - xc) / 16.0


def _smoothstep(x):
    x = min(max(x, -1.0), 1.0)
    return 0.5 + x * (0.9375 + x * x * (-0.625 + 0.1875 * x * x))

def rhs(t, y, k, out):
    """Write dy/dt into `out` (10,) for state `y` (10,) and constants `k` from `pack`."""
    ms, mp, mr, ks, kp, kr, kb, cs, cp, cr, c, slip = k[0:12]
    n = int(k[12])
    cage_order, phase, speed, load = k[13], k[14], k[15], k[16]
    position, width, depth, length, edge = k[17], k[18], k[19], k[20], k[21]
    knots = int(k[22])
    xs0, ys0 = k[23], k[24]
    xs, ys, xp, yp, yb = y[0], y[1], y[2], y[3], y[4]
    shaft = 2.0 * math.pi * speed * t
    cage = cage_order * shaft
    u = cage * n / (2.0 * math.pi)
    k0f = math.floor(u)
    frac = u - k0f
    k0 = int(k0f) % knots
    k1 = (k0 + 1) % knots
    fx = 0.0
    fy = 0.0
    for j in range(n):
        xi = k[25 + j * knots + k0] * (1.0 - frac) + k[25 + j * knots + k1] * frac
        phi = 2.0 * math.pi * j / n + cage + phase + slip * (2.0 * math.pi / n) * xi
        rel = phi - position
        rel = rel - 2.0 * math.pi * round(rel / (2.0 * math.pi))
        over = _smoothstep((rel + width / 2) / edge) * _smoothstep((width / 2 - rel) / edge)
        cphi = math.cos(phi)
        sphi = math.sin(phi)
        delta = (xs - xp) * cphi + (ys - yp) * sphi - c - over * depth
        dplus = length * _smooth_positive(delta / length)
        f = kb * dplus**1.5
        fx += f * cphi
        fy += f * sphi
    out[0] = y[5]
    out[1] = y[6]
    out[2] = y[7]
    out[3] = y[8]
    out[4] = y[9]
    out[5] = (-cs * y[5] - ks * (xs - xs0) - fx) / ms
    out[6] = (-load - cs * y[6] - ks * (ys - ys0) - fy) / ms
    out[7] = (-cp * y[7] - kp * xp + fx) / mp
    out[8] = (-(cp + cr) * y[8] - (kp + kr) * yp + kr * yb + cr * y[9] + fy) / mp
    out[9] = (-cr * (y[9] - y[8]) - kr * (yb - yp)) / mr


def rk_fixed(f, y0, k, dt, n_steps, a, b, c):
    """Explicit Runge-Kutta on a fixed grid with tableau (a, b, c); returns the resonator
    acceleration at every step, as `jaxbearing.simulate` records it."""
    s = b.shape[0]
    y = y0.copy()
    stages = np.zeros((s, 10))
    tmp = np.zeros(10)
    accel = np.zeros(n_steps + 1)
    mr, kr, cr = k[2], k[5], k[9]
    accel[0] = (-cr * (y[9] - y[8]) - kr * (y[4] - y[3])) / mr
    for step in range(n_steps):
        t = step * dt
        for i in range(s):
            for d in range(10):
                acc = y[d]
                for jj in range(i):
                    acc += dt * a[i, jj] * stages[jj, d]
                tmp[d] = acc
            f(t + c[i] * dt, tmp, k, stages[i])
        for d in range(10):
            acc = 0.0
            for i in range(s):
                acc += b[i] * stages[i, d]
            y[d] += dt * acc
        accel[step + 1] = (-cr * (y[9] - y[8]) - kr * (y[4] - y[3])) / mr
    return accel


def tsit5_tableau():
    """Tsit5's Butcher tableau, taken from diffrax so all implementations use the same one."""
    from diffrax._solver.tsit5 import _tsit5_tableau as tab

    s = len(tab.c) + 1
    a = np.zeros((s, s))
    for i, row in enumerate(tab.a_lower):
        a[i + 1, : len(row)] = row
    c = np.concatenate([[0.0], tab.c])
    b = np.asarray(tab.b_sol)
    # The 7th stage (b = 0) only feeds the error estimate: drop it, as diffrax's FSAL
    # does, so that every implementation spends 6 evaluations per step.
    keep = int(np.max(np.nonzero(b)[0])) + 1
    return a[:keep, :keep], b[:keep], c[:keep]


def _smoothstep_np(x):
    x = np.clip(x, -1.0, 1.0)
    return 0.5 + x * (0.9375 + x * x * (-0.625 + 0.1875 * x * x))


def rhs_numpy(t, y, k):
    """The same vector field vectorised over balls with NumPy: the SciPy user's version."""
    ms, mp, mr, ks, kp, kr, kb, cs, cp, cr, c, slip = k[0:12]
    n = int(k[12])
    cage_order, phase, speed, load = k[13], k[14], k[15], k[16]
    position, width, depth, length, edge = k[17], k[18], k[19], k[20], k[21]
    knots = int(k[22])
    xs0, ys0 = k[23], k[24]
    xi_table = k[25:].reshape(n, knots)
    xs, ys, xp, yp, yb = y[:5]
    cage = cage_order * 2.0 * np.pi * speed * t
    u = cage * n / (2.0 * np.pi)
    k0 = int(np.floor(u))
    frac = u - k0
    xi = xi_table[:, k0 % knots] * (1 - frac) + xi_table[:, (k0 + 1) % knots] * frac
    phi = 2 * np.pi * np.arange(n) / n + cage + phase + slip * (2 * np.pi / n) * xi
    rel = np.mod(phi - position + np.pi, 2 * np.pi) - np.pi
    over = _smoothstep_np((rel + width / 2) / edge) * _smoothstep_np((width / 2 - rel) / edge)
    cphi, sphi = np.cos(phi), np.sin(phi)
    delta = (xs - xp) * cphi + (ys - yp) * sphi - c - over * depth
    x = np.clip(delta / length, -1.0, 1.0)
    f = kb * np.where(delta >= length, delta, length * (x + 1) ** 3 * (3 - x) / 16) ** 1.5
    fx, fy = f @ cphi, f @ sphi
    v = y[5:]
    return np.array([
        v[0], v[1], v[2], v[3], v[4],
        (-cs * v[0] - ks * (xs - xs0) - fx) / ms,
        (-load - cs * v[1] - ks * (ys - ys0) - fy) / ms,
        (-cp * v[2] - kp * xp + fx) / mp,
        (-(cp + cr) * v[3] - (kp + kr) * yp + kr * yb + cr * v[4] + fy) / mp,
        (-cr * (v[4] - v[3]) - kr * (yb - yp)) / mr,
    ])
