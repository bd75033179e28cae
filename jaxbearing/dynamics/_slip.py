r"""Random ball slip, drawn from an explicit PRNG key.

Real balls slip 1-2 % against the cage (Sawalhi & Randall 2008); that is what smears the
envelope-spectrum lines of a real bearing. Here ball $j$ gets an angular offset that is
linear between knots one ball spacing ($2\pi/n$ of cage angle) apart, with standard
normal knot values $\xi_{jk}$ scaled by `slip` $\times 2\pi/n$. The ball's speed then
differs from the cage's by a random fraction of order `slip`, the interval between two
impacts varies by about that fraction, and the mean speed, hence the line centres, stay
exact. The table is periodic with `KNOTS` knots per ball (4096 ball spacings, more than 450
cage turns), so its shape does not depend on duration or speed and one compilation serves
every operating condition.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from .._custom_types import Key


KNOTS = 4096


class SlipTable(eqx.Module):
    """Unit random knot values `xi` of shape `(n_balls, KNOTS)` (`(n_balls, KNOTS,
    batch)` in the batch-last layout of `simulate_batch`)."""

    xi: Float[Array, "n knots"]

    @classmethod
    def draw(cls, n_balls: int, *, key: Key) -> "SlipTable":
        """Unit normal knots drawn from `key`, held in float64.

        They are drawn in float32 from threefry's original counter layout and widened: on
        XLA:CPU that is 5x cheaper than float64 normals from the partitionable layout
        (JAX's default), 10 against 35-57 ms for 64 members, where a 0.01 s float32 run
        of them takes 0.3-0.4 s (`benchmarks/breakdown.py`). A knot only scales a 1-2 % slip, so
        the grid JAX's float32 normals lie on (1.5e-7 near 0, 1.5e-5 at 3 sd, 2.5e-3
        at 4.5 sd) changes nothing it drives. The values depend on the key alone, not
        on the layout chosen for the rest of the program (`tests/dynamics/
        test_slip.py`). (Records drawn from a key changed with this on 2026-12-24.)
        """
        with jax.threefry_partitionable(False):
            xi = jax.random.normal(key, (n_balls, KNOTS), dtype=jnp.float32)
        return cls(xi.astype(jax.dtypes.canonicalize_dtype(jnp.float64)))

    @classmethod
    def zeros(cls, n_balls: int) -> "SlipTable":
        return cls(jnp.zeros((n_balls, KNOTS)))

    def offsets(self, cage_angle: Float[Array, ""], slip) -> Float[Array, " n"]:
        """Angular offset (rad) of every ball at this cage angle."""
        n = self.xi.shape[0]
        u = cage_angle * n / (2.0 * jnp.pi)
        k0 = jnp.floor(u)
        frac = (u - k0).astype(self.xi.dtype)  # float32 tables: a float64 cage angle cast
        k0 = jnp.mod(k0.astype(jnp.int32), KNOTS)
        k1 = jnp.mod(k0 + 1, KNOTS)
        if self.xi.ndim > 2:  # a batch-last batch (`simulate_batch`): each column its knot
            def at(k):
                return jnp.take_along_axis(self.xi, k[None, None], axis=1)[:, 0]
        else:
            def at(k):
                return self.xi[:, k]
        unit = at(k0) * (1.0 - frac) + at(k1) * frac
        return slip * (2.0 * jnp.pi / n) * unit
