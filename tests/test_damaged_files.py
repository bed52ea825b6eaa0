"""Damaged or foreign files of a run directory (issue 17, items 5 and 8): every reader and
command refuses them with one line naming the file, exit code 2, and changes nothing.

Real run directories are made once per module by the real command line (a PPO Lunar Lander
run with a best.npz, a DDPG soccer run named as the sweep names it, and runs of another
architecture and seed whose checkpoints are "another run's"); each test copies one, damages
one file and runs the real ``main(argv)``, then checks the exit code, that stderr is one
line ``PROG: error: ...`` naming the file, and that every file is byte for byte as before.
"""
import hashlib
import json
import os
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from dylam_np.runs import run_config as cli, evaluate, run_dir
from tests.execute_script import load as load_execute_script
from dylam_np.experiments import summaries as run_summary, sweep
from dylam_np.figures import thesis as thesis_figures
from dylam_np.runs import train
from dylam_np.experiments.sweeps import SWEEPS
from dylam_np.core.nn import load_state, save_state

ROOT = Path(__file__).resolve().parents[1]
EVALUATE, SUMMARY = "python -m dylam_np.evaluate", "python -m dylam_np.run_summary"
FIGURES, EXECUTE = "python -m dylam_np.thesis_figures", "python notebooks/execute.py"
BALANCED = ["--weighting", "static", "--weights", "0.25,0.25,0.25,0.25", "--seed", "1"]
SOCCER = ["soccer", "--total-steps", "2000", "--set", "learning_starts=256", "--set",
          "batch_size=64", "--set", "vector_steps_per_iteration=10", "--quiet"]


def _train(out, *argv):
    assert train.main([*argv, "--out", str(out)]) == 0
    return str(out)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The real runs every test copies (about 8 s of training in all)."""
    base = tmp_path_factory.mktemp("runs")
    lunar = ["lunar", "--set", "num_steps=128", "--quiet"]
    made = {
        # 12k steps: more than 100 episodes, so a best.npz
        "lunar": _train(base / "lunar", *lunar, "--total-steps", "12288", "--set",
                        "update_epochs=1"),
        "soccer": _train(base / "sweep" / "Balanced__1", *SOCCER, *BALANCED),
        "lunar_other": _train(base / "lunar_other", *lunar, "--total-steps", "512", "--set",
                              "hidden=32,32"),
        "soccer_other": _train(base / "soccer_other", *SOCCER[:2], "400", *SOCCER[3:],
                               "--set", "actor_hidden=64,64", *BALANCED),
        "soccer_seed2": _train(base / "soccer_seed2", *SOCCER[:2], "400", *SOCCER[3:],
                               *BALANCED[:-1], "2"),
        "lunar_seed2": _train(base / "lunar_seed2", *lunar, "--total-steps", "512", "--seed", "2"),
    }
    assert os.path.isfile(os.path.join(made["lunar"], run_dir.BEST))
    for name in ("lunar", "soccer"):
        for table in (run_dir.METRICS, run_dir.WEIGHTS, run_dir.LOSSES):
            assert run_dir.read_table(made[name], table)["step"].size >= 3, (name, table)
    return made


def hashes(*dirs):
    """SHA-256 of every file under ``dirs``, by path."""
    out = {}
    for d in dirs:
        for parent, _, files in os.walk(d):
            for name in files:
                path = os.path.join(parent, name)
                with open(path, "rb") as f:
                    out[path] = hashlib.sha256(f.read()).hexdigest()
    return out


def copy_run(runs, which, tmp_path, name=None):
    target = tmp_path / (name or os.path.basename(runs[which]))
    shutil.copytree(runs[which], target)
    return str(target)


def assert_refused(code, capsys, prog, names, before, *dirs):
    """Exit code 2, stderr one line ``prog: error:`` naming each of ``names``, stdout
    empty, and every file under ``dirs`` as it was (``before``: ``hashes(*dirs)``)."""
    captured = capsys.readouterr()
    assert code == 2, captured.out + captured.err
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"{prog}: error: "), lines[0]
    for name in names:
        assert str(name) in lines[0], (name, lines[0])
    assert hashes(*dirs) == before
    return lines[0]


# --------------------------------------------------------------------------- the damage

def _bytes(path, data):
    with open(path, "wb") as f:
        f.write(data)


def _read(path):
    with open(path, "rb") as f:
        return f.read()


def _save_actor(path, source):
    """A ``best.npz`` holding ``source``'s checkpoint actor."""
    save_state(path, {"actor": load_state(source, {"actor"})["actor"], "step": 1,
                      "mean_return": 0.0})


