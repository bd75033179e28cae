"""Loaders: real files where we have them, files written in the published layout where
we do not (Paderborn, Ottawa), and clear errors for everything else."""

import pathlib

import numpy as np
import pytest
import scipy.io

import jaxbearing as jb


def cwru(data_dir, name):
    sub = "normal_baseline" if name.startswith("normal") else "12k_drive_end"
    return data_dir / "cwru" / sub / name


def test_cwru_record_as_described_in_the_manifest(data_dir):
    rec = jb.load_cwru(cwru(data_dir, "12k_Drive_End_OR007@6_0_130.mat"))
    assert rec.fs == 12_000.0 and rec.rpm == 1796.0
    assert rec.label == "outer_race" and rec.bearing == "cwru-6205-de"
    assert rec.signal.shape == (121_991,) and rec.signal.dtype == np.float64
    assert rec.extra["position"] == "6:00" and rec.extra["load_hp"] == 0
    # MANIFEST: DE RMS 0.670 g, kurtosis 7.65.
    assert np.sqrt(np.mean(rec.signal**2)) == pytest.approx(0.670, abs=5e-4)
    fe = jb.load_cwru(cwru(data_dir, "12k_Drive_End_OR007@6_0_130.mat"), channel="FE")
    assert fe.signal.shape == rec.signal.shape and not np.allclose(fe.signal, rec.signal)


def test_cwru_normal_baseline_is_48khz(data_dir):
    rec = jb.load_cwru(cwru(data_dir, "normal_0_97.mat"))
    assert rec.fs == 48_000.0 and rec.label == "normal" and rec.signal.size == 243_938
    with pytest.raises(ValueError, match="no BA channel"):
        jb.load_cwru(cwru(data_dir, "normal_0_97.mat"), channel="BA")


def test_cwru_rate_is_never_guessed(tmp_path):
    path = tmp_path / "105.mat"  # CWRU's own name: no rate in it
    scipy.io.savemat(path, {"X105_DE_time": np.ones((2000, 1)), "X105RPM": np.array([[1797]])})
    with pytest.raises(ValueError, match="sampling rate .* pass fs"):
        jb.load_cwru(path)
    assert jb.load_cwru(path, fs=12_000.0).fs == 12_000.0


@pytest.mark.parametrize(
    "content, message",
    [
        ({"X105_FE_time": np.ones((2000, 1))}, "no DE channel"),
        ({"X105_DE_time": np.ones((40, 50))}, "expected a vector"),
        ({"X105_DE_time": np.full((2000, 1), np.nan)}, "NaN"),
        ({"X105_DE_time": np.ones((5, 1))}, "truncated"),
        ({"X105_DE_time": np.ones((2000, 1)), "X105RPM": np.array([[-3.0]])}, "RPM"),
    ],
)
def test_cwru_bad_files(tmp_path, content, message):
    path = tmp_path / "12k_Drive_End_IR007_0_105.mat"
    scipy.io.savemat(path, content)
    with pytest.raises(ValueError, match=message):
        jb.load_cwru(path)


