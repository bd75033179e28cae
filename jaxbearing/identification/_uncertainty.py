r"""What the data determine: Gauss-Newton (Fisher) information of a least-squares loss at
its optimum, standard errors, and the sloppy parameter combinations.

For a loss $L(u) = \sum_i r_i(u)^2$ in the search coordinates $u$ (log10 of the
parameters searched on a log scale, the parameters themselves otherwise) the Jacobian
$J = \partial r / \partial u$ comes from forward-mode differentiation through the
simulation (`diffrax.ForwardMode`: one tangent per parameter). $A = J^\top J$ is the
Gauss-Newton information; its eigenvectors with small eigenvalues are the *sloppy*
combinations the data hardly constrain, those with large ones the *stiff* ones.

The standard errors are those of the minimiser under the residuals' own scatter, a
sandwich estimate (White 1980; Newey & West 1987; the leverage correction HC3 of
MacKinnon & White 1985, HC2):

$$\operatorname{Cov}(\hat u) \approx A^{-1} S A^{-1}, \qquad
S = \sum_{|k| \le L} w_k \sum_i g_i g_{i+k}^\top, \quad
g_i = J_i^\top \frac{r_i}{\sqrt{1 - h_i}}, \quad w_k = 1 - \frac{|k|}{L + 1},$$

with $h_i = J_i A^{-1} J_i^\top$ the leverage of residual $i$. The correction matters
here: a few strong residuals (RMS, kurtosis, the envelope line) decide the level-type
parameters, and the fit nearly zeroes them ($h_i \to 1$), so their fitted values
understate their scatter (by $\sqrt{1 - h_i}$ when the residuals are homoscedastic);
without it a test with three such residuals of leverage 0.99 predicted 7-9 times too
small an error, with it within 10 % (`tests/identification/test_uncertainty.py`).

where the lag window runs over the first `n_series` residuals (neighbouring bins of a
Welch spectrum are correlated: its Hann window spreads each line over about three bins)
and the remaining residuals count as independent. The sandwich needs no assumption that
the residuals are white, or that the model is exact: what the model cannot reproduce
enters $S$ and widens the errors. Nothing here is specific to bearings; the
identification calls it with its residuals (`IdentificationProblem.residuals`).

The errors mean something only at an interior minimum: `at_bound` lists the parameters
within 0.1 % of the search box's edge (their error is that of a constrained estimate,
and the box, not the data, holds them), and `decrement` is the Gauss-Newton decrement
$g^\top A^{-1} g$ with $g = J^\top r$ over the parameters free to move (inside the box, or
at a bound with the descent pointing inward), the loss one
more Gauss-Newton step would save by the linear model (small against `loss` at a
minimum).

Why not a peer: optimistix's least-squares solvers return the point, not its
covariance; no bearing tool reports identifiability at all.
"""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np


SLOPPY_SE = math.log10(2.0)  # a direction is sloppy when its standard error exceeds this
UNIDENTIFIABLE_SE = 3.0  # beyond 3 decades (or 3 units) the summary says "unidentifiable"
EIGEN_FLOOR = 1e-12  # eigenvalues below this fraction of the largest count as zero


