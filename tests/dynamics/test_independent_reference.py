"""jaxbearing against `independent_model`, a second implementation of the bearing model in
plain NumPy/SciPy that shares no code with it (exact Hertz theory, numerically
constructed spall caps, hard switches, DOP853 at tight tolerances)."""

import math

import independent_model as ref
import numpy as np
import pytest
from scipy import optimize

import jaxbearing as jb


WIDTHS = (0.001, 0.005, 0.01, 0.03, 0.1, 0.2)  # rad


def _bearing(geometry) -> ref.Bearing:
    return ref.Bearing(geometry.n_balls, float(geometry.ball_diameter),
                       float(geometry.pitch_diameter))


def test_reference_shares_no_code_with_jaxbearing():
    # The reference's whole value is its independence: no import of jaxbearing, or of
    # anything but the standard library, NumPy and SciPy (an AST scan of its imports).
    import ast
    import pathlib

    tree = ast.parse(pathlib.Path(ref.__file__).read_text())
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            roots.add((node.module or "").split(".")[0] if node.level == 0 else ".")
    assert roots <= {"dataclasses", "math", "numpy", "scipy"}, roots


# ---------------------------------------------------------------------------------------
# 1. Hertz load-deflection constant
# ---------------------------------------------------------------------------------------


def test_exact_hertz_sphere_on_plane_is_classical_hertz():
    # kappa = 1: delta = (9 Q^2 / (16 E*^2 R))^(1/3), E* = E / (2 (1 - nu^2)). Exact up
    # to rounding (1e-12).
    radius, load = 5e-3, 200.0
    k = ref.contact_constant((1 / radius, 1 / radius, 0.0, 0.0))
    e_star = ref.STEEL_E / (2 * (1 - ref.STEEL_NU**2))
    expected = (9 * load**2 / (16 * e_star**2 * radius)) ** (1 / 3)
    assert (load / k) ** (2 / 3) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("name", sorted(jb.BEARINGS))
def test_exact_hertz_in_hamrock_form_with_exact_integrals(name):
    # Hamrock & Brewe's closed form K = pi kappa E' sqrt(2 E R / 9) / K(e)^1.5 is exact
    # when fed the exact kappa, E(e), K(e): a check of Harris's dimensionless delta* path
    # in `independent_model` by a second, separately published form (1e-12: rounding).
    from scipy import special

    db, dp = float(jb.BEARINGS[name].ball_diameter), float(jb.BEARINGS[name].pitch_diameter)
    e_prime = ref.STEEL_E / (1 - ref.STEEL_NU**2)
    for race in (2 / (dp - db), -2 / (dp + db)):
        groove = -1 / (ref.CONFORMITY * db)
        rx, ry = 1 / (2 / db + race), 1 / (2 / db + groove)
        kappa = ref.ellipticity(abs(race - groove) / (4 / db + race + groove))
        m = 1 - 1 / kappa**2
        big_k, big_e = special.ellipk(m), special.ellipe(m)
        r_eff = 1 / (1 / rx + 1 / ry)
        hamrock = np.pi * kappa * e_prime * np.sqrt(2 * big_e * r_eff / 9) / big_k**1.5
        assert ref.contact_constant((2 / db, 2 / db, race, groove)) == pytest.approx(
            hamrock, rel=1e-12)


@pytest.mark.parametrize("name", sorted(jb.BEARINGS))
def test_library_hertz_constant_matches_exact_theory(name):
    geometry = jb.BEARINGS[name]
    _, _, exact = ref.hertz_constants(
        float(geometry.ball_diameter), float(geometry.pitch_diameter),
        float(geometry.inner_conformity), float(geometry.outer_conformity))
    library = float(geometry.hertz_constant())
    # Observed: the library (Hamrock-Brewe) is 1.08 % (femto) to 1.17 % (6203) above the
    # exact theory, for all four presets. Almost all of it is Hamrock-Brewe's ellipticity
    # fit 1.0339 (Ry/Rx)^0.636, 1.6 % high at the inner contact (kappa = 9.34 exact on
    # the 6205) and 0.5 % at the outer (7.27); their E(e) and K(e) fits err by < 0.07 %.
    # Tolerance 2 %: the observed 1.2 % plus margin; Hamrock & Brewe quote a few per cent.
    assert library / exact - 1 == pytest.approx(0.0, abs=0.02)


