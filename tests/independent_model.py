r"""An independent reference implementation of the 5-DOF Sawalhi & Randall bearing model.

Plain NumPy/SciPy. It imports nothing from `jaxbearing` (not even constants) and shares
none of its code, so a test that compares the two can catch an error on either side:

- kinematics: cage order $(1 - (D_b/D_p)\cos\alpha)/2$, ball-spin order
  $D_p/(2 D_b)\,(1 - r^2)$, ball angles $\phi_j = 2\pi j/n + \text{cage}\,\theta_s + \phi_0$;
- the Hertz load-deflection constant $k_b$ of a deep-groove ball bearing from the EXACT
  point-contact theory (ellipticity from the curvature difference with complete elliptic
  integrals; Harris & Kotzalas, *Rolling Bearing Analysis*, ch. 6), not Hamrock-Brewe;
- spall-depth caps by a numerical construction (root finding on distances between the
  ball and the sampled points of the race circle, or of the ball, outside the gap);
- hard switches: contact $\max(\delta, 0)^{3/2}$, spall indicator a hard step;
- the static equilibrium with the shaft support about the loaded static position;
- integration with `scipy.integrate.solve_ivp(method="DOP853")`, split at every spall
  edge (they are known in advance: without slip every angle is linear in time), so the
  integrator never steps across a discontinuity of the vector field.

Units: SI throughout (m, kg, s, N, rad).
"""

import dataclasses
import math

import numpy as np
from scipy import integrate, optimize, special


STEEL_E = 2.08e11  # Pa
STEEL_NU = 0.3
CONFORMITY = 0.52  # groove radius / ball diameter, both races

STATE_NAMES = ("xs", "ys", "xp", "yp", "yb", "vxs", "vys", "vxp", "vyp", "vyb")


# ---------------------------------------------------------------------------------------
# Kinematics
# ---------------------------------------------------------------------------------------


def cage_order(db, dp, alpha=0.0):
    """Cage angle / shaft angle: (1 - Db/Dp cos a) / 2."""
    return 0.5 * (1.0 - db / dp * math.cos(alpha))


def bsf_order(db, dp, alpha=0.0):
    """Ball spin angle (relative to the cage) / shaft angle: Dp/(2 Db) (1 - r^2)."""
    r = db / dp * math.cos(alpha)
    return dp / (2.0 * db) * (1.0 - r * r)


def wrap(a):
    """Angle in [-pi, pi)."""
    return np.mod(np.asarray(a, dtype=float) + np.pi, 2.0 * np.pi) - np.pi


@dataclasses.dataclass(frozen=True)
class Bearing:
    """Geometry: `n` balls, ball diameter `db` (m), pitch diameter `dp` (m)."""

    n: int
    db: float
    dp: float

    @property
    def cage(self):
        return cage_order(self.db, self.dp)

    @property
    def bsf(self):
        return bsf_order(self.db, self.dp)

    @property
    def r_outer(self):
        """Outer-race radius at the ball contact, (Dp + Db)/2."""
        return 0.5 * (self.dp + self.db)

    @property
    def r_inner(self):
        """Inner-race radius at the ball contact, (Dp - Db)/2."""
        return 0.5 * (self.dp - self.db)

    @property
    def r_ball(self):
        return 0.5 * self.db

    def shaft_angle(self, t, fr):
        return 2.0 * np.pi * fr * t

    def ball_angles(self, t, fr, phase=0.0):
        """phi_j = 2 pi j / n + cage * th_s + phase, j = 0..n-1."""
        j = np.arange(self.n)
        return 2.0 * np.pi * j / self.n + self.cage * self.shaft_angle(t, fr) + phase


# ---------------------------------------------------------------------------------------
# Hertz point contact, exact theory (Harris & Kotzalas ch. 6)
# ---------------------------------------------------------------------------------------


def curvature_difference(kappa):
    r"""F(kappa) = [(kappa^2 + 1) E(e) - 2 K(e)] / [(kappa^2 - 1) E(e)], e^2 = 1 - 1/kappa^2.

    `kappa = a / b` is the ratio of the contact ellipse's semi-axes. scipy's `ellipk(m)`
    and `ellipe(m)` take the parameter m = e^2.
    """
    m = 1.0 - 1.0 / kappa**2
    big_k, big_e = special.ellipk(m), special.ellipe(m)
    return ((kappa**2 + 1.0) * big_e - 2.0 * big_k) / ((kappa**2 - 1.0) * big_e)