@dataclasses.dataclass(frozen=True)
class Uncertainty:
    """Identifiability at an optimum.

    - `names`, `log_scale`: the free parameters and whether their coordinate is log10.
    - `estimate`: the parameters (SI) at the optimum.
    - `loss`: the loss there; `residuals`: their number.
    - `information`: $J^\\top J$ in the search coordinates; `covariance`: the sandwich.
    - `standard_error`: per parameter, in its coordinate (decades for log10 ones).
    - `relative_standard_error`: per parameter, the standard error over the value
      ($\\ln 10$ times the decades for log10 coordinates).
    - `interval_95`: per parameter, estimate times/plus-minus 1.96 standard errors (SI).
    - `eigenvalues` (descending) and `eigenvectors` (columns) of `information`;
      `direction_standard_error`: the standard error along each eigenvector.
    - `sloppy`: the eigen-directions whose standard error exceeds `SLOPPY_SE` (0.3, a
      factor 2 in log10 coordinates), each written as a combination of the coordinates
      with its standard error (decades for log10 coordinates).
    - `derived`: per derived quantity, its value and standard error (delta method).
    - `at_bound`: `{name: "lower" | "upper"}` for parameters at the search box's edge.
    - `decrement`: the Gauss-Newton decrement (see the module's text).
    """

    names: tuple
    log_scale: tuple
    estimate: dict
    loss: float
    residuals: int
    information: np.ndarray
    covariance: np.ndarray
    standard_error: dict
    relative_standard_error: dict
    interval_95: dict
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    direction_standard_error: np.ndarray
    sloppy: list
    derived: dict
    at_bound: dict = dataclasses.field(default_factory=dict)
    decrement: float = 0.0

    def to_dict(self) -> dict:
        """Plain JSON-ready values (an infinite standard error becomes null)."""

        def num(v):
            v = float(v)
            return v if math.isfinite(v) else None

        return {
            "method": "Gauss-Newton information, sandwich covariance (Newey-West lag "
                      "window over the spectrum, HC2 leverage correction)",
            "coordinates": {n: ("log10" if lg else "linear")
                            for n, lg in zip(self.names, self.log_scale)},
            "loss": num(self.loss), "residuals": self.residuals,
            "standard_error": {n: num(v) for n, v in self.standard_error.items()},
            "relative_standard_error": {n: num(v) for n, v in
                                        self.relative_standard_error.items()},
            "interval_95": {n: [num(a), num(b)] for n, (a, b) in self.interval_95.items()},
            "eigenvalues": [num(v) for v in self.eigenvalues],
            # One row per direction, in the order of `eigenvalues`.
            "eigenvectors": [[num(v) for v in col] for col in self.eigenvectors.T],
            "direction_standard_error": [num(v) for v in self.direction_standard_error],
            "sloppy": self.sloppy,
            "derived": {k: {kk: num(vv) for kk, vv in d.items()}
                        for k, d in self.derived.items()},
            "at_bound": dict(self.at_bound), "decrement": num(self.decrement),
        }

    def summary(self) -> str:
        """A few lines for a terminal: each parameter with its standard error (a factor
        for log10 coordinates: x/ 1.10 means within 10 % either way, one standard error),
        the derived quantities, the sloppy combinations, the parameters at a bound and
        the Gauss-Newton decrement."""
        lines = []
        for i, n in enumerate(self.names):
            se = self.standard_error[n]
            if not se <= UNIDENTIFIABLE_SE:
                err = "unidentifiable"
            elif self.log_scale[i]:
                err = f"x/ {10.0 ** se:.3g}"
            else:
                err = f"+- {se:.3g}"
            lines.append(f"  {n:>6} = {self.estimate[n]:.4g}  ({err})")
        for k, d in self.derived.items():
            se = d["standard_error"]
            err = "unidentifiable" if not math.isfinite(se) else \
                f"+- {se:.3g}, {100 * d['relative_standard_error']:.1f} %"
            lines.append(f"  {k} = {d['value']:.4g}  ({err})")
        if self.sloppy:
            lines.append("  sloppy (hardly constrained; standard error in decades): "
                         + "; ".join(self.sloppy))
        if self.at_bound:
            lines.append("  at the search bounds (errors not meaningful): " + ", ".join(
                f"{n} ({side})" for n, side in self.at_bound.items()))
        lines.append(f"  loss {self.loss:.4g}; one more Gauss-Newton step would save "
                     f"{self.decrement:.3g} (small at a minimum)")
        return "\n".join(lines)


def _combination(vector, names, log_scale):
    order = np.argsort(-np.abs(vector))
    lead = vector[order[0]]
    terms = []
    for i in order:
        coef = vector[i] / lead
        if abs(coef) < 0.2:
            break
        coord = f"log10 {names[i]}" if log_scale[i] else names[i]
        terms.append(f"{'-' if coef < 0 else '+'} {abs(coef):.2f} {coord}")
    text = " ".join(terms)
    return text[2:] if text.startswith("+ ") else text


def _meat(jac, r, n_series, lag, a_inv):
    leverage = np.einsum("ij,jk,ik->i", jac, a_inv, jac)
    r = r / np.sqrt(1.0 - np.clip(leverage, 0.0, 1.0 - 1e-6))  # HC2
    g = jac * r[:, None]  # (m, p)
    s = g.T @ g
    head = g[:n_series]
    for k in range(1, lag + 1):
        w = 1.0 - k / (lag + 1.0)
        cross = head[:-k].T @ head[k:]
        s = s + w * (cross + cross.T)
    return s


def default_lag(n: int) -> int:
    """Newey & West's rule of thumb, $\\lfloor 4 (n / 100)^{2/9} \\rfloor$."""
    return int(math.floor(4.0 * (max(n, 1) / 100.0) ** (2.0 / 9.0)))