# ---------------------------------------------------------------------------------------
# 2. Spall-depth caps
# ---------------------------------------------------------------------------------------


def _closed_forms(b: ref.Bearing, width):
    ro, ri, rb, h = b.r_outer, b.r_inner, b.r_ball, width / 2
    return {
        "outer": ro * math.cos(h) - math.sqrt(rb**2 - ro**2 * math.sin(h) ** 2) - (ro - rb),
        "inner": (ri + rb) - ri * math.cos(h) - math.sqrt(rb**2 - ri**2 * math.sin(h) ** 2),
        "ball_outer": math.sqrt(ro**2 - rb**2 * math.sin(h) ** 2) - rb * math.cos(h)
        - (ro - rb),
        "ball_inner": (ri + rb) - rb * math.cos(h) - math.sqrt(ri**2 - rb**2 * math.sin(h) ** 2),
    }


def _numerical_caps(b: ref.Bearing, width):
    return {
        "outer": ref.cap_outer_race(b, width),
        "inner": ref.cap_inner_race(b, width),
        "ball_outer": ref.cap_ball_facing_outer(b, width),
        "ball_inner": ref.cap_ball_facing_inner(b, width),
    }


@pytest.mark.parametrize("name", sorted(jb.BEARINGS))
def test_numerical_spall_caps_equal_closed_forms(name):
    b = _bearing(jb.BEARINGS[name])
    for width in WIDTHS:
        numerical, closed = _numerical_caps(b, width), _closed_forms(b, width)
        for kind in closed:
            # Both sides subtract two radii ~ 1e-2 m to get caps down to 4e-10 m: the
            # rounding floor is ~1e-17 m. Observed agreement <= 1e-11 relative; 1e-9
            # relative with a 1e-16 m floor.
            assert numerical[kind] == pytest.approx(closed[kind], rel=1e-9, abs=1e-16), (
                name, width, kind)
            assert numerical[kind] > 0


def test_spall_caps_small_width_asymptotes():
    # Leading order in h = w/2 by hand (a check of the closed forms independent of both
    # sides): outer race Ro h^2 (Ro - rb) / (2 rb) (the concave race curves with the
    # ball), inner race Ri h^2 (Ri + rb) / (2 rb), ball facing the outer race
    # rb g^2 (Ro - rb) / (2 Ro), facing the inner rb g^2 (Ri + rb) / (2 Ri). At
    # w = 1e-3 the next order is O(h^2) ~ 1e-6 relative: tolerance 1e-4.
    b = _bearing(jb.BEARINGS["cwru-6205-de"])
    ro, ri, rb, h = b.r_outer, b.r_inner, b.r_ball, 5e-4
    caps = _numerical_caps(b, 2 * h)
    assert caps["outer"] == pytest.approx(ro * h**2 * (ro - rb) / (2 * rb), rel=1e-4)
    assert caps["inner"] == pytest.approx(ri * h**2 * (ri + rb) / (2 * rb), rel=1e-4)
    assert caps["ball_outer"] == pytest.approx(rb * h**2 * (ro - rb) / (2 * ro), rel=1e-4)
    assert caps["ball_inner"] == pytest.approx(rb * h**2 * (ri + rb) / (2 * ri), rel=1e-4)


def test_ball_falls_through_a_race_gap_wider_than_the_ball():
    # Outer race: once Ro sin(w/2) > rb the edges are farther apart than the ball; the
    # construction finds no contact (cap = inf) and the closed form has no real value.
    b = _bearing(jb.BEARINGS["cwru-6205-de"])
    limit = 2 * math.asin(b.r_ball / b.r_outer)
    assert math.isfinite(ref.cap_outer_race(b, 0.99 * limit))
    assert ref.cap_outer_race(b, 1.01 * limit) == math.inf
    limit_inner = 2 * math.asin(b.r_ball / b.r_inner)
    assert math.isfinite(ref.cap_inner_race(b, 0.99 * limit_inner))
    assert ref.cap_inner_race(b, 1.01 * limit_inner) == math.inf


