r"""Tsit5 with its stages written out: the step `simulate` takes by default.

diffrax's Runge-Kutta solvers run the stages of a step in a checkpointed while loop, which
serves every tableau (implicit stages, FSAL restarts, reverse-mode differentiation of
"triangular" stage dependencies). On XLA:CPU that loop is the floor of a batched
simulation of this model: with the balls' contact forces removed from the vector field
entirely, `vmap(simulate)` ran no faster (issue 15). `UnrolledTsit5` is the same method,
the same tableau (taken from diffrax, not retyped), the same FSAL, error estimate, dense
output and solver state, with the six new stages of a step as straight-line code that XLA
compiles into one loop body. It is a drop-in `diffrax.Tsit5` (fixed or adaptive steps,
jumps; where diffrax turns FSAL off, it defers to diffrax's own step):
`tests/dynamics/test_solver.py` checks that its steps, its dense output and its reverse-
and forward-mode derivatives equal diffrax's to rounding.
"""

import diffrax
import equinox.internal as eqxi
import jax
import jax.numpy as jnp
import jax.tree_util as jtu
from diffrax._solver.tsit5 import _tsit5_tableau as _TABLEAU


def _combine(y0, ks, weights):
    """y0 + sum_i w_i k_i over the pytree (zero weights skipped; the increments summed
    before y0 is added, as diffrax does)."""
    terms = [(w, k) for w, k in zip(weights, ks, strict=False) if w != 0.0]
    if not terms:
        return y0

    def one(y, *k):
        increment = terms[0][0] * k[0]
        for (w, _), ki in zip(terms[1:], k[1:], strict=True):
            increment = increment + w * ki
        return y + increment

    return jtu.tree_map(one, y0, *[k for _, k in terms])


class UnrolledTsit5(diffrax.Tsit5):
    """`diffrax.Tsit5` with the stages of each step unrolled (module docstring)."""

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        vf_expensive, fsal = self._common(terms, t0, t1, y0, args)
        if vf_expensive or not fsal or solver_state is None:
            # diffrax switches FSAL off (e.g. a backsolve adjoint over a vector control):
            # its own stage loop handles that case
            return super().step(terms, t0, t1, y0, args, solver_state, made_jump)
        tab = _TABLEAU
        first_step, f0 = solver_state
        dt = terms.contr(t0, t1)
        # FSAL: f(t0, y0) is the last stage of the previous step, except on the first
        # step or after a jump. The predicate is unbatched (any member), as in diffrax.
        fresh = eqxi.unvmap_any(first_step | made_jump)
        f0 = jax.lax.cond(fresh, lambda: terms.vf(t0, y0, args), lambda: f0)
        ks = [terms.prod(f0, dt)]
        f = f0
        for c, a in zip(tab.c, tab.a_lower, strict=True):
            y = _combine(y0, ks, [float(x) for x in a])
            tc = t1 if float(c) == 1.0 else t0 + float(c) * (t1 - t0)  # exactly t1, as diffrax
            f = terms.vf(tc, y, args)
            ks.append(terms.prod(f, dt))
        # Tsit5's last stage sits at (t1, y1) (its row of a is b_sol): y1 is that stage's
        # state and f its value, the next step's first stage.
        y1 = y
        y_error = _combine(jtu.tree_map(jnp.zeros_like, y0), ks,
                           [float(b) for b in tab.b_error])
        dense_info = dict(y0=y0, y1=y1, k=jtu.tree_map(lambda *k: jnp.stack(k), *ks))
        return y1, y_error, dense_info, (jnp.array(False), f), diffrax.RESULTS.successful
