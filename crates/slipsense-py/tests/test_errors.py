"""Bad input raises the right slipsense.Error subclass with the library's message: the one the
CLI prints after "slipsense: error: "."""

import numpy as np
import pytest

import slipsense as ss


def cli_message(cli, *args):
    status, _, err = cli(*args, check=False)
    assert status == 1
    line = err.strip().splitlines()[-1]
    assert line.startswith("slipsense: error: "), line
    return line[len("slipsense: error: "):]


def test_missing_recording(cli, tmp_path):
    path = tmp_path / "absent.csv"
    with pytest.raises(ss.RecordingError) as e:
        ss.read_recording(path)
    assert isinstance(e.value, ss.Error)
    assert str(e.value).endswith("absent.csv: No such file or directory (os error 2)")
    with pytest.raises(ss.RecordingError) as e:
        ss.inspect(path)
    assert str(e.value) == cli_message(cli, "inspect", path)


def test_bad_model_file(cli, tmp_path, samples):
    bad = tmp_path / "m.json"
    bad.write_text('{"format_version": 99}')
    with pytest.raises(ss.ModelFileError) as e:
        ss.load_model(bad)
    s = tmp_path / "s.csv"
    ss.write_samples(samples, s)
    assert str(e.value) in cli_message(cli, "predict", "--model", bad, "--samples", s, "--out", tmp_path / "p.csv")


def test_unknown_hyperparameter_and_regressor(cli, samples, tmp_path):
    s = tmp_path / "s.csv"
    ss.write_samples(samples, s)
    with pytest.raises(ss.LearnError) as e:
        ss.train(samples, model="gbm", leaves=3)
    assert str(e.value) == cli_message(cli, "train", "--samples", s, "--model", "gbm", "--set", "leaves=3", "--out", tmp_path / "m.json")
    with pytest.raises(ss.LearnError, match="unknown regressor xgb; valid: ann, gbm, rf, svr"):
        ss.train(samples, model="xgb")
    with pytest.raises(ss.LearnError, match="invalid trees = 0"):
        ss.train(samples, model="gbm", trees=0)


def test_bad_plan(cli, tmp_path):
    plan = tmp_path / "p.toml"
    plan.write_text("[[dataset]]\nid = 1\n")
    with pytest.raises(ss.PlanError) as e:
        ss.simulate(plan, out=tmp_path / "o")
    assert str(e.value) == cli_message(cli, "simulate", "--plan", plan, "--out", tmp_path / "o2")


def test_bad_samples(samples):
    with pytest.raises(ss.SamplesError, match="missing column az_07"):
        ss.train(samples.drop(columns=["az_07"]))
    broken = samples.copy()
    broken.loc[3, "az_02"] = np.nan
    with pytest.raises(ss.SamplesError, match="row 4, column az_02"):
        ss.train(broken)


def test_bad_recording_arrays():
    with pytest.raises(ss.RecordingError):
        ss.Recording.from_arrays(t_s=[0.0, 0.2, 0.1], az_g=[1.0, 2.0, 3.0])
    with pytest.raises(ss.RecordingError):
        ss.Recording.from_arrays(t_s=[0.0, 0.1], az_g=[1.0])


def test_bad_preprocess_setting(campaign):
    with pytest.raises(ss.PreprocessError, match="cutoff_hz"):
        ss.preprocess(campaign, config={"cutoff_hz": -3})