# ---------------------------------------------------------------------------------------
# 3. Static load distribution against rolling-bearing theory (method.md section 10)
# ---------------------------------------------------------------------------------------

W = 1000.0  # N
FR = 1797.0 / 60.0


def _static(geometry, c, phase):
    b = _bearing(geometry)
    _, _, kb = ref.hertz_constants(b.db, b.dp)
    params = ref.Parameters(0.5, 1.7, 0.8, 9e7, 3e6, 5e9, kb, 5e3, 2e3, 6.5e3, c)
    model = ref.ReferenceModel(b, params, FR, W, phase)
    phi = b.ball_angles(0.0, FR, phase)
    dx, dy = model.bearing_displacement()
    return model, phi, dx, dy, model.ball_loads(dx, dy, phi, 0.0)


def test_harris_load_integral_at_zero_clearance_is_stribeck():
    # J_r(1/2) = 0.2288 (Harris's table, 4 figures), so Q_max = 4.37 F_r / Z.
    assert ref.load_integral_radial(0.5) == pytest.approx(0.2288, abs=5e-5)
    assert 1 / ref.load_integral_radial(0.5) == pytest.approx(4.37, abs=5e-3)


def test_reference_statics_zero_clearance_stribeck():
    geometry = jb.BEARINGS["cwru-6205-de"]
    n = geometry.n_balls
    # A ball on the load line (phi = 3 pi / 2): the discrete Stribeck sum
    # sum_j cos^2.5(psi_j) = 2.052 for Z = 9 against Z J_r = 2.059 gives
    # Q_max Z / W = 4.385 (+0.34 % on 4.37). Tolerance 1 %.
    model, phi, dx, dy, loads = _static(geometry, 0.0, 1.5 * np.pi - 2 * np.pi * 6 / n)
    fx, fy = model.contact_force(dx, dy, phi, 0.0)
    assert fx == pytest.approx(0.0, abs=1e-9 * W) and fy == pytest.approx(-W, rel=1e-12)
    assert loads.max() * n / W == pytest.approx(4.37, rel=0.01)
    # Deflection of the most loaded ball: (Q_max / kb)^(2/3), equal to the shaft's
    # displacement (c = 0, the ball on the load line); and with Stribeck's Q_max (1 %
    # in force is 0.7 % in deflection).
    kb = model.p.kb
    assert (loads.max() / kb) ** (2 / 3) == pytest.approx(-dy, rel=1e-12)
    assert -dy == pytest.approx((4.37 * W / (n * kb)) ** (2 / 3), rel=0.007)
    # For any cage angle, the load a ball on the load line WOULD carry, kb delta_r^1.5,
    # is within the same 1 % of 4.37 W / Z (observed -0.29 % ... +0.35 % over a ball
    # spacing). The heaviest actual ball load is lower between balls (3.97 W / Z with
    # two balls at +-20 deg: cos^1.5(20 deg) of it), which is why Stribeck's Q_max is
    # the load-line value.
    for phase in np.linspace(0, 2 * np.pi / n, 9):
        model, phi, dx, dy, loads = _static(geometry, 0.0, phase)
        delta_r = math.hypot(dx, dy)
        assert kb * delta_r**1.5 * n / W == pytest.approx(4.37, rel=0.01), phase
        assert loads.max() <= kb * delta_r**1.5 * (1 + 1e-12)