def ellipticity(f_rho):
    """The kappa >= 1 that solves `curvature_difference(kappa) = f_rho` (0 <= f_rho < 1);
    kappa = 1 (a circle) for f_rho = 0."""
    if not 0.0 <= f_rho < 1.0:
        raise ValueError(f"curvature difference must be in [0, 1), got {f_rho!r}")
    if f_rho == 0.0:
        return 1.0
    return optimize.brentq(
        lambda k: curvature_difference(k) - f_rho, 1.0 + 1e-6, 1e4, xtol=1e-14, rtol=1e-15
    )


def contact_constant(rho, youngs=STEEL_E, poisson=STEEL_NU):
    r"""K (N/m^1.5) with Q = K delta^1.5 for one contact with principal curvatures `rho`.

    `rho = (rho_I, rho_II, rho_III, rho_IV)` in 1/m (body I in its two planes, body II in
    its two; concave negative). Both bodies of the same material. Harris:
    $\delta = \delta^* [\tfrac{3Q}{2\Sigma\rho}\,\tfrac{2(1-\nu^2)}{E}]^{2/3}\,\Sigma\rho/2$,
    $\delta^* = \tfrac{2\mathcal K}{\pi}(\tfrac{\pi}{2\kappa^2\mathcal E})^{1/3}$, inverted
    for Q.
    """
    r1, r2, r3, r4 = rho
    sum_rho = r1 + r2 + r3 + r4
    f_rho = abs((r1 - r2) + (r3 - r4)) / sum_rho
    kappa = ellipticity(f_rho)
    m = 1.0 - 1.0 / kappa**2
    big_k, big_e = special.ellipk(m), special.ellipe(m)
    delta_star = 2.0 * big_k / np.pi * (np.pi / (2.0 * kappa**2 * big_e)) ** (1.0 / 3.0)
    # delta^1.5 = delta*^1.5 (sum_rho/2)^1.5 * 3 Q (1 - nu^2) / (E sum_rho)
    return (youngs * sum_rho / (3.0 * (1.0 - poisson**2))) / (
        delta_star * sum_rho / 2.0
    ) ** 1.5


def hertz_constants(db, dp, f_inner=CONFORMITY, f_outer=CONFORMITY, youngs=STEEL_E,
                    poisson=STEEL_NU):
    """(k_inner, k_outer, kb) in N/m^1.5 of a deep-groove ball bearing, contact angle 0.

    Ball: curvature 2/Db in both planes. Inner race: +2/(Dp - Db) in the rolling plane
    (convex), -1/(f_i Db) across the groove (concave). Outer race: -2/(Dp + Db) and
    -1/(f_o Db). The two contacts are in series: the total deflection is the sum of both
    for the same Q, so kb = (ki^(-2/3) + ko^(-2/3))^(-3/2).
    """
    ball = 2.0 / db
    k_i = contact_constant((ball, ball, 2.0 / (dp - db), -1.0 / (f_inner * db)), youngs,
                           poisson)
    k_o = contact_constant((ball, ball, -2.0 / (dp + db), -1.0 / (f_outer * db)), youngs,
                           poisson)
    kb = (k_i ** (-2.0 / 3.0) + k_o ** (-2.0 / 3.0)) ** (-1.5)
    return k_i, k_o, kb


# ---------------------------------------------------------------------------------------
# Spall-depth caps by a numerical construction
# ---------------------------------------------------------------------------------------

_SAMPLES = 4001