def gauss_newton_uncertainty(residual_fn, u, names, log_scale, *, to_x, n_series=None,
                             lag=None, derived=None, bounds=None,
                             linearised=None) -> Uncertainty:
    """Identifiability of the minimiser `u` of `sum(residual_fn(u)**2)`.

    **Arguments:**

    - `residual_fn`: `u -> residuals`, forward-mode differentiable.
    - `u`: the optimum in the search coordinates; `names`, `log_scale` per coordinate.
    - `to_x`: search coordinates -> parameters in SI (`10**u` where log-scale).
    - `n_series`: how many leading residuals form one correlated series (default: all);
      `lag`: its Newey-West lag (default `default_lag(n_series)`).
    - `derived`: `{name: fn(x) -> scalar}` of quantities whose standard errors are wanted
      (the delta method, with `jax.grad`).
    - `bounds`: `(lower, upper)` in the search coordinates, to flag `at_bound`.
    - `linearised`: `(residuals, jacobian)` at `u` if already computed (then
      `residual_fn` is not called; it may be None).
    """
    u = jnp.asarray(u, dtype=float)
    if linearised is None:
        r, jvp = jax.linearize(residual_fn, u)
        jac = jax.vmap(jvp, out_axes=1)(jnp.eye(u.shape[0], dtype=u.dtype))
    else:
        r, jac = linearised
    r, jac = np.asarray(r), np.asarray(jac)
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(jac))):
        raise ValueError("the residuals or their Jacobian are not finite at the optimum "
                         "(a failed simulation?): no uncertainty can be computed")
    m, p = jac.shape
    n_series = m if n_series is None else int(n_series)
    lag = default_lag(n_series) if lag is None else int(lag)
    info = jac.T @ jac
    lam, vec = np.linalg.eigh(info)
    lam, vec = lam[::-1], vec[:, ::-1]
    keep = lam > EIGEN_FLOOR * max(lam[0], np.finfo(float).tiny)
    inv_lam = np.where(keep, 1.0 / np.where(keep, lam, 1.0), 0.0)
    a_inv = (vec * inv_lam) @ vec.T
    cov = a_inv @ _meat(jac, r, n_series, lag, a_inv) @ a_inv
    at_bound = {}
    if bounds is not None:
        lo, hi = (np.asarray(b, dtype=float) for b in bounds)
        tol = 1e-3 * (hi - lo)
        u_np = np.asarray(u)
        for i, n in enumerate(names):
            if u_np[i] <= lo[i] + tol[i]:
                at_bound[n] = "lower"
            elif u_np[i] >= hi[i] - tol[i]:
                at_bound[n] = "upper"
    # The decrement over the parameters free to move: a parameter at a bound whose
    # descent direction points out of the box cannot, and says nothing about
    # convergence.
    grad = jac.T @ r
    inside = np.asarray([n not in at_bound or (at_bound[n] == "lower") == (grad[i] <= 0)
                         for i, n in enumerate(names)])
    g = grad[inside]
    decrement = float(g @ np.linalg.pinv(info[np.ix_(inside, inside)]) @ g) if g.size else 0.0
    var = np.clip(np.diag(cov), 0.0, None)
    # A coordinate that leans on a null direction has no finite standard error.
    null = ~keep
    leaning = np.any(np.abs(vec[:, null]) > 1e-6, axis=1) if null.any() else np.zeros(p, bool)
    se = np.where(leaning, np.inf, np.sqrt(var))
    x = np.asarray(to_x(u))
    names = tuple(names)
    log_scale = tuple(bool(v) for v in log_scale)
    rel, interval = {}, {}
    for i, n in enumerate(names):
        if log_scale[i]:
            rel[n] = math.log(10.0) * se[i]
            width = min(1.96 * se[i], 300.0)  # beyond 300 decades: 0 and inf
            interval[n] = ((0.0, math.inf) if width >= 300.0 else
                           (x[i] * 10.0 ** -width, x[i] * 10.0 ** width))
        else:
            rel[n] = se[i] / abs(x[i]) if x[i] != 0 else math.inf
            interval[n] = (x[i] - 1.96 * se[i], x[i] + 1.96 * se[i])
    dir_var = np.einsum("ij,ik,kj->j", vec, cov, vec)
    dir_se = np.where(keep, np.sqrt(np.clip(dir_var, 0.0, None)), np.inf)
    sloppy = [f"{_combination(vec[:, j], names, log_scale)} (+-{dir_se[j]:.2g})"
              if math.isfinite(dir_se[j]) else
              f"{_combination(vec[:, j], names, log_scale)} (unconstrained)"
              for j in range(p) if not dir_se[j] <= SLOPPY_SE]
    out_derived = {}
    for key, fn in (derived or {}).items():
        value, grad = jax.value_and_grad(lambda uu: fn(to_x(uu)))(u)
        grad = np.asarray(grad)
        if np.any(leaning & (np.abs(grad) > 0)):
            d_se = math.inf
        else:
            d_se = float(np.sqrt(max(grad @ cov @ grad, 0.0)))
        out_derived[key] = {"value": float(value), "standard_error": d_se,
                            "relative_standard_error": d_se / abs(float(value))
                            if float(value) != 0 else math.inf}
    return Uncertainty(names, log_scale, {n: float(x[i]) for i, n in enumerate(names)},
                       float(np.sum(r**2)), int(m), info, cov,
                       {n: float(se[i]) for i, n in enumerate(names)}, rel, interval,
                       lam, vec, dir_se, sloppy, out_derived, at_bound, decrement)
