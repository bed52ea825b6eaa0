"""Fault injection through the real command line: two writers, SIGTERM, kill -9 and resume,
a torn CSV line, a damaged checkpoint or config, a full disk, a sweep killed under its runs,
foreign files. Each test asserts the exit code, the one line, and that the files already
written are byte-identical afterwards (or repaired as documented)."""
import errno
import hashlib
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from dylam_np.core import nn
from dylam_np.runs import train as train_cli
from dylam_np.core.nn import load_state
from dylam_np.runs.run_dir import checkpoint_step, history, load_csv, run_state

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TRAIN = [sys.executable, "-m", "dylam_np.train"]
SMALL = ["lunar", "--total-steps", "6000", "--checkpoint-every", "2048", "--quiet"]
LONG = ["lunar", "--total-steps", "2000000", "--checkpoint-every", "2048", "--quiet"]


def digest(directory):
    """Every file of a directory and its SHA-256 (the lock file excluded)."""
    out = {}
    for name in sorted(os.listdir(directory)):
        path = os.path.join(directory, name)
        if os.path.isfile(path) and name != ".lock":
            with open(path, "rb") as f:
                out[name] = hashlib.sha256(f.read()).hexdigest()
    return out


def one_error_line(err, prog="python -m dylam_np.train"):
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"{prog}: error: "), err
    assert "Traceback" not in err
    return lines[0]