def _extreme_distance(point, radius, centre_offset, lo, sign):
    """min (sign=+1) or max (sign=-1) over theta in [lo, pi] of the distance from `point`
    (on the x axis) to `centre_offset + radius (cos theta, sin theta)` (symmetric in theta).

    Dense sampling (endpoint included), then a bounded scalar refinement around the best
    sample; the boundary sample itself is kept as a candidate.
    """
    theta = np.linspace(lo, np.pi, _SAMPLES)

    def dist(th):
        return np.hypot(centre_offset + radius * np.cos(th) - point, radius * np.sin(th))

    values = sign * dist(theta)
    k = int(np.argmin(values))
    best = values[k]
    a, b = theta[max(k - 1, 0)], theta[min(k + 1, _SAMPLES - 1)]
    if b > a:
        res = optimize.minimize_scalar(lambda th: sign * dist(th), bounds=(a, b),
                                       method="bounded", options={"xatol": 1e-13})
        best = min(best, float(res.fun))
    return sign * best


def _root(fun, a, b):
    return optimize.brentq(fun, a, b, xtol=1e-18, rtol=4 * np.finfo(float).eps, maxiter=500)


def cap_outer_race(bearing: Bearing, width):
    """How far a ball's centre moves radially outward into an outer-race gap of angular
    width `width` (rad, at the bearing centre) before it touches both edges; inf if it
    falls through. The ball (radius rb) sits inside the race circle Ro, normally with its
    centre at Ro - rb. Find d with min over race points outside the gap of |centre -
    point| = rb."""
    ro, rb, h = bearing.r_outer, bearing.r_ball, width / 2.0
    d0 = ro - rb

    def gap(d):  # > 0: the ball does not yet touch the race outside the gap
        return _extreme_distance(d, ro, 0.0, h, +1) - rb

    d_chord = ro * math.cos(h)  # ball centre on the chord between the edges
    if gap(d_chord) >= 0.0:
        return math.inf
    return _root(gap, d0, d_chord) - d0


def cap_inner_race(bearing: Bearing, width):
    """As `cap_outer_race` for an inner-race gap: the ball sits outside the circle Ri
    (centre at Ri + rb) and moves radially inward."""
    ri, rb, h = bearing.r_inner, bearing.r_ball, width / 2.0
    d0 = ri + rb

    def gap(d):
        return _extreme_distance(d, ri, 0.0, h, +1) - rb

    d_chord = ri * math.cos(h)
    if gap(d_chord) >= 0.0:
        return math.inf
    return d0 - _root(gap, d_chord, d0)


def cap_ball_facing_outer(bearing: Bearing, width):
    """A gap of angular width `width` (rad, at the BALL centre) on the ball's surface,
    facing the outer race: the ball moves outward until the race circle Ro touches both
    edges of the gap, i.e. the farthest ball-surface point outside the gap reaches Ro."""
    ro, rb, g = bearing.r_outer, bearing.r_ball, width / 2.0
    d0 = ro - rb

    def gap(d):  # ball surface point at angle theta from the outward direction:
        # (d + rb cos theta, rb sin theta); distance from the bearing centre.
        return ro - _extreme_distance(0.0, rb, d, g, -1)

    return _root(gap, d0, ro) - d0


def cap_ball_facing_inner(bearing: Bearing, width):
    """The ball's gap facing the inner race: the ball moves inward until the race circle
    Ri touches both edges, i.e. the nearest ball-surface point outside the gap reaches Ri.
    """
    ri, rb, g = bearing.r_inner, bearing.r_ball, width / 2.0
    d0 = ri + rb

    def gap(d):  # surface point at angle theta from the inward direction:
        # (d - rb cos theta, rb sin theta)
        return _extreme_distance(0.0, -rb, d, g, +1) - ri

    return d0 - _root(gap, ri, d0)


