"""``--dry-run`` of ``train`` and ``sweep`` (issue 18, item 3): every check a real run makes
before it writes, the resolved configuration printed, and nothing written: no run
directory, no lock file, no file of an existing run touched."""
import hashlib
import os
import re
import socket

import pytest

import tests.toy_envs  # noqa: F401  (registers ToyVec-v0)
from dylam_np.runs import options, run_config as cli
from dylam_np.experiments import sweep
from dylam_np.runs import train as train_cli
from dylam_np.runs.locking import SHIPPED, DirLock
from dylam_np.core.nn import save_state
from tests.test_run_dir import _soccer_config as _config

TOY = ["--env", "tests.toy_envs:ToyVec-v0", "--total-steps", "600"]


def tree(path):
    """Every file and directory under ``path`` with its size and content hash."""
    found = {}
    for top, dirs, files in os.walk(path):
        for name in dirs:
            found[os.path.relpath(os.path.join(top, name), path)] = "dir"
        for name in files:
            p = os.path.join(top, name)
            with open(p, "rb") as f:
                found[os.path.relpath(p, path)] = hashlib.sha256(f.read()).hexdigest()
    return found


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A finished 600-step run of the toy environment."""
    out = str(tmp_path_factory.mktemp("runs") / "toy")
    assert train_cli.main(TOY + ["--out", out, "--quiet"]) == 0
    return out


def dry(argv, capsys, main=train_cli.main):
    code = main(list(argv) + ["--dry-run"])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# --------------------------------------------------------------------------- train

def test_train_lunar_dry_run_prints_the_configuration_and_writes_nothing(tmp_path, capsys,
                                                                         monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = dry(["lunar"], capsys)
    assert code == 0 and err == "", err
    assert os.listdir(tmp_path) == []  # no runs/, no run directory, no lock file
    for line in ("preset       lunar: the main job", "algorithm    ppo, weighting dylam",
                 "seed         1", "steps        2,000,000",
                 "output       runs/LunarLanderStrat-v0__ppo__dylam__1 (would be created)",
                 "  tau 0 (Table 3: 0.995; errata 39)",
                 "  floor 0.02 (the thesis has no floor; errata 37)",
                 "  adv_norm component (thesis: weighted, as errata 7 reads it; errata 38)"):
        assert line in out, out
    code, out, _ = dry(["lunar-thesis", "--seed", "3"], capsys)
    assert code == 0 and "no departure from the thesis (Table 3)" in out
    # its own directory: named by what differs from lunar's settings, never lunar's own
    assert "seed         3" in out and "__dylam__tau0.995__floor0__hp-" in out and "__3 " in out
    code, out, _ = dry(["soccer"], capsys)
    for line in ("  tau 0 (Table 2: 0.99999; errata 22)",
                 "  sigma_decay_every 300 (Table 2: 3000; errata 20)",
                 "  actor_hidden 128,128 (Table 2: 256,256,512,512,256; errata 19)",
                 "  env_steps_per_update 4 (Table 2: 20; errata 31)"):
        assert line in out, out
    code, out, _ = dry(["lunar", "--queue-len", "1", "--set", "ent_coef=0.02"], capsys)
    assert "  queue_len 1 (Table 3: 10; set on the command line)" in out
    assert "  ent_coef 0.02 (Table 3: 0.01; set on the command line)" in out
    code, out, _ = dry(["lunar-thesis", "--ranges", "auto"], capsys)
    assert "  ranges auto (beyond the thesis, whose ranges are in Section 5.1.2; errata 35)" in out
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("argv, other", [
    (["lunar", "--floor", "0", "--adv-norm", "weighted", "--tau", "0.995"], ["lunar-thesis"]),
    (["lunar-thesis", "--adv-norm", "component", "--floor", "0.02", "--tau", "0"], ["lunar"]),
])
def test_the_documented_equivalences_of_lunar_and_lunar_thesis(argv, other, tmp_path, capsys,
                                                               monkeypatch):
    """README: lunar without its three levers is lunar-thesis; docs/lunar_study.md: lunar
    is lunar-thesis with them. The resolved configurations are equal, key for key."""
    monkeypatch.chdir(tmp_path)
    parse = lambda a: cli.resolve_config(options.train_parser().parse_args(a))  # noqa: E731
    assert parse(argv) == parse(other)
    body = lambda a: dry(a, capsys)[1].split("\n", 2)[2]  # noqa: E731  (after the preset line)
    assert body(argv) == body(other)


def test_a_dry_run_of_a_resume_checks_every_file_and_changes_none(tiny_run, capsys):
    before = tree(tiny_run)
    code, out, err = dry(["--resume", tiny_run, "--total-steps", "1200"], capsys)
    assert code == 0, err
    assert f"resume       {tiny_run}: finished at step" in out and "continues to 1,200" in out
    assert "preset       none" not in out and "thesis       not an environment" in out
    assert tree(tiny_run) == before
    with open(os.path.join(tiny_run, "metrics.csv"), "rb") as f:
        metrics = f.read()
    try:  # a damaged file is refused as the real --resume refuses it
        with open(os.path.join(tiny_run, "metrics.csv"), "ab") as f:
            f.write(b"1,2\n")
        damaged = tree(tiny_run)
        for argv in (["--resume", tiny_run], ["--resume", tiny_run, "--dry-run"]):
            assert train_cli.main(argv) == 2
            assert "metrics.csv" in capsys.readouterr().err
        assert tree(tiny_run) == damaged
    finally:
        with open(os.path.join(tiny_run, "metrics.csv"), "wb") as f:
            f.write(metrics)


def _refusals(tmp_path, tiny_run):
    """(argv, what the one line says): bad run directories, each refused by a real run."""
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    half = tmp_path / "half"  # a run's files but no checkpoint
    _config(str(half), 600)
    return [
        (TOY + ["--out", tiny_run], "already holds a run"),
        (TOY + ["--out", str(half)], "but no checkpoint.npz to resume from"),
        (TOY + ["--out", str(a_file / "x")], "cannot write the run directory"),
        (TOY + ["--out", os.path.join(SHIPPED, "new")], "is inside the shipped data"),
        (["--resume", os.path.join(SHIPPED, "ppo_lunar", "dylam__1")], "--resume"),
        (["--resume", str(tmp_path / "nothing")], "no checkpoint.npz"),
    ]


def test_dry_run_refuses_what_a_real_run_refuses_with_the_same_line(tmp_path, tiny_run, capsys):
    for argv, says in _refusals(tmp_path, tiny_run):
        before = tree(tmp_path), tree(tiny_run)
        real = train_cli.main(argv), capsys.readouterr()
        dried = train_cli.main(argv + ["--dry-run"]), capsys.readouterr()
        assert real[0] == dried[0] == 2, (argv, real, dried)
        assert real[1].err == dried[1].err and says in dried[1].err, (argv, dried[1].err)
        assert dried[1].out == "" and dried[1].err.count("\n") == 1
        assert (tree(tmp_path), tree(tiny_run)) == before, argv


def test_dry_run_refuses_a_locked_directory_and_leaves_the_lock_alone(tmp_path, capsys,
                                                                      monkeypatch):
    monkeypatch.chdir(tmp_path)
    default = os.path.join("runs", "ToyVec-v0__ppo__dylam__1")
    for out in (str(tmp_path / "busy"), default):
        lock = DirLock(out).acquire()
        try:
            before = tree(tmp_path)
            argv = TOY + (["--out", out] if out != default else [])
            code, stdout, err = dry(argv, capsys)
            assert code == 2 and stdout == "" and "is being written by process" in err, err
            assert tree(tmp_path) == before
        finally:
            lock.release()
        assert dry(TOY + ["--out", out], capsys)[0] == 0  # free again


# --------------------------------------------------------------------------- sweep

def _finished(run_dir, steps, total, **config):
    _config(run_dir, total, seed=int(run_dir[-1]), env="dylam/VSSStrat-v0", **config)
    for name in ("metrics.csv", "weights.csv", "losses.csv"):  # every run has its tables
        with open(os.path.join(run_dir, name), "w") as f:
            f.write(f"step,x\r\n{steps},0.5\r\n")
    save_state(os.path.join(run_dir, "checkpoint.npz"), {"global_step": steps})


def test_sweep_dry_run_says_what_the_runner_would_do_with_each_run(tmp_path, capsys):
    out = tmp_path / "sweep"
    static = dict(weighting="static", weights=[0.25] * 4)
    _finished(str(out / "Balanced__1"), 1000, 1000, **static)      # done: skipped
    _finished(str(out / "Balanced__2"), 1000, 1000, **static)      # extended to 2000 below
    _finished(str(out / "Move_null__1"), 1000, 1000, **static)     # another run: fails
    _finished(str(out / "DyLam__1"), 500, 1000, weighting="dylam")  # interrupted: resumed
    _config(str(out / "DyLam__2"), 1000, weighting="dylam", seed=2)  # broken: started again
    before = tree(tmp_path)
    argv = ["soccer-grid", "--only", "Balanced,Move_null,DyLam", "--seeds", "3",
            "--total-steps", "1000", "--out", str(out)]
    code, stdout, err = dry(argv, capsys, sweep.main)
    assert tree(tmp_path) == before
    assert code == 1 and err == "", err  # one run would fail, as the real sweep's exit 1
    assert stdout.startswith("dry run of sweep soccer-grid: 3 experiments x 3 seeds (seeds 1-3) = 9 runs")
    expect = [r"Balanced__1 +skipped +\(finished: 1,000/1,000 steps\)",
              r"Move_null__1 +FAILED .* holds another run \(weights",
              r"DyLam__1 +resumed +at step 500 of 1,000",
              r"DyLam__2 +started .*first removes the files in .*DyLam__2",
              r"Balanced__3 +started +\(1,000 steps\)",
              r"\$ \S+ -m dylam_np.train --resume \S+DyLam__1 --quiet\n",
              r"\$ \S+ -m dylam_np.train soccer --weighting static --weights 0.25,0.25,0.25,0.25 "
              r"--seed 3 --total-steps 1000 --quiet --out \S+Balanced__3"]
    for pattern in expect:
        assert re.search(pattern, stdout), (pattern, stdout)
    assert stdout.rstrip().endswith("9 runs: 1 would fail")

    code, stdout, _ = dry(argv[:-1] + [str(tmp_path / "new")], capsys, sweep.main)
    assert code == 0 and stdout.rstrip().endswith("9 runs: valid")
    assert not (tmp_path / "new").exists()
    code, stdout, _ = dry(argv[:5] + ["--total-steps", "2000", "--out", str(out)], capsys,
                          sweep.main)
    assert re.search(r"Balanced__2 +extended at step 1,000 of 2,000", stdout), stdout
    assert re.search(r"--resume \S+Balanced__2 --quiet --total-steps 2000", stdout)
    assert tree(tmp_path) == before


def test_sweep_dry_run_refuses_what_the_sweep_refuses(tmp_path, capsys):
    out = str(tmp_path / "sweep")
    base = ["soccer-tau", "--seeds", "1", "--out", out]
    cases = [(base + ["--address", "auto"], "--address is only used with --backend ray"),
             (base + ["--only", "Nope"], "--only: unknown experiment(s) Nope"),
             (["soccer-tau", "--out", os.path.join(SHIPPED, "x")], "inside the shipped data")]
    for argv, says in cases:
        code, stdout, err = dry(argv, capsys, sweep.main)
        assert code == 2 and stdout == "" and says in err and err.count("\n") == 1, err
    with DirLock(out):  # a sweep running in that directory
        before = tree(tmp_path)
        code, stdout, err = dry(base, capsys, sweep.main)
        assert code == 2 and "is being written by process" in err, err
        assert tree(tmp_path) == before
    with DirLock(os.path.join(out, "DyLam_tau0__1")):  # one run being written by someone
        code, stdout, err = dry(base, capsys, sweep.main)
        assert code == 1 and re.search(r"DyLam_tau0__1 +FAILED .*being written", stdout)


def test_sweep_dry_run_with_ray_probes_the_address_and_starts_nothing(tmp_path, capsys):
    pytest.importorskip("ray")
    base = ["soccer-tau", "--seeds", "1", "--out", str(tmp_path / "s"), "--backend", "ray"]
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        port = listener.getsockname()[1]
        code, stdout, err = dry(base + ["--address", f"127.0.0.1:{port}"], capsys, sweep.main)
    assert code == 0, err
    assert f"on the cluster at 127.0.0.1:{port}" in stdout
    code, _, err = dry(base + ["--address", f"127.0.0.1:{port}"], capsys, sweep.main)
    assert code == 2 and "no Ray cluster answers there" in err
    assert os.listdir(tmp_path) == []