@pytest.mark.parametrize("clearance", [8.1927e-7, 5e-6, 2e-5])
def test_reference_statics_with_clearance_harris(clearance):
    geometry = jb.BEARINGS["cwru-6205-de"]
    n = geometry.n_balls
    b = _bearing(geometry)
    kb = ref.hertz_constants(b.db, b.dp)[2]
    # Continuous theory: the shaft displacement delta_r with Z Q_max J_r(eps) = W.
    delta_theory = optimize.brentq(
        lambda r: ref.continuous_radial_load(kb, clearance, n, r) - W,
        clearance * (1 + 1e-9) + 1e-12, 1e-3, xtol=1e-18)
    for phase in np.linspace(0, 2 * np.pi / n, 7):
        model, phi, dx, dy, loads = _static(geometry, clearance, phase)
        delta_r = math.hypot(dx, dy)
        # Discrete balls vs a continuous ring: observed |delta_r / theory - 1| <= 0.24 %
        # (c = 5 um, eps = 0.375), 0.15 % (c = 0.82 um), 0.10 % (c = 20 um, eps = 0.23)
        # over these 7 cage angles. Tolerance 1 %.
        assert delta_r == pytest.approx(delta_theory, rel=0.01), phase
        # The most loaded ball's deflection is (Q_max / kb)^(2/3) = its geometric
        # deflection delta_r cos(psi_min) - c, psi from the displacement's direction
        # (the load line, up to an observed tilt <= 0.036 rad between balls).
        psi = ref.wrap(phi - math.atan2(dy, dx))
        expected = delta_r * np.cos(psi).max() - clearance
        assert (loads.max() / kb) ** (2 / 3) == pytest.approx(expected, rel=1e-9)
        # the loaded zone: cos(psi_l) = c / delta_r
        loaded = loads > 0
        assert np.all(np.cos(psi[loaded]) > clearance / delta_r)
        assert np.all(np.cos(psi[~loaded]) <= clearance / delta_r + 1e-12)


@pytest.mark.parametrize("clearance", [0.0, 5e-6])
def test_cage_average_of_discrete_balls_is_the_continuous_integral(clearance):
    # At a fixed shaft displacement, the average over one ball spacing of the cage angle
    # of sum_j Q_j cos psi_j is exactly (Z / 2 pi) Int Q(psi) cos psi dpsi = Z Q_max J_r:
    # the discrete balls sweep the continuous ring. 2000 phases (trapezoid on a periodic
    # integrand with a kink at the load-zone edge): observed 6e-14 (c = 0), 4e-11
    # (c = 5 um); tolerance 1e-9.
    geometry = jb.BEARINGS["cwru-6205-de"]
    n, b = geometry.n_balls, _bearing(geometry)
    kb, delta_r = ref.hertz_constants(b.db, b.dp)[2], 2e-5
    forces = []
    for phase in np.linspace(0, 2 * np.pi / n, 2000, endpoint=False):
        phi = b.ball_angles(0.0, FR, phase)
        forces.append(-ref.contact_force(kb, clearance, 0.0, -delta_r, phi, 0.0)[1])
    expected = ref.continuous_radial_load(kb, clearance, n, delta_r)
    assert np.mean(forces) == pytest.approx(expected, rel=1e-9)
    # ...while single cage angles differ by up to ~1 % (observed peak-to-peak 0.64 %
    # at c = 0, 1.3 % at c = 5 um).
    assert 1e-3 < np.ptp(forces) / expected < 0.03


