"""Round trips against the files and the CLI (issue 11, "Must show"): arrays equal the file's
values, preprocess equals `slipsense preprocess`'s CSV to the last bit, predictions equal the
CLI's, and model files go both ways."""

import numpy as np
import pandas as pd
import pytest

import slipsense as ss

from conftest import PLAN, SEED


def read_csv(path):
    return pd.read_csv(path, engine="python")  # float() per cell: exact


def test_simulate_matches_the_cli(campaign, cli, tmp_path):
    # The same plan and seed through the CLI write the same recordings, byte for byte.
    plan = tmp_path / "plan.toml"
    plan.write_text(ss._toml(PLAN))
    cli("simulate", "--plan", plan, "--seed", SEED, "--out", tmp_path / "sim")
    for f in sorted(campaign.glob("*.csv")):
        assert f.read_bytes() == (tmp_path / "sim" / f.name).read_bytes(), f.name


def test_recording_arrays_equal_the_files_values(campaign):
    path = campaign / "ds1_60kmh_4020n.csv"
    rec = ss.read_recording(path)
    raw = read_csv(path)
    for c in ["t_s", "ax_g", "ay_g", "az_g", "angle_deg"]:
        a = getattr(rec, c)
        assert a.dtype == np.float64 and a.flags["C_CONTIGUOUS"]
        np.testing.assert_array_equal(a, raw[c].to_numpy())
    # the reference channels are sparse: their rows are the non-empty cells
    t, v = rec.reference["slip"]
    has = raw["slip"].notna()
    np.testing.assert_array_equal(t, raw["t_s"][has].to_numpy())
    np.testing.assert_array_equal(v, raw["slip"][has].to_numpy())
    # scale= multiplies a channel as a map's [scale] does; a bad factor is the library's error
    scaled = ss.read_recording(path, scale={"az_g": 0.5})
    np.testing.assert_array_equal(scaled.az_g, raw["az_g"].to_numpy() * 0.5)
    np.testing.assert_array_equal(scaled.ax_g, rec.ax_g)
    with pytest.raises(ss.RecordingError, match="must be finite and non-zero"):
        ss.read_recording(path, scale={"az_g": 0.0})
    df = rec.to_pandas()
    assert list(df.columns) == ["t_s", "ax_g", "ay_g", "az_g", "angle_deg"]
    assert len(df) == len(raw)


def test_preprocess_equals_the_cli_csv_to_the_last_bit(campaign, samples, cli, tmp_path):
    out = tmp_path / "s.csv"
    cli("preprocess", campaign, "--out", out)
    ours = tmp_path / "py.csv"
    ss.write_samples(samples, ours)
    assert ours.read_bytes() == out.read_bytes()
    assert (tmp_path / "py.csv.json").read_bytes() == (tmp_path / "s.csv.json").read_bytes()
    ref = read_csv(out)
    assert list(samples.columns) == list(ref.columns)
    for c in ref.columns:
        if c == "run":
            assert samples[c].tolist() == ref[c].tolist()
        else:
            np.testing.assert_array_equal(samples[c].astype("float64").to_numpy(), ref[c].astype("float64").to_numpy(), c)
    # and the features columns, as --features writes them
    cli("preprocess", campaign, "--features", "--out", tmp_path / "f.csv")
    ss.preprocess(campaign, features=True, out=tmp_path / "pyf.csv")
    assert (tmp_path / "pyf.csv").read_bytes() == (tmp_path / "f.csv").read_bytes()


def test_preprocess_of_recordings_in_memory_equals_the_files(campaign, samples):
    recs = [ss.read_recording(p) for p in sorted(campaign.glob("ds*_*n.csv"))]
    mem = [ss.Recording.from_arrays(name=r.name, t_s=r.t_s, az_g=r.az_g, ax_g=r.ax_g, ay_g=r.ay_g,
                                    angle_deg=r.angle_deg, reference=r.reference) for r in recs]
    df = ss.preprocess(mem, vx=None, fz=None)
    # The manifest gave the data sets and the nominal condition; in memory they are the rig's
    # medians (vx, fz) and unknown (dataset): the windows and labels are the same.
    cols = [c for c in samples.columns if c[:3] in ("ax_", "ay_", "az_")] + ["t_s", "omega_rad_s", "slip", "fx_n"]
    np.testing.assert_array_equal(df[cols].to_numpy(), samples[cols].to_numpy())


