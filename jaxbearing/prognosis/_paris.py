r"""The Paris law of fatigue crack (damage) growth, closed form and integrated.

$$\frac{da}{dN} = C\,(\Delta K)^m, \qquad \Delta K = \Delta\sigma\sqrt{\pi a}.$$

For constant $\Delta\sigma$, with $p = 1 - m/2$ and $K = C(\Delta\sigma\sqrt\pi)^m$:
$a(N) = \left[a_0^{p} + p K N\right]^{1/p}$, which tends to $a_0 e^{K N}$ as $m \to 2$.
It is evaluated as $a_0 \exp(\mathrm{log1p}(p K N a_0^{-p}) / p)$, continuous through
$m = 2$. For $m > 2$ the crack becomes infinite in finite $N$ (the bracket reaches zero);
there $a = +\infty$. Under a varying load amplitude (a load profile) the law is
integrated with diffrax instead.

??? cite "Reference"
    P. Paris, F. Erdogan, "A critical analysis of crack propagation laws", J. Basic Eng.
    85 (1963) 528-533. D. An, N. H. Kim, J.-H. Choi, "Practical options for selecting
    data-driven or physics-based prognostics algorithms with reviews", RESS 133 (2015).
"""

import diffrax
import equinox as eqx
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jaxtyping import Array, ArrayLike, Float

from .._checks import check_finite, check_nonnegative, check_positive, is_concrete, show
from ..dynamics._operating import PiecewiseLinear


SMALLEST_SIZE = float(np.finfo(np.float64).tiny)  # 2.2e-308, in any unit


def _check(**values):
    """Concrete Paris inputs: m finite, C and dsigma > 0, a0 and the threshold at least
    float64's smallest normal number `SMALLEST_SIZE` (a subnormal such as 1.1e-308 is
    flushed to zero by XLA:CPU, and the crack came out 0), cycles >= 0 (traced values, as
    inside NUTS, are not checked)."""
    for name, value in values.items():
        if name == "m":
            check_finite(name, value)
        elif name == "cycles":
            check_nonnegative(name, value)
        else:
            check_positive(name, value)
        if name in ("a0", "threshold") and is_concrete(value) and np.any(
                np.asarray(value, dtype=float) < SMALLEST_SIZE):
            raise ValueError(f"{name} must be at least {SMALLEST_SIZE:.3g}, float64's "
                             "smallest normal number (XLA:CPU flushes smaller ones to "
                             f"zero), got {show(value)}")


def _rate_constant(m, c, dsigma):
    return c * (dsigma * jnp.sqrt(jnp.pi)) ** m


def paris_crack(cycles, m, c, dsigma, a0) -> Float[Array, "..."]:
    """Crack size $a(N)$ (m) after `cycles` under constant load amplitude `dsigma` (MPa),
    from `a0` (m); exact, including $m = 2$; `inf` past the finite-time blow-up."""
    _check(cycles=cycles, m=m, c=c, dsigma=dsigma, a0=a0)
    p = 1.0 - m / 2.0
    z = _rate_constant(m, c, dsigma) * cycles * a0 ** (-p)  # > 0
    ok = p * z > -1.0
    return jnp.where(ok, a0 * jnp.exp(log_growth(p, z, ok)), jnp.inf)


def log_growth(p, z, valid):
    r"""$\ln(a/a_0) = \mathrm{log1p}(p z)/p$ of the closed form, $z = K N a_0^{-p}$; where
    not `valid` (past the blow-up) it is evaluated at $p z = 0$, so that the branch a
    caller does not take stays finite. Near m = 2 the series z - p z^2/2: its value is z
    to 1e-8, and its first-order term keeps the derivative in m exact there."""
    safe_pz = jnp.where(valid, p * z, 0.0)
    small = jnp.abs(p) < 1e-8
    safe_p = jnp.where(small, 1.0, p)
    return jnp.where(small, z - 0.5 * p * z**2, jnp.log1p(safe_pz) / safe_p)