def damage_npz(path, kind, runs, which):
    """Damage the ``checkpoint.npz`` or ``best.npz`` at ``path`` of a run of ``which``."""
    other = {"lunar": "soccer", "soccer": "lunar"}[which]
    if kind == "truncated":
        _bytes(path, _read(path)[:len(_read(path)) // 2])
    elif kind == "empty":
        _bytes(path, b"")
    elif kind == "random bytes":
        _bytes(path, np.random.default_rng(0).bytes(4096))
    elif kind == "foreign keys":
        np.savez(path, weights=np.zeros(3), bias=np.ones(2))  # a .npz, not save_state's
    elif kind in ("another env's", "another run's", "another seed's"):
        source = {"another env's": other, "another run's": f"{which}_other",
                  "another seed's": f"{which}_seed2"}[kind]
        checkpoint = os.path.join(runs[source], run_dir.CHECKPOINT)
        if os.path.basename(path) == run_dir.BEST:
            _save_actor(path, checkpoint)
        else:
            shutil.copyfile(checkpoint, path)
    else:
        raise AssertionError(kind)


NPZ_DAMAGE = ["truncated", "empty", "random bytes", "foreign keys", "another env's",
              "another run's"]


def damage_json(path, kind):
    """Damage a ``config.json``; ``kind`` "missing KEY" drops KEY."""
    text = Path(path).read_text()
    config = json.loads(text)
    if kind == "not JSON":
        text = "{not json"
    elif kind == "truncated":
        text = text[:len(text) // 2]
    elif kind == "empty":
        text = ""
    elif kind == "not an object":
        text = "[1, 2, 3]"
    elif kind.startswith("missing "):
        del config[kind.split()[1]]
    elif kind == "wrong type":
        config["total_steps"] = "2000"
    elif kind == "wrong value":
        config["weighting"] = "greedy"
    elif kind == "tau out of range":
        config["tau"] = 1.5
    elif kind == "ranges of another length":
        config["ranges"] = [[0.0, 0.0], [1.0, 1.0]]
    elif kind == "unknown env":
        config["env"] = "dylam/Nope-v0"
    elif kind == "another env":
        config["env"] = {"dylam/VSSStrat-v0": "dylam/LunarLanderStrat-v0"}.get(
            config["env"], "dylam/VSSStrat-v0")
    elif kind == "inverted ranges":
        config["ranges"] = config["ranges"][::-1]
    elif kind == "unknown hyperparameter":
        config["algo_config"]["bogus"] = 1
    elif kind == "hyperparameter of another type":
        lr = "learning_rate" if "learning_rate" in config["algo_config"] else "actor_lr"
        config["algo_config"][lr] = "fast"
    elif kind == "negative seed":
        config["seed"] = -1
    else:
        raise AssertionError(kind)
    if kind in ("not JSON", "truncated", "empty", "not an object"):
        Path(path).write_text(text)
    else:
        Path(path).write_text(json.dumps(config, indent=2))


JSON_DAMAGE = ["not JSON", "truncated", "empty", "not an object", "wrong type", "wrong value",
               "tau out of range", "ranges of another length"]


def damage_csv(path, kind):
    """Damage a CSV of a run (``RunWriter``'s, rows ending in \\r\\n)."""
    lines = _read(path).decode().splitlines(keepends=True)
    k = len(lines) // 2  # a row in the middle
    cells = lines[k].rstrip("\r\n").split(",")
    end = lines[k][len(lines[k].rstrip("\r\n")):]
    if kind == "header changed":
        header = lines[0].rstrip("\r\n").split(",")
        lines[0] = ",".join(header[:-1] + [header[-1] + "_renamed"]) + "\r\n"
    elif kind == "non-number cell":
        lines[k] = ",".join(cells[:-1] + ["abc"]) + end
    elif kind == "short row":
        lines[k] = ",".join(cells[:-1]) + end
    elif kind == "long row":
        lines[k] = ",".join(cells + ["1"]) + end
    elif kind == "step going back":
        lines[k] = ",".join(["-1"] + cells[1:]) + end
    elif kind == "empty":
        lines = []
    elif kind == "random bytes":
        _bytes(path, np.random.default_rng(1).bytes(2048))
        return
    else:
        raise AssertionError(kind)
    _bytes(path, "".join(lines).encode())


CSV_DAMAGE = ["header changed", "non-number cell", "short row", "long row", "step going back",
              "empty", "random bytes"]
TABLES = [run_dir.METRICS, run_dir.WEIGHTS, run_dir.LOSSES]


# --------------------------------------------------------------------------- evaluate

@pytest.fixture
def no_episodes(monkeypatch):
    """Fail the test if evaluate plays an episode: every check comes before."""
    def play(*args, **kwargs):
        raise AssertionError("an episode was played")
    monkeypatch.setattr(evaluate, "evaluate", play)


@pytest.mark.parametrize("which", ["lunar", "soccer"])
@pytest.mark.parametrize("kind", NPZ_DAMAGE + ["another seed's"])
def test_evaluate_refuses_a_damaged_or_foreign_checkpoint(runs, tmp_path, capsys, no_episodes,
                                                          which, kind):
    d = copy_run(runs, which, tmp_path)
    path = os.path.join(d, run_dir.CHECKPOINT)
    damage_npz(path, kind, runs, which)
    before = hashes(d)
    assert_refused(evaluate.main([d, "--episodes", "1"]), capsys, EVALUATE, [path], before, d)


@pytest.mark.parametrize("kind", NPZ_DAMAGE)
def test_evaluate_refuses_a_damaged_or_foreign_best_npz(runs, tmp_path, capsys, no_episodes,
                                                        kind):
    d = copy_run(runs, "lunar", tmp_path)
    path = os.path.join(d, run_dir.BEST)
    damage_npz(path, kind, runs, "lunar")
    before = hashes(d)
    assert_refused(evaluate.main([d, "--episodes", "1", "--checkpoint", "best"]), capsys,
                   EVALUATE, [path], before, d)


EVALUATE_JSON = JSON_DAMAGE + ["missing env", "missing algo_config", "unknown env",
                               "another env", "inverted ranges", "unknown hyperparameter",
                               "hyperparameter of another type", "negative seed"]


@pytest.mark.parametrize("which", ["lunar", "soccer"])
@pytest.mark.parametrize("kind", EVALUATE_JSON)
def test_evaluate_refuses_a_damaged_config(runs, tmp_path, capsys, no_episodes, which, kind):
    d = copy_run(runs, which, tmp_path)
    path = os.path.join(d, run_dir.CONFIG)
    damage_json(path, kind)
    before = hashes(d)
    assert_refused(evaluate.main([d, "--episodes", "1"]), capsys, EVALUATE, [path], before, d)


@pytest.mark.parametrize("gif, why", [
    ("missing/one.gif", "missing"),
    ("", "is a directory"),               # the directory tmp_path itself
    ("one.png", "ending in .gif"),
    ("a_file/one.gif", "not a directory"),
])
def test_evaluate_checks_the_gif_path_before_playing_an_episode(runs, tmp_path, capsys,
                                                                 no_episodes, gif, why):
    d = copy_run(runs, "lunar", tmp_path / "runs")
    (tmp_path / "a_file").write_text("x")
    path = str(tmp_path / gif) if gif else str(tmp_path) + os.sep + "x.gif"
    if not gif:
        os.makedirs(path)
    before = hashes(tmp_path)
    line = assert_refused(evaluate.main([d, "--gif", path]), capsys, EVALUATE, [path], before,
                          tmp_path)
    assert why in line


def test_evaluate_of_the_undamaged_copies_runs(runs, tmp_path, capsys):
    """The runs the tests damage evaluate cleanly (and change nothing) when intact."""
    for which in ("lunar", "soccer"):
        d = copy_run(runs, which, tmp_path)
        before = hashes(d)
        assert evaluate.main([d, "--episodes", "1", "--policy", "greedy"]) == 0
        assert hashes(d) == before
    assert evaluate.main([copy_run(runs, "lunar", tmp_path, "best"), "--episodes", "1",
                          "--checkpoint", "best", "--policy", "greedy"]) == 0
    assert capsys.readouterr().err == ""


# --------------------------------------------------------------------------- run_summary

@pytest.mark.parametrize("table", TABLES)
@pytest.mark.parametrize("kind", CSV_DAMAGE)
def test_run_summary_refuses_a_damaged_csv_and_writes_nothing(runs, tmp_path, capsys, table,
                                                              kind):
    good = copy_run(runs, "lunar", tmp_path)  # summarised first: not written either
    d = copy_run(runs, "soccer", tmp_path)
    path = os.path.join(d, table)
    damage_csv(path, kind)
    before = hashes(tmp_path)
    out = tmp_path / "summaries"
    assert_refused(run_summary.main(["--out", str(out), good, d]), capsys, SUMMARY, [path],
                   before, tmp_path)
    assert not out.exists()


@pytest.mark.parametrize("kind", JSON_DAMAGE + ["missing out"])
def test_run_summary_refuses_a_damaged_config_and_writes_nothing(runs, tmp_path, capsys, kind):
    d = copy_run(runs, "lunar", tmp_path)
    path = os.path.join(d, run_dir.CONFIG)
    damage_json(path, kind)
    before = hashes(tmp_path)
    out = tmp_path / "summaries"
    assert_refused(run_summary.main(["--out", str(out), d]), capsys, SUMMARY, [path], before,
                   tmp_path)
    assert not out.exists()


def test_run_summary_refuses_two_runs_of_one_name_and_a_summary(runs, tmp_path, capsys):
    a = copy_run(runs, "lunar", tmp_path / "a", "dylam__1")
    b = copy_run(runs, "lunar", tmp_path / "b", "dylam__1")
    out = tmp_path / "summaries"
    before = hashes(tmp_path)
    assert_refused(run_summary.main(["--out", str(out), a, b]), capsys, SUMMARY, [a, b], before,
                   tmp_path)
    assert_refused(run_summary.main(["--out", str(tmp_path / "a"), a]), capsys, SUMMARY, [a],
                   before, tmp_path)  # the summary would be written over the run
    assert not out.exists()
    assert run_summary.main(["--out", str(out), a]) == 0  # once is fine
    capsys.readouterr()
    summary = str(out / "dylam__1")
    before = hashes(tmp_path)
    line = assert_refused(run_summary.main(["--out", str(tmp_path / "again"), summary]), capsys,
                          SUMMARY, [summary], before, tmp_path)
    assert "is a summary" in line
    # a summary directory that holds a run is not written over
    assert_refused(run_summary.main(["--out", str(tmp_path / "b"), a]), capsys, SUMMARY,
                   [os.path.join(str(tmp_path / "b"), "dylam__1")], before, tmp_path)


def test_run_summary_leaves_out_a_torn_last_line(runs, tmp_path, capsys):
    """The one thing readers tolerate: a last row without its newline (a run being written,
    or killed mid-row) is left out, and the summary is the run's without it."""
    d = copy_run(runs, "lunar", tmp_path)
    whole = run_summary.summarise(d)
    path = os.path.join(d, run_dir.METRICS)
    with open(path, "ab") as f:
        f.write(b"99999,12.5,1")
    assert run_dir.read_table(d, run_dir.METRICS)["step"].max() < 99999
    assert run_summary.summarise(d) == whole
    assert run_summary.main(["--out", str(tmp_path / "out"), d]) == 0
    assert capsys.readouterr().err == ""


# --------------------------------------------------------------------------- thesis_figures

def _sweep(runs, tmp_path, name="sweep"):
    """A sweep directory holding a copy of the soccer run, Balanced__1."""
    sweep_dir = tmp_path / name
    copy_run(runs, "soccer", sweep_dir)
    return str(sweep_dir)


@pytest.mark.parametrize("table", TABLES)
@pytest.mark.parametrize("kind", CSV_DAMAGE)
def test_thesis_figures_refuses_a_damaged_csv(runs, tmp_path, capsys, table, kind):
    sweep_dir = _sweep(runs, tmp_path)
    path = os.path.join(sweep_dir, "Balanced__1", table)
    damage_csv(path, kind)
    before = hashes(tmp_path)
    assert_refused(thesis_figures.main([sweep_dir]), capsys, FIGURES, [path], before, tmp_path)


@pytest.mark.parametrize("kind", JSON_DAMAGE + ["missing seed", "missing env"])
def test_thesis_figures_refuses_a_damaged_config(runs, tmp_path, capsys, kind):
    sweep_dir = _sweep(runs, tmp_path)
    path = os.path.join(sweep_dir, "Balanced__1", run_dir.CONFIG)
    damage_json(path, kind)
    before = hashes(tmp_path)
    assert_refused(thesis_figures.main([sweep_dir]), capsys, FIGURES, [path], before, tmp_path)


def _set(run, **settings):
    path = os.path.join(run, run_dir.CONFIG)
    config = json.loads(Path(path).read_text())
    for key, value in settings.items():
        config[key] = value
    Path(path).write_text(json.dumps(config))


def _foreign_sweeps(runs, tmp_path, case):
    """``(sweep dirs, runs to be named)`` of each way a sweep holds what is not its own."""
    sweep_dir = str(tmp_path / "sweep")
    if case == "Lunar Lander run named Balanced__1":
        bad = copy_run(runs, "lunar", tmp_path / "sweep", "Balanced__1")
        return [sweep_dir], [bad, "dylam/LunarLanderStrat-v0"]
    first = _sweep(runs, tmp_path)
    if case == "the same seed in two sweeps":
        second = _sweep(runs, tmp_path, "again")
        return [first, second], [os.path.join(second, "Balanced__1"), "seed 1 again"]
    if case == "one sweep given twice":
        return [first, first], ["seed 1 again", "the same directory"]
    if case == "seed 01 beside seed 1":
        bad = copy_run(runs, "soccer", tmp_path / "sweep", "Balanced__01")
        return [first], [bad, "seed 1 again"]
    if case == "Balanced's weights named Move_null":
        bad = copy_run(runs, "soccer", tmp_path / "sweep", "Move_null__1")
        return [first], [bad, "weights"]
    if case == "a seed of its name it is not":
        bad = copy_run(runs, "soccer", tmp_path / "sweep", "Balanced__2")
        return [first], [bad, "seed 1, expected 2"]
    if case == "another preset's hyperparameters":
        bad = copy_run(runs, "soccer", tmp_path / "sweep", "Balanced__2")
        config = json.loads(Path(bad, run_dir.CONFIG).read_text())
        _set(bad, seed=2, algo_config=dict(config["algo_config"], actor_lr=1e-4))
        return [first], [bad, "actor_lr"]
    if case == "DyLam's run named Balanced":
        bad = copy_run(runs, "soccer", tmp_path / "sweep", "DyLam__1")
        return [first], [bad, "weighting 'static'"]
    if case == "a summary":
        summaries = str(tmp_path / "data")
        assert run_summary.main(["--out", summaries, os.path.join(first, "Balanced__1")]) == 0
        shutil.rmtree(first)
        return [summaries], [os.path.join(summaries, "Balanced__1"), "summary"]
    raise AssertionError(case)


@pytest.mark.parametrize("case", [
    "Lunar Lander run named Balanced__1", "the same seed in two sweeps", "one sweep given twice",
    "seed 01 beside seed 1", "Balanced's weights named Move_null", "a seed of its name it is not",
    "another preset's hyperparameters", "DyLam's run named Balanced", "a summary"])
def test_thesis_figures_refuses_runs_that_are_not_its_figures(runs, tmp_path, capsys, case):
    sweep_dirs, named = _foreign_sweeps(runs, tmp_path, case)
    capsys.readouterr()
    before = hashes(tmp_path)
    assert_refused(thesis_figures.main(sweep_dirs), capsys, FIGURES, named, before, tmp_path)
    assert not any(os.path.exists(os.path.join(d, "figures")) for d in sweep_dirs)


def test_thesis_figures_draws_the_undamaged_sweep(runs, tmp_path, capsys):
    sweep_dir = _sweep(runs, tmp_path)
    before = hashes(os.path.join(sweep_dir, "Balanced__1"))
    assert thesis_figures.main([sweep_dir]) == 0
    assert "wrote" in capsys.readouterr().out
    assert os.path.isfile(os.path.join(sweep_dir, "figures", "fig07_balanced_components.png"))
    assert hashes(os.path.join(sweep_dir, "Balanced__1")) == before


# --------------------------------------------------------------------------- the sweep's table

def _table(run):
    job = sweep.Job(next(e for e in SWEEPS["soccer-grid"] if e.name == "Balanced"), 1, run, 2000)
    return sweep.summary_table([job])


@pytest.mark.parametrize("file, kind", [(run_dir.METRICS, k) for k in CSV_DAMAGE]
                         + [(run_dir.CONFIG, k) for k in JSON_DAMAGE]
                         + [(run_dir.CHECKPOINT, k) for k in NPZ_DAMAGE[:4]])
def test_sweep_summary_table_names_a_damaged_file(runs, tmp_path, file, kind):
    d = copy_run(runs, "soccer", tmp_path)
    intact = _table(d)
    assert intact[-1].split()[:2] == ["Balanced", "1/1"]
    path = os.path.join(d, file)
    {run_dir.METRICS: damage_csv, run_dir.CONFIG: damage_json}.get(
        file, lambda p, k: damage_npz(p, k, runs, "soccer"))(path, kind)
    before = hashes(d)
    lines = _table(d)
    assert len(lines) == len(intact) + 1 and path in lines[-1] and "left out" in lines[-1]
    assert "\n" not in lines[-1]
    assert hashes(d) == before


# --------------------------------------------------------------------------- the readers

def _damage(runs, d, file, kind):
    path = os.path.join(d, file)
    if file.endswith(".npz"):
        damage_npz(path, kind, runs, "lunar")
    elif file == run_dir.CONFIG:
        damage_json(path, kind)
    elif file == run_dir.INVOCATIONS:
        text = {"not JSON": '{"a": 1}\n{not json}\n', "not an object": '{"a": 1}\n[1]\n'}[kind]
        Path(path).write_text(text)
    else:
        damage_csv(path, kind)
    return path


READER_CASES = ([(f, k) for f in (run_dir.CHECKPOINT, run_dir.BEST) for k in NPZ_DAMAGE[:4]]
                + [(run_dir.CONFIG, k) for k in JSON_DAMAGE + ["missing total_steps"]]
                + [(f, k) for f in TABLES for k in CSV_DAMAGE]
                + [(run_dir.INVOCATIONS, k) for k in ("not JSON", "not an object")])


@pytest.mark.parametrize("file, kind", READER_CASES)
def test_readers_raise_damaged_run_file_with_one_line_naming_it(runs, tmp_path, file, kind):
    """What train --resume gets: ``check_run`` (every reader) raises ``DamagedRunFile``, a
    ValueError, whose message is one line starting with the damaged file's path."""
    d = copy_run(runs, "lunar", tmp_path)
    assert run_dir.check_run(d)["env"] == "dylam/LunarLanderStrat-v0"
    path = _damage(runs, d, file, kind)
    before = hashes(d)
    with pytest.raises(run_dir.DamagedRunFile) as err:
        run_dir.check_run(d)
    message = str(err.value)
    assert message.startswith(path + ": ") and "\n" not in message and err.value.path == path
    assert isinstance(err.value, ValueError) and isinstance(err.value, run_dir.NotARunDirectory)
    if file == run_dir.CONFIG and not kind.startswith("missing"):
        # what every command reading config.json through runs/run_config.py then says
        with pytest.raises(cli.UsageError, match="^" + re.escape(path)):
            cli.load_run_config(d)
    assert hashes(d) == before


@pytest.mark.parametrize("file", [run_dir.CHECKPOINT, run_dir.BEST])
def test_the_step_readers_name_a_truncated_file(runs, tmp_path, file):
    d = copy_run(runs, "lunar", tmp_path)
    path = _damage(runs, d, file, "truncated")
    read = run_dir.run_state if file == run_dir.CHECKPOINT else run_dir.best_so_far
    with pytest.raises(run_dir.DamagedRunFile, match="^" + re.escape(path)):
        read(d)


def test_a_torn_last_line_is_left_out_by_every_line_reader(runs, tmp_path):
    d = copy_run(runs, "lunar", tmp_path)
    tables = {name: run_dir.read_table(d, name) for name in TABLES}
    run_dir.append_invocation(d, {"action": "started"})
    for name in TABLES:
        with open(os.path.join(d, name), "ab") as f:
            f.write(b"1")  # the first byte of a row: a kill, mid-write
        torn = run_dir.read_table(d, name)
        assert all(np.array_equal(torn[k], tables[name][k], equal_nan=True) for k in torn)
    with open(os.path.join(d, run_dir.INVOCATIONS), "a") as f:
        f.write('{"action": "resu')
    assert run_dir.read_invocations(d) == [{"action": "started"}]
    run_dir.check_run(d)


# --------------------------------------------------------------------------- load_state_dict

def _agent(runs, which):
    config = run_dir.read_config(runs[which], run_dir.RUN_KEYS)
    return cli.build_agent(config)


def _flat(state, prefix=""):
    out = {}
    for key, value in state.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}/"))
        else:
            out[prefix + key] = np.array(value, copy=True) if isinstance(value, np.ndarray) \
                else json.dumps(value)
    return out


def _same(a, b):
    """Bit for bit (NaN too)."""
    def key(v):
        return (v.shape, v.dtype.str, v.tobytes()) if isinstance(v, np.ndarray) else v
    return a.keys() == b.keys() and all(key(a[k]) == key(b[k]) for k in a)


def _break(state, where, how):
    """A copy of ``state`` with the entry at ``where`` (a "/" path) removed or reshaped."""
    state = json.loads(json.dumps(state, default=lambda a: {"__array__": a.tolist(),
                                                             "dtype": str(a.dtype)}),
                       object_hook=lambda d: np.array(d["__array__"], dtype=d["dtype"])
                       if "__array__" in d else d)
    *parents, leaf = where.split("/")
    node = state
    for p in parents:
        node = node[p]
    if how == "missing":
        del node[leaf]
    elif how == "reshaped":
        node[leaf] = np.zeros(tuple(n + 1 for n in np.shape(node[leaf])) or (2,))
    else:
        node[leaf] = {"state": "bogus"}
    return state


AGENT_CASES = {
    "lunar": [("actor/0.W", "reshaped"), ("critic/2.b", "reshaped"), ("critic", "missing"),
              ("optimizer/m/0", "reshaped"), ("optimizer/t", "missing"),
              ("weighting/queue", "reshaped"), ("weighting/r_bar", "reshaped"),
              ("act_rng", "bogus"), ("batch_rng", "missing"), ("iteration", "missing")],
    "soccer": [("critic_target/0.W", "reshaped"), ("actor_opt/v/0", "reshaped"),
               ("noise/x", "reshaped"), ("noise/rng", "bogus"), ("replay/obs", "reshaped"),
               ("replay/size", "reshaped"), ("weighting/weights", "reshaped"),
               ("counters/n_updates", "missing"), ("replay_rng", "bogus"),
               ("global_step", "missing")],
}


@pytest.mark.parametrize("which, where, how", [(w, *c) for w, cases in AGENT_CASES.items()
                                               for c in cases])
def test_load_state_dict_checks_everything_before_assigning_anything(runs, which, where, how):
    agent = _agent(runs, which)
    before = _flat(agent.state_dict())
    state = _break(load_state(os.path.join(runs[which], run_dir.CHECKPOINT)), where, how)
    with pytest.raises(ValueError) as err:
        agent.load_state_dict(state)
    assert where.split("/")[0] in str(err.value) and "\n" not in str(err.value)
    assert _same(_flat(agent.state_dict()), before)  # nothing of it was loaded


@pytest.mark.parametrize("which, source", [("lunar", "soccer"), ("soccer", "lunar"),
                                           ("lunar", "lunar_other"),
                                           ("soccer", "soccer_other"),
                                           ("soccer", "soccer_seed2")])
def test_load_state_dict_refuses_another_runs_checkpoint_whole(runs, which, source):
    agent = _agent(runs, which)
    before = _flat(agent.state_dict())
    with pytest.raises(ValueError) as err:
        agent.load_state_dict(load_state(os.path.join(runs[source], run_dir.CHECKPOINT)))
    assert "\n" not in str(err.value)
    assert _same(_flat(agent.state_dict()), before)
    agent.load_state_dict(load_state(os.path.join(runs[which], run_dir.CHECKPOINT)))  # its own


# --------------------------------------------------------------------------- notebooks/execute.py

def _execute():
    return load_execute_script("notebook_execute_damaged")


def _notebook(tmp_path, kind):
    path = tmp_path / "bad.ipynb"
    good = (ROOT / "notebooks" / "ch6_final_considerations.ipynb").read_text()
    nb = json.loads(good)
    if kind == "truncated":
        text = good[:len(good) // 2]
    elif kind == "empty":
        text = ""
    elif kind == "not an object":
        text = "[]"
    elif kind == "no nbformat":
        text = "{}"
    elif kind == "a cell without source":
        del nb["cells"][0]["source"]
        text = json.dumps(nb)
    elif kind == "cells not a list":
        nb["cells"] = 3
        text = json.dumps(nb)
    else:
        raise AssertionError(kind)
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("kind", ["truncated", "empty", "not an object", "no nbformat",
                                  "a cell without source", "cells not a list"])
@pytest.mark.parametrize("check", [True, False])
def test_execute_refuses_a_damaged_notebook_before_running_any(tmp_path, capsys, kind, check):
    bad = _notebook(tmp_path, kind)
    notebooks = str(ROOT / "notebooks")
    before = hashes(tmp_path, notebooks)
    argv = ["ch6", bad] + (["--check"] if check else [])  # ch6 first: it is not run either
    assert_refused(_execute().main(argv), capsys, EXECUTE, [bad], before, tmp_path, notebooks)


@pytest.mark.parametrize("argv, named", [
    (["ch9"], "'ch9'"), (["--bogus"], "--bogus"), (["--timeout", "0", "ch6"], "--timeout"),
    (["--timeout", "nan", "ch6"], "--timeout"), (["--timeout", "x"], "--timeout"),
    (["nope/ch6.ipynb"], "nope/ch6.ipynb")])
def test_execute_refuses_a_bad_argument_with_one_line(capsys, argv, named):
    notebooks = str(ROOT / "notebooks")
    before = hashes(notebooks)
    assert_refused(_execute().main(argv), capsys, EXECUTE, [named], before, notebooks)


def test_execute_check_of_the_committed_notebooks_still_works(capsys):
    assert _execute().main(["--check", "ch6", "ch6"]) == 0
    out = capsys.readouterr().out
    assert out.count("ch6_final_considerations") == 1  # named twice, checked once


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))


# --------------------------------------------------------------------------- their writers

def test_run_summary_and_thesis_figures_are_one_writer_of_their_out(runs, tmp_path, capsys):
    """A second writer of a summary or figure directory is refused, naming the holder."""
    from dylam_np.runs.locking import DirLock
    sweep_dir = _sweep(runs, tmp_path)
    for prog, main, argv, out in (
            ("run_summary", run_summary.main, [os.path.join(sweep_dir, "Balanced__1")],
             str(tmp_path / "summaries")),
            ("thesis_figures", thesis_figures.main, [sweep_dir], str(tmp_path / "figures"))):
        with DirLock(out):  # another process's lock, as this process holds it on its own
            assert main([*argv, "--out", out]) == 2
        line = capsys.readouterr().err.strip()
        assert line.startswith(f"python -m dylam_np.{prog}: error: ") and "\n" not in line
        assert f"process {os.getpid()}" in line and repr(os.path.abspath(out)) in line
        assert os.listdir(out) == []  # nothing written, and the lock file gone with the lock


def test_run_summary_refuses_to_replace_a_summary_without_overwrite(runs, tmp_path, capsys):
    run = copy_run(runs, "lunar", tmp_path)
    out = str(tmp_path / "summaries")
    assert run_summary.main([run, "--out", out]) == 0
    before = hashes(os.path.join(out, os.path.basename(run)))
    assert run_summary.main([run, "--out", out]) == 2
    assert "already holds a summary; --overwrite replaces it" in capsys.readouterr().err
    assert hashes(os.path.join(out, os.path.basename(run))) == before
    assert run_summary.main([run, "--out", out, "--overwrite"]) == 0
    assert hashes(os.path.join(out, os.path.basename(run))) == before  # the same summary


def test_thesis_figures_never_writes_into_the_shipped_data(runs, tmp_path, capsys):
    sweep_dir = _sweep(runs, tmp_path)
    target = os.path.join(ROOT, "docs", "data", "figures_here")
    assert thesis_figures.main([sweep_dir, "--out", target]) == 2
    assert "shipped data" in capsys.readouterr().err
    assert not os.path.exists(target)


def test_the_fuzz_cases_that_used_to_slip_through(runs, tmp_path, capsys):
    """evaluate --seed -1 and --gif ''; run_summary --points 1 and a run missing a table;
    thesis_figures on a directory with no runs: each one line, exit 2, nothing written."""
    run = copy_run(runs, "lunar", tmp_path)
    before = hashes(run)
    for main, argv, says in (
            (evaluate.main, [run, "--seed", "-1"], "expected an integer >= 0, got '-1'"),
            (evaluate.main, [run, "--gif", ""], "--gif"),
            (run_summary.main, [run, "--out", str(tmp_path / "s"), "--points", "1"],
             "expected an integer >= 2, got '1'")):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and says in err, err
    assert hashes(run) == before and not (tmp_path / "s").exists()
    os.remove(os.path.join(run, run_dir.WEIGHTS))
    assert run_summary.main([run, "--out", str(tmp_path / "s")]) == 2
    assert "weights.csv: is missing" in capsys.readouterr().err
    os.makedirs(tmp_path / "empty")
    assert thesis_figures.main([str(tmp_path / "empty")]) == 2
    assert "no run directories" in capsys.readouterr().err
    assert not (tmp_path / "s").exists() and os.listdir(tmp_path / "empty") == []