def start(argv, **kwargs):
    return subprocess.Popen(TRAIN + argv, cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def wait_for(path, timeout=60):
    deadline = time.monotonic() + timeout
    while not os.path.exists(path):
        assert time.monotonic() < deadline, f"{path} never appeared"
        time.sleep(0.05)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A finished 6,000-step Lunar Lander run (checkpoints every 2,048 steps)."""
    out = str(tmp_path_factory.mktemp("runs") / "done")
    assert train_cli.main(SMALL + ["--out", out]) == 0
    return out


@pytest.fixture
def run(finished_run, tmp_path):
    """A copy of the finished run, to damage."""
    out = str(tmp_path / "run")
    shutil.copytree(finished_run, out)
    return out


# --------------------------------------------------------------------------- two writers

def test_a_second_writer_is_refused_naming_the_directory_and_the_pid(tmp_path, capsys):
    out = str(tmp_path / "run")
    proc = start(LONG + ["--out", out])
    try:
        wait_for(os.path.join(out, "checkpoint.npz"))
        proc.send_signal(signal.SIGSTOP)  # hold it still while we look
        before = digest(out)
        for argv in (SMALL + ["--out", out], ["--resume", out, "--quiet"]):
            assert train_cli.main(argv) == 2
            line = one_error_line(capsys.readouterr().err)
            assert repr(out) in line and f"process {proc.pid}" in line, line
        assert digest(out) == before
    finally:
        proc.send_signal(signal.SIGCONT)
        proc.kill()
        proc.wait()


def test_a_second_sweep_into_one_directory_is_refused(tmp_path):
    out = str(tmp_path / "sweep")
    argv = [sys.executable, "-m", "dylam_np.sweep", "soccer-grid", "--only", "Balanced",
            "--seeds", "1", "--total-steps", "200000", "--out", out]
    first = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, start_new_session=True)
    try:
        wait_for(os.path.join(out, "Balanced__1", "config.json"))
        second = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert second.returncode == 2, second.stdout + second.stderr
        line = one_error_line(second.stderr, "python -m dylam_np.sweep")
        assert repr(out) in line and f"process {first.pid}" in line
        # and a train into one of its runs: the run's lock, held by the sweep's child
        third = subprocess.run(TRAIN + ["--resume", os.path.join(out, "Balanced__1")],
                               cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert third.returncode == 2 and "being written by process" in third.stderr \
            or "no checkpoint.npz" in third.stderr, third.stderr
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait()


# --------------------------------------------------------------------------- signals

def test_sigterm_writes_a_checkpoint_flushes_and_exits_143_with_one_line(tmp_path):
    out = str(tmp_path / "run")
    proc = start(LONG + ["--out", out])
    wait_for(os.path.join(out, "checkpoint.npz"))
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == train_cli.EXIT_SIGTERM == 143, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m dylam_np.train: SIGTERM: stopped at step"), err
    step = int(load_state(os.path.join(out, "checkpoint.npz"))["global_step"])
    assert f"{step:,}" in lines[0] and f"--resume {out}" in lines[0]
    assert load_csv(os.path.join(out, "weights.csv"))["step"][-1] == step  # flushed
    assert not os.path.exists(os.path.join(out, ".lock"))  # released and removed


def test_kill_9_then_resume_keeps_every_row_before_the_checkpoint_once(tmp_path, monkeypatch):
    out = str(tmp_path / "run")
    proc = start(LONG + ["--out", out])
    deadline = time.monotonic() + 120
    while True:  # until a checkpoint has 100 episodes and a later row is on its way
        assert time.monotonic() < deadline, "the run never reached 100 episodes"
        time.sleep(0.2)
        try:
            step = checkpoint_step(out)
            ends = load_csv(os.path.join(out, "metrics.csv"))["step"]
        except (OSError, KeyError, ValueError):
            continue
        if (ends <= step).sum() >= 100 and (ends > step).any():
            break
    proc.kill()
    proc.wait()
    step = int(load_state(os.path.join(out, "checkpoint.npz"))["global_step"])
    kept = {}
    for name in ("metrics.csv", "weights.csv", "losses.csv"):
        with open(os.path.join(out, name), "rb") as f:
            lines = f.read().split(b"\r\n")
        kept[name] = [ln for ln in lines[1:] if ln and float(ln.split(b",")[0]) <= step]
    window, best = history(out, step)
    progress, seen = [], {}

    class Spy(train_cli.Progress):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            progress.append(self)

    from dylam_np.core.ppo import PPO
    iterate = PPO.iterate

    def first_iterate(self):  # the state the loop starts from, once the resume is made
        seen.setdefault("recent", list(progress[0].recent))
        seen.setdefault("best", progress[0].best)
        return iterate(self)

    monkeypatch.setattr(train_cli, "Progress", Spy)
    monkeypatch.setattr(PPO, "iterate", first_iterate)
    assert train_cli.main(["--resume", out, "--total-steps", str(step + 3000), "--quiet"]) == 0
    for name, rows in kept.items():
        with open(os.path.join(out, name), "rb") as f:
            lines = [ln for ln in f.read().split(b"\r\n")[1:] if ln]
        assert lines[:len(rows)] == rows  # byte for byte, once each
        steps = [float(ln.split(b",")[0]) for ln in lines]
        assert steps == sorted(steps) and steps[len(rows)] > step
    # the window and the best mean came back as they were at the checkpoint
    metrics = load_csv(os.path.join(out, "metrics.csv"))
    last = np.flatnonzero(metrics["step"] <= step)[-100:]
    assert len(seen["recent"]) == 100 == len(window)
    assert [e["step"] for e in seen["recent"]] == metrics["step"][last].astype(int).tolist()
    assert [e["original_return"] for e in seen["recent"]] == \
        metrics["original_return"][last].tolist()
    losses = load_csv(os.path.join(out, "losses.csv"))  # the best, recomputed here by hand
    by_hand = None
    for end in losses["step"][losses["step"] <= step]:
        ended = metrics["original_return"][metrics["step"] <= end]
        if len(ended) >= 100 and (by_hand is None or ended[-100:].mean() > by_hand[0]):
            by_hand = (ended[-100:].mean(), int(end))
    assert seen["best"] == best
    assert seen["best"][1] == by_hand[1] and np.isclose(seen["best"][0], by_hand[0])


def test_a_run_whose_sweep_is_killed_stops_itself_and_the_rerun_resumes(tmp_path):
    out = str(tmp_path / "sweep")
    argv = [sys.executable, "-m", "dylam_np.sweep", "soccer-grid", "--only", "Balanced",
            "--seeds", "1", "--total-steps", "30000", "--checkpoint-every", "2000",
            "--out", out]
    run_dir = os.path.join(out, "Balanced__1")
    sweep = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    wait_for(os.path.join(run_dir, "checkpoint.npz"), timeout=120)
    with open(os.path.join(run_dir, ".lock")) as f:
        child = int(f.read())
    sweep.kill()  # kill -9: the child is not signalled, it must notice by itself
    sweep.wait()
    deadline = time.monotonic() + 60
    while os.path.exists(f"/proc/{child}") and time.monotonic() < deadline:
        with open(f"/proc/{child}/stat") as f:  # a zombie has ended (its parent is init)
            if f.read().split(")")[-1].split()[0] == "Z":
                break
        time.sleep(0.1)
    assert time.monotonic() < deadline, "the orphaned run kept going"
    state, step, total = run_state(run_dir)
    assert state == "interrupted" and 0 < step < total
    with open(os.path.join(run_dir, "train.log")) as f:
        assert "the sweep that started this run" in f.read()
    rerun = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    assert re.search(rf"Balanced__1 +resumed +at step {step:,}", rerun.stdout)
    assert run_state(run_dir)[0] == "finished"


# --------------------------------------------------------------------------- damaged files

def test_a_torn_last_line_is_dropped_on_resume_with_a_notice(run, capsys):
    path = os.path.join(run, "metrics.csv")
    with open(path, "rb") as f:
        intact = f.read()
    with open(path, "ab") as f:
        f.write(b"6100,-12.5,0.1")  # a kill in the middle of a row
    assert train_cli.main(["--resume", run, "--total-steps", "8000", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "notice: metrics.csv's last line was cut off" in err
    with open(path, "rb") as f:
        now = f.read()
    assert now.startswith(intact) and b"6100,-12.5,0.1" not in now


@pytest.mark.parametrize("damage", ["truncated", "empty", "random", "foreign"])
def test_a_damaged_checkpoint_is_refused_and_nothing_changes(run, capsys, damage):
    path = os.path.join(run, "checkpoint.npz")
    with open(path, "rb") as f:
        data = f.read()
    if damage == "foreign":
        nn.save_state(path, {"global_step": 7, "actor": {"0.W": np.zeros((2, 2))}})
    else:
        with open(path, "wb") as f:
            f.write({"truncated": data[:len(data) // 2], "empty": b"",
                     "random": np.random.default_rng(0).bytes(4096)}[damage])
    before = digest(run)
    assert train_cli.main(["--resume", run, "--total-steps", "8000", "--quiet"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "checkpoint.npz" in line
    assert digest(run) == before


@pytest.mark.parametrize("damage, expect", [
    ("not json", "config.json"), ("a list", "config.json"), ("no env", "config.json"),
    ("metrics.csv header", "metrics.csv"), ("losses.csv row", "losses.csv"),
    ("weights.csv missing", "weights.csv"),
])
def test_a_damaged_config_or_csv_is_refused_on_resume_and_nothing_changes(
        run, capsys, damage, expect):
    import json
    cfg = os.path.join(run, "config.json")
    if damage == "not json":
        with open(cfg, "w") as f:
            f.write('{"env": "dylam/LunarLander')
    elif damage == "a list":
        with open(cfg, "w") as f:
            f.write("[1, 2]")
    elif damage == "no env":
        config = json.load(open(cfg))
        del config["env"]
        with open(cfg, "w") as f:
            json.dump(config, f)
    elif damage == "metrics.csv header":
        path = os.path.join(run, "metrics.csv")
        text = open(path, newline="").read()
        with open(path, "w", newline="") as f:
            f.write(text.replace("original_return", "orig", 1))
    elif damage == "losses.csv row":
        path = os.path.join(run, "losses.csv")
        lines = open(path, newline="").read().split("\r\n")
        lines[3] = lines[3].replace(",", ",x", 1)
        with open(path, "w", newline="") as f:
            f.write("\r\n".join(lines))
    else:
        os.remove(os.path.join(run, "weights.csv"))
    before = digest(run)
    assert train_cli.main(["--resume", run, "--total-steps", "8000", "--quiet"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert expect in line, line
    assert digest(run) == before


# --------------------------------------------------------------------------- a full disk

def test_a_failed_checkpoint_write_is_one_line_exit_1_and_keeps_the_last_good_one(
        tmp_path, capsys, monkeypatch):
    """ENOSPC injected into the third checkpoint's write (the real writer, np.savez)."""
    out = str(tmp_path / "run")
    calls, real = [], np.savez

    def savez(path, **arrays):
        checkpoint = any(k.endswith("global_step") for k in arrays)  # not best.npz
        calls.extend([path] if checkpoint else [])
        if len(calls) == 3 and checkpoint:
            with open(path, "wb") as f:
                f.write(b"PK\x03\x04 half a file")  # what a full disk leaves
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), path)
        return real(path, **arrays)

    monkeypatch.setattr(nn.np, "savez", savez)
    assert train_cli.main(["lunar", "--total-steps", "20000"] + SMALL[3:] + ["--out", out]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert "No space left on device" in line and "is kept" in line, line
    saved = load_state(os.path.join(out, "checkpoint.npz"))  # intact and loadable
    assert f"step {int(saved['global_step']):,}" in line
    assert not [n for n in os.listdir(out) if n.endswith((".tmp.npz", ".writing"))]
    for name in ("metrics.csv", "weights.csv", "losses.csv"):
        with open(os.path.join(out, name), "rb") as f:
            assert f.read().endswith(b"\n")  # no half-written row
    monkeypatch.setattr(nn.np, "savez", real)
    assert train_cli.main(["--resume", out, "--quiet"]) == 0


def test_a_csv_write_that_fails_halfway_leaves_no_half_row(tmp_path, capsys, monkeypatch):
    """ENOSPC injected into a flush of metrics.csv after part of a row reached the disk."""
    from dylam_np.runs.run_writer import _Csv
    out, flushes, real = str(tmp_path / "run"), [], _Csv.flush

    def flush(self):
        real(self)
        if not self.path.endswith("metrics.csv"):
            return
        if len(flushes) == 1:  # the second checkpoint's flush
            with open(self.path, "ab") as f:
                f.write(b"4096,-101.5,0.25,")  # the part of a row that fitted
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), self.path)
        flushes.append(self.path)

    monkeypatch.setattr(_Csv, "flush", flush)
    assert train_cli.main(SMALL + ["--out", out]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert "No space left on device" in line and "metrics.csv" in line, line
    with open(os.path.join(out, "metrics.csv"), "rb") as f:
        data = f.read()
    assert data.endswith(b"\n") and b"-101.5,0.25," not in data


def _tmpfs(path, size):
    os.makedirs(path)
    try:
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", path],
                              capture_output=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return False
    return done.returncode == 0


@pytest.mark.skipif(not sys.platform.startswith("linux") or os.geteuid() != 0,
                    reason="mounting a small tmpfs needs root on Linux")
def test_a_really_full_disk_stops_the_run_with_one_line_and_resumes_once_freed(tmp_path):
    disk = str(tmp_path / "disk")
    if not _tmpfs(disk, "4m"):
        pytest.skip("this machine does not allow mounting a tmpfs")
    try:
        out = os.path.join(disk, "run")
        proc = start(LONG + ["--out", out])
        wait_for(os.path.join(out, "checkpoint.npz"))
        with open(os.path.join(disk, "filler"), "wb") as f:  # fill what is left
            try:
                while True:
                    f.write(b"\0" * 65536)
                    f.flush()
            except OSError:
                pass
        with open(os.path.join(out, "checkpoint.npz"), "rb") as f:
            checkpoint = f.read()
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 1, err
        line = one_error_line(err)
        assert "No space left on device" in line and "is kept" in line, line
        with open(os.path.join(out, "checkpoint.npz"), "rb") as f:
            assert f.read() == checkpoint
        assert not [n for n in os.listdir(out) if n.endswith((".tmp.npz", ".writing"))]
        os.remove(os.path.join(disk, "filler"))
        done = subprocess.run(TRAIN + ["--resume", out, "--quiet", "--total-steps",
                                       str(int(load_state(os.path.join(out, "checkpoint.npz"))
                                               ["global_step"]) + 2000)],
                              cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
    finally:
        subprocess.run(["umount", "-l", disk], capture_output=True)


# --------------------------------------------------------------------------- foreign runs

@pytest.mark.parametrize("kept", [["metrics.csv"], ["config.json", "losses.csv"],
                                  ["weights.csv"]])
def test_a_new_run_never_writes_over_another_runs_files(finished_run, tmp_path, capsys, kept):
    out = str(tmp_path / "other")
    os.makedirs(out)
    for name in kept:
        shutil.copy(os.path.join(finished_run, name), out)
    before = digest(out)
    assert train_cli.main(SMALL + ["--out", out]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "holds files of a run" in line and kept[0] in line and "no checkpoint.npz" in line
    assert digest(out) == before


def test_nothing_but_run_summary_writes_into_docs_data(capsys):
    target = os.path.join(ROOT, "docs", "data", "a_new_group")
    assert train_cli.main(SMALL + ["--out", target]) == 2
    assert "shipped data" in one_error_line(capsys.readouterr().err)
    assert not os.path.exists(target)


# --------------------------------------------------------------------------- found by the fuzz

def test_resume_refuses_a_budget_below_its_step_and_an_env_that_cannot_be_made(run, capsys):
    import json
    assert train_cli.main(["--resume", run, "--total-steps", "1000", "--quiet"]) == 2
    assert "--total-steps 1,000 is below the step the run has reached" in \
        one_error_line(capsys.readouterr().err)
    cfg = os.path.join(run, "config.json")
    config = json.load(open(cfg))
    config["env"] = "dylam/NoSuchEnv-v0"
    with open(cfg, "w") as f:
        json.dump(config, f)
    before = digest(run)
    assert train_cli.main(["--resume", run, "--quiet"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "config.json" in line and "NoSuchEnv" in line
    assert digest(run) == before


@pytest.mark.skipif(not sys.platform.startswith("linux") or os.geteuid() != 0,
                    reason="mounting a small tmpfs needs root on Linux")
def test_a_disk_already_full_is_one_line_and_leaves_no_directory_behind(finished_run, tmp_path):
    # the run directory's lock file is made, but its PID cannot be written into it: every
    # command that writes one says so in one line and takes away what it made
    disk = str(tmp_path / "disk")
    if not _tmpfs(disk, "64k"):
        pytest.skip("this machine does not allow mounting a tmpfs")
    try:
        with open(os.path.join(disk, "filler"), "wb", buffering=0) as f:
            try:
                while True:
                    f.write(b"\0" * 4096)
            except OSError:
                pass
        for argv in (TRAIN + ["lunar", "--quiet", "--total-steps", "2048",
                              "--out", os.path.join(disk, "a", "run")],
                     [sys.executable, "-m", "dylam_np.run_summary", "--out",
                      os.path.join(disk, "b", "sums"), finished_run]):
            proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=120,
                                  env=dict(os.environ, MPLBACKEND="Agg"))
            assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
            assert proc.stderr.count("\n") == 1 and "No space left on device" in proc.stderr
            assert sorted(os.listdir(disk)) == ["filler"], os.listdir(disk)
    finally:
        subprocess.run(["umount", "-l", disk], capture_output=True)
