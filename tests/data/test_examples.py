"""The real excerpts shipped inside the package: checksums as documented, equal to their
source records, and usable by the command line without any data set."""

import hashlib
import json
import re

import numpy as np
import pytest
import scipy.io

import jaxbearing as jb
from jaxbearing.cli import main


README = jb.example_path("inner").parent / "README.md"


def _table():
    rows = {}
    for line in README.read_text().splitlines():
        cells = [c.strip().strip("`") for c in line.strip("|").split("|")]
        if len(cells) == 11 and cells[0] in jb.EXAMPLES:
            rows[cells[0]] = cells
    return rows


def test_every_example_is_documented_with_its_checksum():
    rows = _table()
    assert set(rows) == set(jb.EXAMPLES)
    for name, cells in rows.items():
        data = jb.example_path(name).read_bytes()
        assert hashlib.sha256(data).hexdigest() == cells[10], name
        assert len(data) == int(cells[8])


@pytest.mark.parametrize("name", sorted(jb.EXAMPLES))
def test_example_equals_the_first_samples_of_its_source(data_dir, name):
    cells = _table()[name]
    source, key, n = cells[1], cells[2], int(cells[6])
    matches = list((data_dir / "cwru").rglob(source))
    assert len(matches) == 1, source
    assert hashlib.sha256(matches[0].read_bytes()).hexdigest() == cells[9]
    full = scipy.io.loadmat(matches[0])[key].ravel()
    rec = jb.example_recording(name)
    assert rec.signal.size == n and rec.unit == "g" and rec.bearing == "cwru-6205-de"
    assert np.array_equal(rec.signal, full[:n].astype(np.float32).astype(np.float64))
    rpm_key = re.sub("_DE_time$", "RPM", key)
    assert rec.rpm == float(scipy.io.loadmat(matches[0])[rpm_key].ravel()[0])


@pytest.mark.parametrize("name, fault", [("inner", "inner_race"), ("outer", "outer_race"),
                                         ("normal", "normal")])
def test_diagnose_example_names_the_fault(capsys, name, fault):
    # In-sample: these records are among those the diagnosis settings were chosen on.
    assert main(["diagnose", "--example", name, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fault"] == fault and out["label"] == fault


def test_unknown_example_is_refused(capsys):
    assert main(["diagnose", "--example", "cage"]) == 2
    assert "invalid choice" in capsys.readouterr().err
    with pytest.raises(ValueError, match="no example recording 'cage'"):
        jb.example_recording("cage")


def test_paris_tutorial_copy_is_documented_and_equals_the_source(data_dir):
    path = jb.example_path("paris")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    assert f"sha256 `{digest}`, {path.stat().st_size} bytes" in README.read_text()
    source = data_dir / "paris_tutorial" / "crack_measurements.csv"
    assert path.read_bytes() == source.read_bytes()
    with pytest.raises(ValueError, match="no example recording 'paris'"):
        jb.example_recording("paris")
