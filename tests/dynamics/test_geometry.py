import numpy as np
import pytest

import jaxbearing as jb


# CWRU's published multipliers of the shaft frequency (method.md section 1).
CWRU_TABLE = {
    "cwru-6205-de": {"bpfi": 5.4152, "bpfo": 3.5848, "ftf": 0.39828, "bsf": 2.3568},
    "cwru-6203-fe": {"bpfi": 4.9469, "bpfo": 3.0530, "ftf": 0.3817, "bsf": 1.9940},
}


@pytest.mark.parametrize("name", sorted(CWRU_TABLE))
def test_fault_multipliers_match_cwru_to_4_significant_figures(name):
    geometry = jb.get_bearing(name)
    freqs = {k: float(v) for k, v in geometry.fault_frequencies(1.0).items()}
    for key, published in CWRU_TABLE[name].items():
        # 4 significant figures: within 2 units of the 5th (CWRU's own FE FTF, 0.3817,
        # is 0.38164 rounded up from its inch geometry).
        assert freqs[key] == pytest.approx(published, rel=2e-4), key


def test_frequencies_scale_with_shaft_speed_and_satisfy_identities():
    g = jb.get_bearing("cwru-6205-de")
    fr = 29.95
    f = {k: float(v) for k, v in g.fault_frequencies(fr).items()}
    assert f["bpfo"] + f["bpfi"] == pytest.approx(g.n_balls * fr, rel=1e-12)
    assert f["bpfo"] == pytest.approx(g.n_balls * f["ftf"], rel=1e-12)
    # Paderborn's FTF at 900 rpm is about 0.38 fr = 5.7 Hz (erratum 5: not 35.76 Hz).
    pad = jb.get_bearing("paderborn-6203")
    assert float(pad.ftf(15.0)) == pytest.approx(5.73, abs=0.01)


def test_contact_angle_enters_through_cos():
    g0 = jb.BearingGeometry(9, 7.94e-3, 39.04e-3, 0.0)
    g1 = jb.BearingGeometry(9, 7.94e-3, 39.04e-3, np.deg2rad(15.0))
    r1 = 7.94 / 39.04 * np.cos(np.deg2rad(15.0))
    assert float(g1.bpfo(1.0)) == pytest.approx(9 * (1 - r1) / 2, rel=1e-12)
    assert float(g1.bpfo(1.0)) > float(g0.bpfo(1.0))


def test_hertz_constant_of_6205_is_literature_scale():
    # Harris-type Hertz theory gives O(1e10) N/m^1.5 for a 6205 (thesis's 6.9e11 is not).
    kb = float(jb.get_bearing("cwru-6205-de").hertz_constant())
    assert 8e9 < kb < 1.1e10
    # Larger balls on the same pitch make a stiffer contact.
    big = jb.BearingGeometry(9, 9.0e-3, 39.04e-3)
    assert float(big.hertz_constant()) > kb


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(n_balls=9, ball_diameter=40e-3, pitch_diameter=39e-3), "Db >= Dp"),
        (dict(n_balls=9, ball_diameter=39e-3, pitch_diameter=39e-3), "Db >= Dp"),
        (dict(n_balls=2, ball_diameter=7e-3, pitch_diameter=39e-3), "n_balls"),
        (dict(n_balls=9, ball_diameter=-7e-3, pitch_diameter=39e-3), "ball_diameter"),
        (dict(n_balls=9, ball_diameter=float("nan"), pitch_diameter=39e-3), "ball_diameter"),
        (dict(n_balls=9, ball_diameter=7e-3, pitch_diameter=39e-3, contact_angle=2.0),
         "contact_angle"),
    ],
)
def test_bad_geometry_is_rejected_naming_the_problem(kwargs, message):
    with pytest.raises(ValueError, match=message):
        jb.BearingGeometry(**kwargs)


def test_unknown_preset():
    with pytest.raises(ValueError, match="unknown bearing"):
        jb.get_bearing("6205")