@pytest.mark.parametrize("name", sorted(jb.BEARINGS))
def test_library_spall_caps_match_numerical_construction(name):
    geometry = jb.BEARINGS[name]
    b = _bearing(geometry)
    big = 1.0  # m: deeper than any cap, so min(depth, cap) = cap
    for width in WIDTHS:
        caps = _numerical_caps(b, width)
        library = {
            "outer": float(jb.OuterRaceFault(width, big).effective_depth(geometry)),
            "inner": float(jb.InnerRaceFault(width, big).effective_depth(geometry)),
        }
        library["ball_outer"], library["ball_inner"] = (
            float(x) for x in jb.BallFault(width, big).effective_depths(geometry))
        for kind in caps:
            # the same rounding floor as against the closed forms: observed <= 1e-11
            assert library[kind] == pytest.approx(caps[kind], rel=1e-9, abs=1e-16), (
                name, width, kind)
        # a shallow spall: the nominal depth, on every side
        shallow = 0.5 * min(caps.values())
        assert float(jb.OuterRaceFault(width, shallow).effective_depth(geometry)) == shallow
        assert [float(x) for x in jb.BallFault(width, shallow).effective_depths(geometry)] \
            == [shallow, shallow]
    # Past the fall-through width the ball reaches the bottom: the nominal depth.
    for fault, cap, radius in ((jb.OuterRaceFault, ref.cap_outer_race, b.r_outer),
                               (jb.InnerRaceFault, ref.cap_inner_race, b.r_inner)):
        limit = 2 * math.asin(b.r_ball / radius)
        assert cap(b, 1.01 * limit) == math.inf
        assert float(fault(1.01 * limit, 1e-3).effective_depth(geometry)) == 1e-3
        assert float(fault(0.99 * limit, 1.0).effective_depth(geometry)) == pytest.approx(
            cap(b, 0.99 * limit), rel=1e-9)


# ---------------------------------------------------------------------------------------
# 4. Dynamics: the library's smoothed model converges to the hard-switch reference
# ---------------------------------------------------------------------------------------

# CWRU 6205 at 1797 rpm, 1000 N, slip 0, sampled at 48 kHz. The main case: an outer-race
# spall 0.03 rad wide (0.70 mm at the outer race) and 5 um deep (under its 13 um cap);
# 5 ms. The most loaded ball carries ~500 N at 14 um deflection; over the spall it drops to
# 9 um: a 48 % force drop in one edge passage, an impact. Ball 6 enters the spall at
# 1.0123 ms (off every step grid: an edge exactly on a step boundary is a degenerate case
# for the hard switch) and leaves it 0.40 ms later.
FS = 48_000.0
T_ENTRY = 1.0123e-3
PARAMETER_FIELDS = ("ms", "mp", "mr", "ks", "kp", "kr", "kb", "cs", "cp", "cr", "c")
CASES = {
    # kind: (width rad, depth m, duration s)
    "outer": (0.03, 5e-6, 5e-3),
    # 0.03 rad on the inner race (cap 8.6 um); ball 6 5 deg before the load line; the
    # spall (turning with the shaft) reaches it at T_ENTRY and passes in 0.26 ms.
    "inner": (0.03, 5e-6, 5e-3),
    # 0.2 rad at the ball centre (0.79 mm), 20 um deep: against the outer race the cap
    # binds (16.5 um), against the inner race it does not (cap 24.9 um: 20 um). Ball 6,
    # 20 deg before the load line, faces the outer race at T_ENTRY (0.45 ms) and the inner
    # race 7.1 ms later: 10 ms.
    "ball": (0.2, 20e-6, 10e-3),
}
SPALL_WIDTH, SPALL_DEPTH, DURATION = CASES["outer"]


def _case(kind="outer", smoothing=None):
    """(library model, operating conditions, the reference's Spall, duration)."""
    from helpers import CWRU, FR

    width, depth, duration = CASES[kind]
    w_shaft = 2 * np.pi * FR
    w_cage = float(CWRU.cage_order) * w_shaft
    ball6 = 2 * np.pi * 6 / CWRU.n_balls
    if kind == "outer":
        position = 1.5 * np.pi
        phase = position - width / 2 - ball6 - w_cage * T_ENTRY
        fault, spall = jb.OuterRaceFault(width, depth, position), ref.Spall(
            "outer", width, depth, position)
    elif kind == "inner":
        phase = 1.5 * np.pi - ball6 - np.deg2rad(5)
        # phi_6 - th_s - position = +width/2 at T_ENTRY, decreasing (cage order < 1)
        position = ball6 + phase + (w_cage - w_shaft) * T_ENTRY - width / 2
        fault, spall = jb.InnerRaceFault(width, depth, position), ref.Spall(
            "inner", width, depth, position)
    else:
        phase = 1.5 * np.pi - ball6 - np.deg2rad(20)
        position = -width / 2 - float(CWRU.bsf_order) * w_shaft * T_ENTRY
        fault, spall = jb.BallFault(width, depth, position, ball=6), ref.Spall(
            "ball", width, depth, position, ball=6)
    params = jb.ModelParameters.for_bearing(CWRU, slip=0.0)
    model = jb.BearingModel(CWRU, params, faults=(fault,),
                            smoothing=smoothing or jb.Smoothing(), phase=phase)
    return model, jb.OperatingConditions.constant(FR, W), spall, duration