# ---------------------------------------------------------------------------------------
# Faults
# ---------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Spall:
    """One spall: `kind` in {"outer", "inner", "ball"}, `width` (rad), `depth` (m),
    `position` (rad: centre on the race; for a ball, spin-angle offset), `ball` index."""

    kind: str
    width: float
    depth: float
    position: float = 1.5 * np.pi
    ball: int = 0

    def depths(self, bearing: Bearing):
        """The effective depths: {"outer": ..., "inner": ...} for a ball spall (one per
        race it faces), {kind: ...} for a race spall; each min(depth, cap)."""
        if self.kind == "outer":
            return {"outer": min(self.depth, cap_outer_race(bearing, self.width))}
        if self.kind == "inner":
            return {"inner": min(self.depth, cap_inner_race(bearing, self.width))}
        if self.kind == "ball":
            return {
                "outer": min(self.depth, cap_ball_facing_outer(bearing, self.width)),
                "inner": min(self.depth, cap_ball_facing_inner(bearing, self.width)),
            }
        raise ValueError(f"unknown spall kind {self.kind!r}")

    def _windows(self, bearing: Bearing, fr, phase):
        """[(ball indices, a, omega, which)]: the spall is under those balls while
        |wrap(a + omega t)| < width/2; `which` names the depth that applies."""
        n, w_s = bearing.n, 2.0 * np.pi * fr
        j = np.arange(n)
        base = 2.0 * np.pi * j / n + phase
        if self.kind == "outer":
            return [(j, base - self.position, bearing.cage * w_s, "outer")]
        if self.kind == "inner":
            return [(j, base - self.position, (bearing.cage - 1.0) * w_s, "inner")]
        b = np.array([self.ball])
        spin = bearing.bsf * w_s
        return [
            (b, np.array([self.position]), spin, "outer"),
            (b, np.array([self.position + np.pi]), spin, "inner"),
        ]

    def depth_vector(self, t, bearing: Bearing, fr, phase):
        """D_j(t) (m) for every ball, hard step."""
        caps = self.depths(bearing)
        out = np.zeros(bearing.n)
        for balls, a, omega, which in self._windows(bearing, fr, phase):
            inside = np.abs(wrap(a + omega * t)) < self.width / 2.0
            out[balls] += np.where(inside, caps[which], 0.0)
        return out

    def edge_times(self, t0, t1, bearing: Bearing, fr, phase):
        """Every time in (t0, t1) at which some ball crosses an edge of the spall."""
        times = []
        for _, a, omega, _ in self._windows(bearing, fr, phase):
            if omega == 0.0:
                continue
            for edge in (-self.width / 2.0, self.width / 2.0):
                # a + omega t = edge + 2 pi k
                ka = (a + omega * t0 - edge) / (2 * np.pi)
                k1 = (a + omega * t1 - edge) / (2 * np.pi)
                lo, hi = np.floor(np.minimum(ka, k1)), np.ceil(np.maximum(ka, k1))
                for i in range(a.size):
                    for k in np.arange(lo[i], hi[i] + 1):
                        t = (edge + 2 * np.pi * k - a[i]) / omega
                        if t0 < t < t1:
                            times.append(float(t))
        return np.unique(times)


# ---------------------------------------------------------------------------------------
# The model
# ---------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Parameters:
    ms: float
    mp: float
    mr: float
    ks: float
    kp: float
    kr: float
    kb: float
    cs: float
    cp: float
    cr: float
    c: float