def test_truncated_and_missing_files(tmp_path, data_dir):
    src = cwru(data_dir, "12k_Drive_End_IR007_0_105.mat").read_bytes()
    cut = tmp_path / "12k_Drive_End_IR007_0_105.mat"
    cut.write_bytes(src[: len(src) // 3])
    with pytest.raises(ValueError):
        jb.load_cwru(cut)
    with pytest.raises(FileNotFoundError):
        jb.load_cwru(tmp_path / "nope.mat")


def _write_paderborn(path, vibration):
    channel = np.dtype([("Name", "O"), ("Type", "O"), ("Unit", "O"), ("Raster", "O"),
                        ("Data", "O")])
    y = np.zeros((1, 3), dtype=channel)
    y[0, 0] = ("force", "force", "N", "Mech_4kHz", np.ones((1, 400)))
    y[0, 1] = ("phase_current_1", "current", "A", "HostService", np.zeros((1, 6400)))
    y[0, 2] = ("vibration_1", "acceleration", "m/s^2", "HostService", vibration[None, :])
    x = np.zeros((1, 1), dtype=channel)
    x[0, 0] = ("speed", "speed", "rpm", "Mech_4kHz", np.full((1, 400), 1500.0))
    struct = {"Info": "test file in the published layout", "X": x, "Y": y,
              "Description": "N15_M07_F10_KA01_1"}
    scipy.io.savemat(path, {path.stem: struct})


def test_paderborn_published_layout(tmp_path):
    vibration = np.sin(np.arange(6400) * 0.1)
    path = tmp_path / "N15_M07_F10_KA01_1.mat"
    _write_paderborn(path, vibration)
    rec = jb.load_paderborn(path)
    assert rec.fs == 64_000.0 and rec.rpm == 1500.0 and rec.label == "outer_race"
    np.testing.assert_array_equal(rec.signal, vibration)
    assert rec.extra == {"torque_nm": 0.7, "radial_force_n": 1000.0, "bearing_code": "KA01",
                         "repetition": 1}
    assert jb.load_paderborn(path, channel="speed").signal[0] == 1500.0
    with pytest.raises(ValueError, match="no channel 'vibration_2'"):
        jb.load_paderborn(path, channel="vibration_2")
    assert jb.load_recording(path).channel == "vibration_1"


def test_paderborn_wrong_layout(tmp_path):
    path = tmp_path / "N09_M07_F10_K001_1.mat"
    scipy.io.savemat(path, {path.stem: {"Info": "x", "Y": np.zeros((1, 1))}})
    with pytest.raises(ValueError, match="missing field 'X'"):
        jb.load_paderborn(path)


def test_femto_snapshot_both_separators(tmp_path, data_dir):
    src = (data_dir / "run_to_failure/femto_pronostia/raw_subset/Learning_set/Bearing1_1"
           / "acc_00001.csv")
    rec = jb.load_femto_snapshot(src)
    assert rec.fs == 25_600.0 and rec.rpm == 1800.0 and rec.signal.shape == (2560,)
    assert np.sqrt(np.mean(rec.signal**2)) == pytest.approx(0.562, abs=5e-4)  # MANIFEST
    folder = tmp_path / "Bearing1_4"
    folder.mkdir()
    semi = folder / "acc_00001.csv"
    semi.write_text(src.read_text().replace(",", ";"))
    assert np.array_equal(jb.load_femto_snapshot(semi).signal, rec.signal)
    bad = tmp_path / "acc_bad.csv"
    bad.write_text("1,2,3\n4,5,6\n")
    with pytest.raises(ValueError, match="expected 6 columns"):
        jb.load_femto_snapshot(bad)


def test_femto_feature_table(data_dir):
    table = jb.load_femto_features(
        data_dir / "run_to_failure/femto_pronostia/features/femto_snapshot_features.csv")
    assert len(table) == 17
    b11 = table["Bearing1_1"]
    assert b11["snapshot"].size == 2803 and np.all(np.diff(b11["snapshot"]) > 0)
    assert b11["t_elapsed_nominal_s"][-1] == 28_020.0  # MANIFEST: life 28 020 s
    assert b11["h_rms_g"][-1] == pytest.approx(5.608, abs=5e-4)


def test_ims_features(data_dir, tmp_path):
    table = jb.load_ims_features(data_dir / "run_to_failure/ims_nasa_test2_features")
    assert table["time"].size == 982
    assert np.all(np.diff(table["time"]).astype(int) == 600)
    assert table["Bearing1_RMS"][:10].mean() < table["Bearing1_RMS"][-10:].mean()
    (tmp_path / "Day_1.csv").write_text(",Bearing1_Mean\n2004-02-12 10:32:39,0.1\n")
    with pytest.raises(ValueError, match="no Bearing1_RMS"):
        jb.load_ims_features(tmp_path)


def test_ottawa_layout(tmp_path):
    n = 4000
    path = tmp_path / "I-A-1.mat"
    scipy.io.savemat(path, {"Channel_1": np.ones((n, 1)), "Channel_2": np.zeros((n, 1))})
    rec = jb.load_ottawa(path)
    assert rec.fs == 200_000.0 and rec.rpm is None and rec.extra["pulses_per_rev"] == 1024
    scipy.io.savemat(path, {"Channel_1": np.ones((n, 1))})
    with pytest.raises(ValueError, match="missing Channel_2"):
        jb.load_ottawa(path)


def test_load_recording_dispatch(tmp_path):
    with pytest.raises(ValueError, match="unknown file type"):
        (tmp_path / "x.wav").write_bytes(b"RIFF")
        jb.load_recording(tmp_path / "x.wav")
    scipy.io.savemat(tmp_path / "weird.mat", {"a": np.ones(3), "b": np.ones(3)})
    with pytest.raises(ValueError, match="unknown .mat layout"):
        jb.load_recording(tmp_path / "weird.mat")


def test_femto_split_keeps_test_bearings_to_their_truncation(data_dir):
    table = jb.load_femto_features(
        data_dir / "run_to_failure/femto_pronostia/features/femto_snapshot_features.csv")
    learning, test = jb.femto_split(table)
    assert set(learning) == set(jb.FEMTO_LEARNING) and set(test) == set(jb.FEMTO_TEST_RUL_S)
    assert all(np.all(c["in_truncated_test_set"] == 1) for c in test.values())
    # Bearing1_3 was truncated at 18 010 s (1802 snapshots).
    assert test["Bearing1_3"]["t_elapsed_nominal_s"][-1] == 18010.0
    # Rows past the truncation (not flagged) never reach a prognosis.
    name = "Bearing2_7"
    extra = {k: np.concatenate([v, v[-1:]]) for k, v in table[name].items()}
    extra["in_truncated_test_set"][-1] = np.nan
    extra["t_elapsed_nominal_s"][-1] += 10.0
    _, cut = jb.femto_split({**table, name: extra})
    assert cut[name]["t_elapsed_nominal_s"][-1] == table[name]["t_elapsed_nominal_s"][-1]
    gap = {k: v.copy() for k, v in table[name].items()}
    gap["in_truncated_test_set"][5] = np.nan
    with pytest.raises(ValueError, match="leading block"):
        jb.femto_split({**table, name: gap})
    with pytest.raises(ValueError, match="lacks bearing"):
        jb.femto_split({k: v for k, v in table.items() if k != "Bearing1_3"})


def test_cwru_channel_is_paired_with_its_own_rpm(tmp_path):
    # Some CWRU files hold two records (two X### prefixes). Sorted, X104RPM comes first;
    # the DE channel of record 105 must get X105RPM, not it.
    path = tmp_path / "12k_Drive_End_IR007_0_105.mat"
    x = np.random.default_rng(0).normal(size=(2000, 1))
    scipy.io.savemat(path, {"X104_DE_time": x, "X104RPM": np.array([[1772.0]]),
                            "X105_DE_time": x, "X105RPM": np.array([[1797.0]])})
    rec = jb.load_cwru(path)
    assert rec.extra["key"] == "X105_DE_time" and rec.rpm == 1797.0
    # A lone speed entry of another record is used, with a warning that says so.
    lone = tmp_path / "12k_Drive_End_IR007_1_106.mat"
    scipy.io.savemat(lone, {"X106_DE_time": x, "X999RPM": np.array([[1750.0]])})
    with pytest.warns(UserWarning, match="X999RPM belongs to another record"):
        assert jb.load_cwru(lone).rpm == 1750.0


def test_cwru_fan_end_fault_reads_the_fan_end_sensor_by_default(tmp_path):
    # A fault in the fan-end bearing (a Fan_End file): the default channel is the sensor
    # on that bearing's housing, with its geometry; DE stays available by name. Drive-end
    # files keep the drive-end sensor.
    rng = np.random.default_rng(1)
    de, fe = rng.normal(size=(3000, 1)), rng.normal(size=(3000, 1))
    path = tmp_path / "12k_Fan_End_IR007_0_278.mat"
    scipy.io.savemat(path, {"X278_DE_time": de, "X278_FE_time": fe,
                            "X278RPM": np.array([[1797.0]])})
    for rec in (jb.load_cwru(path), jb.load_recording(path)):
        assert rec.channel == "FE" and rec.bearing == "cwru-6203-fe"
        np.testing.assert_array_equal(np.asarray(rec.signal), fe[:, 0])
    assert jb.load_cwru(path, channel="DE").channel == "DE"
    drive = tmp_path / "12k_Drive_End_IR007_0_105.mat"
    scipy.io.savemat(drive, {"X105_DE_time": de, "X105_FE_time": fe,
                             "X105RPM": np.array([[1797.0]])})
    assert jb.load_recording(drive).channel == "DE"
    lone = tmp_path / "12k_Fan_End_IR007_1_279.mat"
    scipy.io.savemat(lone, {"X279_DE_time": de, "X279RPM": np.array([[1772.0]])})
    with pytest.raises(ValueError, match="no FE channel .*channel 'DE' reads the drive-end"):
        jb.load_cwru(lone)


def test_fetch_registry_is_every_cwru_record_the_experiments_read(data_dir):
    # The registry's names, folders and sha256 against the shared copies (MANIFEST.md),
    # and the set against what experiments/cwru_diagnosis.py globs.
    import hashlib

    from jaxbearing.data._download import CWRU_REGISTRY

    on_disk = {p.relative_to(data_dir / "cwru") for p in (data_dir / "cwru").glob("*/*.mat")}
    listed = {pathlib.Path(sub) / name for sub, name, _ in CWRU_REGISTRY.values()}
    assert listed == on_disk and len(listed) == 41
    for number, (sub, name, sha) in CWRU_REGISTRY.items():
        assert name.endswith(f"_{number}.mat")
        path = data_dir / "cwru" / sub / name
        assert hashlib.sha256(path.read_bytes()).hexdigest() == sha, name


def test_fetch_cwru_set_lays_out_the_shared_data_folder(tmp_path, data_dir, monkeypatch):
    # No network in the tests: pooch.retrieve is replaced by a copy from the shared data;
    # what is checked is the layout fetch_cwru_set builds (the one --data expects) and
    # that the checksum passed to pooch is the file's.
    import hashlib
    import shutil

    import pooch

    from jaxbearing.data._download import CWRU_REGISTRY

    by_name = {name: data_dir / "cwru" / sub / name for sub, name, _ in CWRU_REGISTRY.values()}

    def retrieve(url, known_hash, fname, path, progressbar):
        source = by_name[fname]
        assert url.endswith(f"/{fname.rsplit('_', 1)[1]}")
        assert known_hash == "sha256:" + hashlib.sha256(source.read_bytes()).hexdigest()
        path.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, path / fname)
        return str(path / fname)

    monkeypatch.setattr(pooch, "retrieve", retrieve)
    root = jb.fetch_cwru_set(tmp_path)
    assert root == tmp_path
    fetched = sorted(p.relative_to(root) for p in root.glob("cwru/*/*.mat"))
    assert fetched == sorted(p.relative_to(data_dir) for p in data_dir.glob("cwru/*/*.mat"))
    assert jb.load_cwru(root / "cwru" / "12k_drive_end" / "12k_Drive_End_IR007_0_105.mat"
                        ).label == "inner_race"
