"""Summaries of run directories (dylam_np/experiments/summaries.py), checked against direct
computations on a fabricated run."""
import json
import os

import numpy as np
import pytest

from dylam_np.experiments import measures, summaries as run_summary
from dylam_np.runs.errors import UsageError
from dylam_np.runs.run_dir import load_csv
from dylam_np.runs.run_writer import RunWriter


def _run(path, n_episodes=400, n_iters=300):
    rng = np.random.default_rng(7)
    run = RunWriter(str(path), {"seed": 3, "out": str(path), "env": "dylam/Toy-v0",
                                "weighting": "dylam"}, ["a", "b"],
                    ["policy_loss", "value_loss"], success_key="landed")
    for k in range(n_episodes):
        run.log_episode({"step": 10 * (k + 1), "original_return": float(k + rng.normal()),
                         "returns": rng.normal(size=2), "length": int(rng.integers(5, 50)),
                         "success": float(rng.random() < k / n_episodes)})
    for k in range(n_iters):
        run.log_weights(13 * (k + 1), rng.dirichlet([1.0, 1.0]))
        run.log_losses(13 * (k + 1), {"policy_loss": float(rng.normal()), "value_loss": np.nan
                                      if k < 5 else float(rng.random())})
    run.close()
    return str(path)


def test_summary_equals_direct_computations(tmp_path):
    d = _run(tmp_path / "run__1")
    out = run_summary.summarise_run(d, str(tmp_path / "data" / "run__1"), points=50, window=20,
                                    loss_window=10)
    raw_m, raw_w, raw_l = (load_csv(os.path.join(d, f)) for f in
                           ("metrics.csv", "weights.csv", "losses.csv"))
    m, w, lo = (load_csv(os.path.join(out, f)) for f in
                ("metrics.csv", "weights.csv", "losses.csv"))
    with open(os.path.join(out, "config.json")) as f:
        assert json.load(f) == {"seed": 3, "env": "dylam/Toy-v0", "weighting": "dylam"}  # no machine path
    # metrics: the mean of the last 20 episodes at each step, linear between episodes
    steps, ret = raw_m["step"], raw_m["original_return"]
    direct = np.array([ret[max(0, k - 19):k + 1].mean() for k in range(len(ret))])
    np.testing.assert_allclose(m["original_return"], np.interp(m["step"], steps, direct),
                               rtol=1e-6)
    assert len(m["step"]) <= 50 and m["step"][0] == steps[0] and m["step"][-1] == steps[-1]
    # weights: the update in force at each step
    for s, lam in zip(w["step"], w["lambda_a"]):
        assert lam == np.float64(f"{raw_w['lambda_a'][raw_w['step'] <= s][-1]:.7g}")
    # losses: the mean of the iterations since the previous point; NaN rows left out
    prev = -np.inf
    for k, s in enumerate(lo["step"]):
        sel = (raw_l["step"] > prev) & (raw_l["step"] <= s)
        vals = raw_l["value_loss"][sel]
        vals = vals[np.isfinite(vals)]
        if vals.size:
            np.testing.assert_allclose(lo["value_loss"][k], vals.mean(), rtol=1e-6)
        else:
            assert np.isnan(lo["value_loss"][k])
        prev = s
    # the rolling std of the policy loss: the window of 10 iterations ending at each step
    pl, ps = raw_l["policy_loss"], raw_l["step"]
    for s, got in zip(lo["step"], lo["policy_loss_rolling_std"]):
        if s < ps[9]:
            assert np.isnan(got)
        elif s in ps:
            k = int(np.flatnonzero(ps == s)[0])
            np.testing.assert_allclose(got, np.std(pl[k - 9:k + 1], ddof=1), rtol=1e-6)
    assert sum(os.path.getsize(os.path.join(out, f)) for f in os.listdir(out)) < 20_000


def test_command_line(tmp_path, capsys):
    d = _run(tmp_path / "dylam__2", n_episodes=50, n_iters=20)
    assert run_summary.main(["--out", str(tmp_path / "data"), d]) == 0
    assert os.path.isfile(tmp_path / "data" / "dylam__2" / "metrics.csv")
    assert "dylam__2" in capsys.readouterr().out
    assert run_summary.main(["--out", str(tmp_path / "data"), str(tmp_path)]) == 2


def test_facts_hold_each_components_final_mean_and_the_success_rates_first_reaches(tmp_path):
    d = _run(tmp_path / "run__1")
    assert run_summary.main(["--out", str(tmp_path / "data"), "--facts", d]) == 0
    with open(tmp_path / "data" / "run__1" / "facts.json") as f:
        facts = json.load(f)
    raw = load_csv(os.path.join(d, "metrics.csv"))
    for name in ("a", "b"):
        np.testing.assert_allclose(facts["final_components"][name],
                                   raw[f"return_{name}"][-100:].mean(), rtol=1e-12)
    landed, steps = raw["landed"], raw["step"]
    np.testing.assert_allclose(facts["auc_success"], landed.mean(), rtol=1e-12)
    for t in measures.SUCCESS_TARGETS:
        means = [landed[k - 99:k + 1].mean() for k in range(99, landed.size)]
        hit = [steps[k + 99] for k, v in enumerate(means) if v >= t]
        assert facts["first_success"][f"{t:g}"] == (int(hit[0]) if hit else None)
    assert facts["first_reach"] == {}


@pytest.mark.parametrize("target", ["nan", "inf", "-inf", "NaN"])
def test_a_target_that_is_not_a_finite_number_is_refused_as_compare_refuses_it(tmp_path, capsys,
                                                                              target):
    d = _run(tmp_path / "run__1")
    out = tmp_path / "data"
    assert run_summary.main(["--out", str(out), f"--target={target}", d]) == 2
    err = capsys.readouterr().err
    assert err == ("python -m dylam_np.run_summary: error: --target must be a finite number, "
                   f"got {float(target)}\n")
    assert not out.exists()
    metrics = load_csv(os.path.join(d, "metrics.csv"))  # the library function too
    with pytest.raises(UsageError, match=r"^--target must be a finite number, got nan$"):
        run_summary.facts(d, metrics, targets=[200.0, float("nan")])