class ReferenceModel:
    """The 5-DOF model with hard switches, constant speed `fr` (Hz) and load `load` (N),
    no slip, the shaft support about the loaded static position (found at t = 0)."""

    def __init__(self, bearing: Bearing, params: Parameters, fr, load, phase=0.0,
                 spall: Spall | None = None):
        self.bearing, self.p = bearing, params
        self.fr, self.load, self.phase, self.spall = float(fr), float(load), float(phase), spall
        self.xs0, self.ys0 = self.support_position()

    # --- contact ---------------------------------------------------------------------

    def depths(self, t):
        if self.spall is None:
            return np.zeros(self.bearing.n)
        return self.spall.depth_vector(t, self.bearing, self.fr, self.phase)

    def angles(self, t):
        return self.bearing.ball_angles(t, self.fr, self.phase)

    def ball_loads(self, dx, dy, phi, depth):
        """f_j = kb max(delta_j, 0)^1.5 (N)."""
        return ball_loads(self.p.kb, self.p.c, dx, dy, phi, depth)

    def contact_force(self, dx, dy, phi, depth):
        """(fx, fy): the force the balls exert against the shaft, N."""
        return contact_force(self.p.kb, self.p.c, dx, dy, phi, depth)

    def bearing_displacement(self, t=0.0, phi=None, depth=None):
        """(dx, dy) with fx = 0, fy = -load: the bearing alone carries the load. Newton's
        method in microns with the analytic Jacobian, started from Stribeck's estimate."""
        phi = self.angles(t) if phi is None else phi
        depth = self.depths(t) if depth is None else depth
        return solve_bearing(self.p.kb, self.p.c, phi, depth, 0.0, -self.load)

    def support_position(self):
        """(xs0, ys0): the shaft support's rest point, the loaded static shaft position."""
        dx, dy = self.bearing_displacement(0.0)
        return dx, -self.load / self.p.kp + dy

    def static_state(self):
        """(xs0, ys0, 0, -W/kp, -W/kp) and zero velocities."""
        yp = -self.load / self.p.kp
        return np.array([self.xs0, self.ys0, 0.0, yp, yp, 0, 0, 0, 0, 0], dtype=float)

    # --- dynamics --------------------------------------------------------------------

    def rhs(self, t, y, depth):
        p = self.p
        xs, ys, xp, yp, yb, vxs, vys, vxp, vyp, vyb = y
        phi = self.angles(t)
        fx, fy = self.contact_force(xs - xp, ys - yp, phi, depth)
        a_xs = (-p.cs * vxs - p.ks * (xs - self.xs0) - fx) / p.ms
        a_ys = (-self.load - p.cs * vys - p.ks * (ys - self.ys0) - fy) / p.ms
        a_xp = (-p.cp * vxp - p.kp * xp + fx) / p.mp
        a_yp = (-(p.cp + p.cr) * vyp - (p.kp + p.kr) * yp + p.kr * yb + p.cr * vyb + fy) / p.mp
        a_yb = (-p.cr * (vyb - vyp) - p.kr * (yb - yp)) / p.mr
        return np.array([vxs, vys, vxp, vyp, vyb, a_xs, a_ys, a_xp, a_yp, a_yb])

    def resonator_acceleration(self, y):
        """yb'' (m/s^2) from states, shape (..., 10)."""
        y = np.asarray(y)
        p = self.p
        return (-p.cr * (y[..., 9] - y[..., 8]) - p.kr * (y[..., 4] - y[..., 3])) / p.mr

    def simulate(self, t_eval, rtol=1e-10, atol_position=1e-16, atol_velocity=1e-12,
                 y0=None):
        """States (len(t_eval), 10) at `t_eval` (s, increasing, >= 0) from the static
        state (or `y0`), integrated with DOP853 piecewise between the spall edges.

        The integrator works on the deviation from the static state: the pedestal and the
        resonator sit at -W/kp ~ 3e-4 m, and a relative tolerance on that offset would
        allow errors of rtol * 3e-4 m in yb - yp, which kr/mr ~ 6e9 s^-2 turns into
        accelerations of the order of the signal's 1e-5.
        """
        t_eval = np.asarray(t_eval, dtype=float)
        t_end = float(t_eval[-1])
        ref = self.static_state()
        u = (ref if y0 is None else np.asarray(y0, dtype=float)) - ref
        edges = [] if self.spall is None else list(
            self.spall.edge_times(0.0, t_end, self.bearing, self.fr, self.phase))
        knots = np.array([0.0, *edges, t_end])
        atol = np.r_[np.full(5, atol_position), np.full(5, atol_velocity)]
        out = np.empty((t_eval.size, 10))
        self.n_evaluations = 0

        def rhs(t, u, depth):
            return self.rhs(t, u + ref, depth)

        for a, b in zip(knots[:-1], knots[1:], strict=True):
            if b <= a:
                continue
            depth = self.depths(0.5 * (a + b))  # constant on (a, b)
            sol = integrate.solve_ivp(rhs, (a, b), u, method="DOP853", rtol=rtol,
                                      atol=atol, dense_output=True, args=(depth,))
            if not sol.success:
                raise RuntimeError(f"DOP853 failed on [{a}, {b}]: {sol.message}")
            self.n_evaluations += sol.nfev
            last = b == t_end
            sel = (t_eval >= a) & ((t_eval <= b) if last else (t_eval < b))
            if np.any(sel):
                out[sel] = sol.sol(t_eval[sel]).T + ref
            u = sol.y[:, -1]
        return out


