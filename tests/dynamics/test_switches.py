"""The smoothed switches against the properties they are built to have."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxbearing.dynamics._switches import (
    CONTACT_LENGTH,
    EDGE_LENGTH,
    Smoothing,
    smoothstep,
    wrap_angle,
)


RADIUS = 0.026  # m, a race radius of the size of the CWRU 6205's


def test_smoothstep_is_a_c2_step():
    # exactly 0 and 1 outside (-1, 1), 1/2 at the centre, odd about it
    assert float(smoothstep(-1.0)) == 0.0 and float(smoothstep(-3.0)) == 0.0
    assert float(smoothstep(1.0)) == 1.0 and float(smoothstep(7.0)) == 1.0
    assert float(smoothstep(0.0)) == 0.5
    x = jnp.linspace(-1, 1, 201)
    np.testing.assert_allclose(smoothstep(x) + smoothstep(-x), 1.0, rtol=0, atol=1e-14)
    # monotone, and the first two derivatives vanish at the ends (C2 joins with the
    # constants): the quintic 6u^5 - 15u^4 + 10u^3 of u = (x + 1) / 2
    d1 = jax.vmap(jax.grad(smoothstep))
    d2 = jax.vmap(jax.grad(jax.grad(smoothstep)))
    assert np.all(np.asarray(d1(x)) >= 0)
    ends = jnp.array([-1 + 1e-9, 1 - 1e-9])
    np.testing.assert_allclose(d1(ends), 0.0, atol=1e-15)
    np.testing.assert_allclose(d2(ends), 0.0, atol=1e-7)
    u = (x + 1) / 2
    np.testing.assert_allclose(smoothstep(x), 6 * u**5 - 15 * u**4 + 10 * u**3, rtol=0,
                               atol=1e-14)


@pytest.mark.parametrize("sharpness", [1.0, 4.0])
def test_window_edges_have_the_sigmoids_slope_and_are_exact_outside(sharpness):
    s = Smoothing(sharpness)
    e = EDGE_LENGTH / (sharpness * RADIUS)  # the edge length as an angle
    h = 0.02  # half-width of the spall, rad: 1000 e at sharpness 1

    def window(r):
        return s.window(r, 2 * h, RADIUS)

    # the slope at the edge is that of sigma(x / e), 1 / (4 e) (the constant
    # EDGE_HALF_WIDTH = 3.75 was chosen for it); wrong by 2x if it were 7.5 or 1.875
    slope = float(jax.grad(window)(-h))
    assert slope == pytest.approx(1 / (4 * e), rel=1e-12)
    assert float(window(-h)) == pytest.approx(0.5, abs=1e-15)
    # exactly the hard step beyond +-3.75 e of the edges
    w = 3.75 * e
    for r in (0.0, h - 1.001 * w, -(h - 1.001 * w)):
        assert float(window(r)) == 1.0
    for r in (h + 1.001 * w, -(h + 1.001 * w), np.pi, -3.0):
        assert float(window(r)) == 0.0
    # the area is the hard window's, 2 h: each edge is odd about its centre (any
    # 1/2 + odd step passes this; the slope and the exact ends above pin the step down)
    r = jnp.linspace(-h - 2 * w, h + 2 * w, 400_001)
    area = float(jnp.trapezoid(window(r), r))
    assert area == pytest.approx(2 * h, rel=1e-9)


def test_window_of_a_spall_narrower_than_its_edges_stays_below_one():
    s = Smoothing()
    e = EDGE_LENGTH / RADIUS
    h = e  # the two edges overlap
    r = jnp.linspace(-10 * e, 10 * e, 2001)
    win = s.window(r, 2 * h, RADIUS)
    # its top, at the centre, is S(h / w)^2 with w = 3.75 e: 0.545, not 1
    top = float(smoothstep(1 / 3.75)) ** 2
    assert float(jnp.max(win)) == pytest.approx(top, rel=1e-9) and top < 0.6
    # wrapped: the same window a full turn away
    np.testing.assert_allclose(s.window(r + 2 * np.pi, 2 * h, RADIUS), win, atol=1e-9)


def test_positive_part_is_the_hard_switch_outside_and_c2_inside():
    s = Smoothing()
    ell = CONTACT_LENGTH
    d = jnp.array([-5 * ell, -ell, ell, 1.5 * ell, 1e-6])
    np.testing.assert_array_equal(s.positive_part(d), jnp.maximum(d, 0.0))
    grad = jax.vmap(jax.grad(s.positive_part))
    curv = jax.vmap(jax.grad(jax.grad(s.positive_part)))
    # the slope joins 0 and 1, the curvature 0, at -l and +l
    inside = jnp.array([-ell * (1 - 1e-9), ell * (1 - 1e-9)])
    np.testing.assert_allclose(grad(inside), [0.0, 1.0], atol=1e-8)
    np.testing.assert_allclose(curv(inside) * ell, 0.0, atol=1e-7)
    assert float(s.positive_part(0.0)) == pytest.approx(3 * ell / 16, rel=1e-15)
    # never negative, so delta_+^(3/2) is real
    x = jnp.linspace(-2 * ell, 2 * ell, 1001)
    assert float(jnp.min(s.positive_part(x))) >= 0.0


def test_wrap_angle():
    a = jnp.array([0.0, 3.0, 4.0, -4.0, 7.0, 100.0])
    np.testing.assert_allclose(jnp.cos(wrap_angle(a)), jnp.cos(a), atol=1e-13)
    assert float(jnp.max(jnp.abs(wrap_angle(a)))) <= np.pi