def test_predictions_equal_the_clis_and_models_go_both_ways(campaign, samples, cli, tmp_path):
    s = tmp_path / "s.csv"
    cli("preprocess", campaign, "--out", s)
    # CLI-trained model, predicted from Python
    cli_model = tmp_path / "cli.json"
    cli("train", "--samples", s, "--model", "gbm", "--set", "trees=100", "--seed", 3, "--out", cli_model)
    cli("predict", "--model", cli_model, "--samples", s, "--out", tmp_path / "p.csv")
    ref = read_csv(tmp_path / "p.csv")["slip_pred"].to_numpy()
    np.testing.assert_array_equal(ss.load_model(cli_model).predict(samples), ref)
    np.testing.assert_array_equal(ss.load_model(cli_model).predict(s), ref)
    # Python-trained model with the same settings: the same predictions, and the CLI reads it
    m = ss.train(samples, model="gbm", seed=3, trees=100)
    assert m.report["steps"] == 100 and m.params["hyperparameters"]["trees"] == 100
    np.testing.assert_array_equal(m.predict(samples), ref)
    m.save(tmp_path / "py.json")
    cli("predict", "--model", tmp_path / "py.json", "--samples", s, "--out", tmp_path / "p2.csv")
    np.testing.assert_array_equal(read_csv(tmp_path / "p2.csv")["slip_pred"].to_numpy(), ref)
    # an ANN and an SVR too (scaled inputs and target)
    for model, sets in [("ann", ["stepmax=2000"]), ("svr", [])]:
        cm = tmp_path / f"{model}.json"
        cli("train", "--samples", s, "--model", model, *sum((["--set", x] for x in sets), []), "--out", cm)
        cli("predict", "--model", cm, "--samples", s, "--out", tmp_path / f"{model}.csv")
        kw = dict(x.split("=") for x in sets)
        py = ss.train(samples, model=model, **kw).predict(samples)
        np.testing.assert_array_equal(py, read_csv(tmp_path / f"{model}.csv")["slip_pred"].to_numpy())


def test_online_estimator_equals_the_clis_estimate(campaign, samples, cli, tmp_path):
    m = ss.train(samples, model="gbm", trees=50)
    m.save(tmp_path / "m.json")
    rec_path = campaign / "ds2_60kmh_4020n.csv"
    _, out, _ = cli("estimate", "--model", tmp_path / "m.json", rec_path)
    ref = pd.read_csv(__import__("io").StringIO(out), engine="python")
    oe = ss.OnlineEstimator(m)
    rec = ss.read_recording(rec_path)
    rows = []
    for a in range(0, len(rec), 4096):  # blocks of 4096 samples
        sl = slice(a, a + 4096)
        rows += oe.push(t_s=rec.t_s[sl], az_g=rec.az_g[sl], ax_g=rec.ax_g[sl], ay_g=rec.ay_g[sl],
                        angle_deg=rec.angle_deg[sl])
    rows += oe.finish()
    got = pd.DataFrame(rows)
    assert len(got) == len(ref)
    np.testing.assert_array_equal(got["revolution"].to_numpy(), ref["revolution"].to_numpy())
    np.testing.assert_array_equal(got["slip_pred"].to_numpy(), ref["slip_pred"].to_numpy())


def test_evaluate_equals_the_clis_table(samples, cli, tmp_path):
    s = tmp_path / "s.parquet"
    ss.write_samples(samples, s)
    df = ss.evaluate(samples, protocol="cv10", regressors=["gbm"], inputs=["az"], set={"trees": 50})
    cli("evaluate", "--samples", s, "--protocol", "cv10", "--regressor", "gbm", "--inputs", "az",
        "--set", "trees=50", "--out", tmp_path / "ev")
    ref = read_csv(tmp_path / "ev" / "cv10.csv")
    assert list(df.columns) == list(ref.columns)
    np.testing.assert_array_equal(df["nrms_pct"].to_numpy(), ref["nrms_pct"].to_numpy())


def test_inspect_and_convert(campaign, cli, tmp_path):
    path = campaign / "ds1_60kmh_4020n.csv"
    info = ss.inspect(path)
    _, out, _ = cli("inspect", path, "--json")
    assert info == __import__("json").loads(out)
    runs = ss.convert(campaign, tmp_path / "ds/")
    assert len(runs) == 3 and runs["rows"].sum() > 0
    cli("convert", campaign, "--out", str(tmp_path / "cli_ds") + "/")
    ours = sorted(p.relative_to(tmp_path / "ds") for p in (tmp_path / "ds").rglob("*.parquet"))
    theirs = sorted(p.relative_to(tmp_path / "cli_ds") for p in (tmp_path / "cli_ds").rglob("*.parquet"))
    assert ours == theirs
    for p in ours:
        assert (tmp_path / "ds" / p).read_bytes() == (tmp_path / "cli_ds" / p).read_bytes()


def test_the_belt_friction_column_goes_both_ways(samples, tmp_path):
    # A rig that reports the belt's friction gives the samples a mu column (issue 20); the
    # DataFrame carries it to the file and back, and a value that is no friction level is refused.
    df = samples.copy()
    df["mu"] = np.where(np.arange(len(df)) % 2 == 0, 1.0, 0.6)
    df.attrs = samples.attrs
    path = tmp_path / "mu.csv"
    ss.write_samples(df, path)
    back = ss.read_samples(path)
    np.testing.assert_array_equal(back["mu"].to_numpy(), df["mu"].to_numpy())
    assert "mu" not in ss.read_samples(_written(samples, tmp_path / "dry.csv")).columns
    df.loc[df.index[3], "mu"] = -0.6
    with pytest.raises(ss.SamplesError, match="row 4, column mu"):
        ss.write_samples(df, tmp_path / "bad.csv")


def _written(df, path):
    ss.write_samples(df, path)
    return path