def ball_loads(kb, c, dx, dy, phi, depth):
    """f_j = kb max(delta_j, 0)^1.5 (N) with
    delta_j = dx cos phi_j + dy sin phi_j - c - D_j, (dx, dy) shaft minus pedestal."""
    delta = dx * np.cos(phi) + dy * np.sin(phi) - c - depth
    return kb * np.maximum(delta, 0.0) ** 1.5


def contact_force(kb, c, dx, dy, phi, depth):
    """(fx, fy) = sum_j f_j (cos phi_j, sin phi_j): the force of the balls on the shaft."""
    f = ball_loads(kb, c, dx, dy, phi, depth)
    return float(np.sum(f * np.cos(phi))), float(np.sum(f * np.sin(phi)))


def solve_bearing(kb, c, phi, depth, fx_target, fy_target, guess=None, tol=1e-13):
    """(dx, dy) (m) with sum f_j (cos, sin) phi_j = (fx_target, fy_target), hard contact.

    Newton in microns; the Jacobian of f_j = kb max(delta, 0)^1.5 is
    1.5 kb sqrt(delta_+) (cos, sin) (cos, sin)^T summed over the balls.
    """
    n = len(phi)
    cos, sin = np.cos(phi), np.sin(phi)
    target = np.array([fx_target, fy_target])
    if guess is None:
        load = float(np.hypot(*target))
        direction = target / load if load > 0 else np.array([0.0, -1.0])
        # Stribeck: Q_max ~ 5 W / n, delta_max = (Q_max / kb)^(2/3); towards the load
        guess = direction * (c + 1.2 * (5 * load / (n * kb)) ** (2 / 3))
    u = np.asarray(guess, dtype=float) * 1e6
    scale = max(float(np.hypot(*target)), 1.0)
    for _ in range(200):
        delta = u[0] * 1e-6 * cos + u[1] * 1e-6 * sin - c - depth
        dp = np.maximum(delta, 0.0)
        f = kb * dp**1.5
        res = np.array([np.sum(f * cos), np.sum(f * sin)]) - target
        w = 1.5 * kb * np.sqrt(dp) * 1e-6  # N per micron
        jac = np.array([[np.sum(w * cos * cos), np.sum(w * cos * sin)],
                        [np.sum(w * sin * cos), np.sum(w * sin * sin)]])
        if np.linalg.cond(jac) > 1e12:  # no ball in contact: push towards the load
            u = u + 0.5 * np.asarray(target) / scale
            continue
        step = np.linalg.solve(jac, -res)
        # Damped: never move more than 2 um per iteration (the Jacobian is local).
        norm = float(np.hypot(*step))
        if norm > 2.0:
            step *= 2.0 / norm
        u = u + step
        if norm < tol * 1e6 and np.max(np.abs(res)) < 1e-9 * scale:
            break
    else:
        raise RuntimeError("bearing equilibrium: Newton did not converge")
    return float(u[0] * 1e-6), float(u[1] * 1e-6)


# ---------------------------------------------------------------------------------------
# Rolling-bearing theory: Stribeck / Harris load distribution
# ---------------------------------------------------------------------------------------


def load_integral_radial(epsilon):
    r"""Harris's J_r(eps) = 1/(2 pi) Int_{-psi_l}^{psi_l} [1 - (1 - cos psi)/(2 eps)]^1.5
    cos psi dpsi, cos psi_l = 1 - 2 eps (eps <= 1/2 here), by adaptive quadrature."""
    psi_l = math.acos(max(-1.0, 1.0 - 2.0 * epsilon))

    def f(psi):
        base = 1.0 - (1.0 - math.cos(psi)) / (2.0 * epsilon)
        return max(base, 0.0) ** 1.5 * math.cos(psi)

    # symmetric in psi; the integrand vanishes like (psi_l - psi)^1.5 at the edge
    value, _ = integrate.quad(f, 0.0, psi_l, epsabs=0.0, epsrel=1e-10, limit=200)
    return 2.0 * value / (2.0 * math.pi)


def continuous_radial_load(kb, c, n, delta_r):
    """F_r = Z Q_max J_r(eps) for a shaft displacement `delta_r` > c towards the load."""
    q_max = kb * (delta_r - c) ** 1.5
    epsilon = 0.5 * (1.0 - c / delta_r)
    return n * q_max * load_integral_radial(epsilon)