def _convergence_case(smoothing=None):
    model, operating, _, _ = _case("outer", smoothing)
    return model, operating


def _reference_of(model, fr, spall: ref.Spall) -> ref.ReferenceModel:
    """The independent model with the SAME parameter values, as plain floats."""
    p = ref.Parameters(**{k: float(getattr(model.params, k)) for k in PARAMETER_FIELDS})
    return ref.ReferenceModel(_bearing(model.geometry), p, fr, W, float(model.phase), spall)


def _reference_run(reference: ref.ReferenceModel, duration):
    """yb'' of the reference at the sample times. DOP853 at rtol 1e-12 (atol 1e-18 m,
    1e-14 m/s on the deviation from the static state): against rtol 1e-13 it differs by
    5e-9 relative RMS (7e-7 at rtol 1e-10): more than four decades below the smallest
    library error measured here. 0.3 s per 5 ms."""
    t = np.arange(round(duration * FS)) / FS
    y = reference.simulate(t, rtol=1e-12, atol_position=1e-18, atol_velocity=1e-14)
    return reference.resonator_acceleration(y)


_REFERENCE_CACHE = {}


def _reference_acceleration(kind="outer"):
    if kind not in _REFERENCE_CACHE:
        from helpers import FR

        model, _, spall, duration = _case(kind)
        reference = _reference_of(model, FR, spall)
        edges = reference.spall.edge_times(0, duration, reference.bearing, FR,
                                           reference.phase)
        assert edges[0] == pytest.approx(T_ENTRY, rel=1e-12)  # the case is set up right
        _REFERENCE_CACHE[kind] = _reference_run(reference, duration)
    return _REFERENCE_CACHE[kind]


def _library_acceleration(sharpness, dt_max, hard=False, kind="outer"):
    import jax

    model, operating, _, duration = _case(kind, jb.Smoothing(sharpness, hard=hard))
    sig = jb.simulate(model, operating, duration=duration, fs=FS, key=jax.random.key(0),
                      config=jb.SimulationConfig(dt_max=dt_max, save_states=True))
    assert bool(sig.ok)
    # the states at the sample times (not decimated), through the library's own output map
    return np.asarray(jax.vmap(model.resonator_acceleration)(sig.states))


def _relative_rms(a, a_ref):
    return float(np.sqrt(np.mean((a - a_ref) ** 2)) / np.sqrt(np.mean(a_ref**2)))


def _library_error(sharpness, dt_max, hard=False, kind="outer"):
    """Relative RMS error of the library's yb'' against the reference."""
    return _relative_rms(_library_acceleration(sharpness, dt_max, hard, kind),
                         _reference_acceleration(kind))