def paris_cycles_to(threshold, m, c, dsigma, a0) -> Float[Array, "..."]:
    """Cycles for the crack to grow from `a0` to `threshold` (exact; `inf` if never;
    negative when `threshold` is below `a0`: the crack passed it that long ago)."""
    _check(threshold=threshold, m=m, c=c, dsigma=dsigma, a0=a0)
    p = 1.0 - m / 2.0
    k = _rate_constant(m, c, dsigma)
    small = jnp.abs(p) < 1e-8
    safe_p = jnp.where(small, 1.0, p)
    ratio = threshold / a0
    general = a0**p * jnp.expm1(safe_p * jnp.log(ratio)) / (safe_p * k)
    log_ratio = jnp.log(ratio)
    series = a0**p * (log_ratio + 0.5 * p * log_ratio**2) / k  # first order in p
    return jnp.where(small, series, general)


class _ParisField(eqx.Module):
    m: Array
    c: Array
    load: PiecewiseLinear

    def __call__(self, n, a, args):
        a_pos = jnp.maximum(a, 0.0)
        return self.c * (self.load(n) * jnp.sqrt(jnp.pi * a_pos)) ** self.m


@eqx.filter_jit
def paris_integrate(cycles: Float[ArrayLike, " k"], m, c, load: PiecewiseLinear, a0,
                    rtol: float = 1e-10, atol: float = 1e-14):
    """$a(N)$ at `cycles` under a load amplitude `load(N)` (MPa, a `PiecewiseLinear` in
    cycles), integrated with diffrax (Tsit5, adaptive). Equals `paris_crack` for a
    constant load. Returns `(a, result)`."""
    cycles = jnp.asarray(cycles, dtype=float)
    term = diffrax.ODETerm(_ParisField(jnp.asarray(m, float), jnp.asarray(c, float), load))
    sol = diffrax.diffeqsolve(
        term, diffrax.Tsit5(), t0=0.0, t1=cycles[-1], dt0=None, y0=jnp.asarray(a0, float),
        saveat=diffrax.SaveAt(ts=cycles),
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol),
        max_steps=100_000, throw=False)
    return sol.ys, sol.result


def fit_paris(cycles, crack, dsigma, *, a0=None, m0=4.0, log_c0=-23.0, observe=None):
    """Non-linear least squares (optimistix Levenberg-Marquardt) of the closed form to
    measurements, on log crack size. Fits `m`, `log C` and, when `a0` is None, `a0`.
    With `observe` (damage size -> measured indicator, e.g. a `PhysicsLinkedIndicator`),
    the measurements are indicator values and the residual is on log `observe(a)`.

    **Returns:** `{"m", "log_c", "a0", "result"}`.
    """
    cycles = jnp.asarray(cycles, float)
    crack = jnp.asarray(crack, float)
    fixed = a0 is not None
    if observe is not None and not fixed:
        raise ValueError("fit_paris with observe needs a fixed a0 (the measurement is "
                         "not the damage size)")
    y0 = jnp.array([m0, log_c0] if fixed else [m0, log_c0, jnp.log(crack[0])])

    def residuals(y, _):
        a_init = a0 if fixed else jnp.exp(y[2])
        pred = paris_crack(cycles, y[0], jnp.exp(y[1]), dsigma, a_init)
        pred = jnp.where(jnp.isfinite(pred), pred, 1e3)
        if observe is not None:
            pred = observe(pred)
        return jnp.log(pred) - jnp.log(crack)

    sol = optx.least_squares(residuals, optx.LevenbergMarquardt(rtol=1e-10, atol=1e-12), y0,
                             max_steps=500, throw=False)
    y = sol.value
    return {"m": float(y[0]), "log_c": float(y[1]),
            "a0": float(a0) if fixed else float(jnp.exp(y[2])), "result": sol.result}


