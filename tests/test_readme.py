"""The README runs as written: its Python blocks, in order, in one namespace, from the
repository root (the one block that reads the full CWRU set is skipped without it)."""

import pathlib
import re

import numpy as np
import pytest


ROOT = pathlib.Path(__file__).resolve().parents[1]


def python_blocks() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_readme_has_the_tour():
    blocks = python_blocks()
    assert len(blocks) >= 5
    assert "jb.simulate(" in blocks[0] and "jb.identify(" in "".join(blocks)


@pytest.mark.slow
# The identification block runs at smoke size (8 particles, 2 iterations); identify says
# when such a fit is poor, as it should.
@pytest.mark.filterwarnings("ignore:not at a minimum:RuntimeWarning")
@pytest.mark.filterwarnings("ignore:.*free parameters ended at the search bounds:RuntimeWarning")
@pytest.mark.filterwarnings("ignore:the identified noise:RuntimeWarning")
# The two-stage block samples 300 draws: NUTS says so when its diagnostics are marginal.
@pytest.mark.filterwarnings("ignore:NUTS diagnostics:RuntimeWarning")
def test_every_python_block_runs(monkeypatch):
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    ran = 0
    for block in python_blocks():
        needs = re.findall(r'"(\.\./shared/[^"]+)"', block)
        if any(not (ROOT / path).exists() for path in needs):
            continue  # the full data set is not at hand
        exec(compile(block, "README.md", "exec"), namespace)
        ran += 1
    assert ran >= 4
    # What the blocks claim, checked on what they computed.
    assert float(namespace["bearing"].bpfo(1797 / 60)) == pytest.approx(107.36, abs=0.01)
    fit = namespace["fit"]
    assert set(fit.uncertainty.standard_error) == set(fit.parameters)
    pct = namespace["jb"].percentiles(namespace["rul"])
    assert 1100 < pct["50"] < 1700
    assert 0 < namespace["ind"].failure_size <= 3e-3
    lo, hi = np.percentile(namespace["unit"].rul, [5, 95])  # the two-stage block
    assert lo <= 600.0 <= hi
    alpha, ies = (np.asarray(v) for v in (namespace["alpha"], namespace["ies"]))
    above = alpha > 20  # the coherence block: BPFO is the highest line
    assert alpha[above][np.argmax(ies[above])] == pytest.approx(107.30, rel=3e-3)
    runup = namespace["runup"]  # the order-domain block
    assert runup.fault == "outer_race"
    assert runup.evidence["outer_race"]["first_line_order"] == pytest.approx(3.5848, rel=3e-3)