@pytest.mark.parametrize("spall_under_ball", [False, True])
def test_library_static_equilibrium_matches_reference(spall_under_ball):
    from helpers import FR

    model, operating = _convergence_case()
    if spall_under_ball:  # ball 6 in the middle of the spall at t = 0: D_6 = 5 um
        omega_cage = float(model.geometry.cage_order) * 2 * np.pi * FR
        model = jb.BearingModel(model.geometry, model.params, model.faults,
                                model.smoothing, float(model.phase) + omega_cage * T_ENTRY
                                + SPALL_WIDTH / 2)
    fault = model.faults[0]
    spall = ref.Spall("outer", float(fault.width), float(fault.depth), float(fault.position))
    reference = _reference_of(model, FR, spall)
    assert reference.depths(0.0)[6] == (SPALL_DEPTH if spall_under_ball else 0.0)
    q, result = jb.static_equilibrium(model, operating)
    q = np.asarray(q)
    # (xs0, ys0, 0, -W/kp, -W/kp). The library's Newton stops at 1e-10 um = 1e-16 m; the
    # default smoothing is the hard switch beyond +-l, and the ball nearest the load-zone
    # edge sits at |delta| >= 53 l: nothing. Observed 4e-22 and 9e-22 m (with the earlier
    # softplus; below the rounding of 3e-4 m). Tolerance 1e-15 m.
    np.testing.assert_allclose(q, reference.static_state()[:5], rtol=0, atol=1e-15)
    # The balls carry the whole load (the new formulation), in both implementations
    # (1 % asked; observed 3e-12 N of 1000 N in the library, the reference to rounding).
    fx, fy = model.contact_forces(0.0, q, operating, jb.SlipTable.zeros(model.geometry.n_balls))
    assert -float(fy) == pytest.approx(W, rel=0.01)
    assert float(fx) == pytest.approx(0.0, abs=0.01 * W)
    dx, dy = q[0] - q[2], q[1] - q[3]
    fx_ref, fy_ref = reference.contact_force(dx, dy, reference.angles(0.0), reference.depths(0.0))
    assert -fy_ref == pytest.approx(W, rel=1e-9) and fx_ref == pytest.approx(0.0, abs=1e-9 * W)
    # and the shaft support is unloaded: ks (xs - xs0) = 0, with xs0 the reference's
    assert q[0] == pytest.approx(reference.xs0, abs=1e-15)
    assert q[1] == pytest.approx(reference.ys0, abs=1e-15)


def test_library_converges_to_reference():
    # Measured relative RMS error of yb'' (5 ms, 240 samples; full table in the slow test
    # below), with the sigmoid spall edges of before 2026-12-23:
    #
    #   sharpness \ dt_max   1e-6     5e-7     2.5e-7   1.25e-7
    #   1                    1.57e-3  1.61e-3  1.61e-3  1.61e-3
    #   4                    1.62e-3  4.48e-4  3.75e-4  3.70e-4
    #   16                   9.72e-3  3.07e-3  5.54e-4  9.93e-5
    #   hard                 1.18e-2  3.89e-3  1.91e-3  4.66e-3   (2.45e-3, 2.49e-4 at
    #                                                              6.25e-8, 3.13e-8)
    #
    # - Smoothing error (dt resolving the edge): first order in 1/sharpness, 1.61e-3,
    #   3.70e-4, 9.0e-5 (16 at 6.25e-8): ratios 4.3 and 4.1 per factor 4. First order,
    #   not second: the smoothed edge is symmetric but the Hertz force is convex in the
    #   depth, so the smoothed edge's impulse differs from the step's by O(edge time).
    # - Discretisation of the smoothed model: fast once the step resolves the edge
    #   (EDGE_LENGTH / sharpness = 31 nm at 16, an 18 ns passage: dt <= 1.25e-7 needed):
    #   at 16, x3.2, x5.5, x5.6 per halving.
    # - Hard switch: first order in dt with an erratic constant (the error depends on
    #   where the edge falls among the Tsit5 stages), not monotone.
    # With the polynomial edges (2026-12-23) the four values this test computes are
    # 1.26e-3, 2.99e-4, 3.85e-5 (sharpness 1, 4, 16 at 1.25e-7) and 5.72e-4 (16 at
    # 2.5e-7): the same first order, a smaller constant.
    # Here (two compilations, ~12 s): sharpness 1, 4, 16 at the finest step, and 16 at
    # twice that step; the slow test below runs the whole table.
    finest = [_library_error(s, 1.25e-7) for s in (1.0, 4.0, 16.0)]
    # observed 1.26e-3, 2.99e-4, 3.85e-5 (sigmoid edges: 1.61e-3, 3.70e-4, 9.93e-5): each
    # ratio <= 0.35 (first order is 0.25 per factor 4; half order, 0.5, fails)
    assert finest[1] / finest[0] < 0.35 and finest[2] / finest[1] < 0.35, finest
    # The finest: 3.9e-5 observed (9.9e-5 with sigmoid edges), the smoothing floor of
    # sharpness 16; the reference contributes 5e-9. Tolerance 2e-4.
    assert finest[2] < 2e-4, finest
    # Halving the step at sharpness 16: 5.72e-4 -> 3.85e-5 observed (x15; x5.6 with
    # sigmoid edges); at least x2.
    coarser = _library_error(16.0, 2.5e-7)
    assert finest[2] < 0.5 * coarser, (coarser, finest)


@pytest.mark.slow
def test_library_convergence_table():
    # The full table of the comment above (~1 min: one compilation per step and per
    # hard/smooth). Asserts:
    # - the diagonal, sharpness x4 with dt / 2: (1, 5e-7), (4, 2.5e-7), (16, 1.25e-7):
    #   observed 1.61e-3, 3.75e-4, 9.93e-5, each at most half the previous;
    # - for the smoothed model, no halving of the step raises the error by more than 5 %
    #   (observed at sharpness 1: 1.57e-3 -> 1.61e-3, the floor reached at 1e-6);
    # - hard switch within 1e5 dt (observed 0.76e4 ... 3.9e4 dt: first order, erratic);
    # - sharpness 16 at dt 1.25e-7 beats the hard switch even at 3.125e-8 (2.49e-4).
    steps = (1e-6, 5e-7, 2.5e-7, 1.25e-7)
    table = {s: [_library_error(s, dt) for dt in steps] for s in (1.0, 4.0, 16.0)}
    hard_steps = (*steps, 6.25e-8, 3.125e-8)
    hard = [_library_error(1.0, dt, hard=True) for dt in hard_steps]
    diagonal = [table[1.0][1], table[4.0][2], table[16.0][3]]
    assert diagonal[1] < 0.5 * diagonal[0] and diagonal[2] < 0.5 * diagonal[1], diagonal
    for s, errors in table.items():
        for coarse, fine in zip(errors[:-1], errors[1:], strict=True):
            assert fine < 1.05 * coarse, (s, errors)
    for dt, error in zip(hard_steps, hard, strict=True):
        assert error < 1e5 * dt, hard
    assert table[16.0][-1] < hard[-1], (table, hard)
    assert table[16.0][-1] < 2e-4


class _SwappedCaps(ref.Spall):
    """A ball spall with the two races' caps exchanged: what a wrong assignment gives."""

    def depths(self, bearing):
        d = super().depths(bearing)
        return {"outer": d["inner"], "inner": d["outer"]}


@pytest.mark.slow  # 17 s together; the outer race runs in the default suite
@pytest.mark.parametrize("kind", ["inner", "ball"])
def test_library_inner_and_ball_spalls_match_reference(kind):
    # Sharpness 16 at dt 1.25e-7, where the outer-race case sits at its smoothing floor.
    # Observed: inner 1.73e-4 (1.6e-3 at sharpness 1, 4.9e-4 at 4: the same 1/sharpness
    # rate); ball 5.6e-4 (2.4e-3 at 4, 2.2e-4 at 64 with dt 6.25e-8: 1/sharpness again;
    # the ball's edges pass at the spin speed, 443 rad/s on rb, hence the larger floor).
    # Tolerances: 3x the observed.
    tolerance = {"inner": 5e-4, "ball": 1.5e-3}[kind]
    a = _library_acceleration(16.0, 1.25e-7, kind=kind)
    assert _relative_rms(a, _reference_acceleration(kind)) < tolerance
    if kind == "ball":
        # Each race has its own cap: with them swapped the reference is 9.5e-2 away from
        # the library, 60x the tolerance, so this test tells the two caps apart.
        from helpers import FR

        model, _, spall, duration = _case("ball")
        swapped = _SwappedCaps(spall.kind, spall.width, spall.depth, spall.position,
                               spall.ball)
        a_swapped = _reference_run(_reference_of(model, FR, swapped), duration)
        assert _relative_rms(a, a_swapped) > 20 * tolerance
