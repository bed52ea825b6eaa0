"""The sweep's Ray backend (dylam_np/experiments/backend_ray.py) on a real two-node Ray cluster on this
machine: byte-identical CSVs to the local backend, a node lost mid-run, Ctrl-C and a rerun,
bad input. Skipped without Ray (``pip install -r requirements-ray.txt``); Ray missing is
tested in test_sweep.py, which runs with or without it."""
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

# Ray on loopback only: nodes at 127.0.0.1, and this variable (read when ray is imported)
# keeps Ray from turning 127.0.0.1 into the machine's network address.
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
ray = pytest.importorskip("ray")
from ray.cluster_utils import Cluster  # noqa: E402

from dylam_np.runs.run_dir import checkpoint_step, has_checkpoint, read_invocations, run_state  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CSVS = ("metrics.csv", "weights.csv", "losses.csv")
STEPS = 12_000  # past the 10,000-step warm-up: gradient steps and DyLam's weights move
RUNS = ["--only", "Balanced,DyLam", "--seeds", "1", "--total-steps", str(STEPS)]
LOCAL = {"node_ip_address": "127.0.0.1", "num_cpus": 1, "object_store_memory": 150 << 20}


def sweep(*argv, timeout=120):
    return subprocess.run([sys.executable, "-m", "dylam_np.sweep", "soccer-grid", *argv],
                          cwd=ROOT, capture_output=True, text=True, timeout=timeout)


class Sweep:
    """``python -m dylam_np.sweep`` in its own process group (as a terminal's foreground
    job), its stdout read line by line as it comes."""

    def __init__(self, *argv):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "dylam_np.sweep", "soccer-grid", *argv], cwd=ROOT,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
        self.lines, self.errors = [], []
        self.readers = [threading.Thread(target=lambda: self.lines.extend(self.proc.stdout)),
                        threading.Thread(target=lambda: self.errors.extend(self.proc.stderr))]
        for reader in self.readers:
            reader.start()

    def wait_for(self, predicate, what, timeout=90):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and self.proc.poll() is None:
            found = predicate()
            if found:
                return found
            time.sleep(0.1)
        self.proc.kill()
        pytest.fail(f"no {what}; output so far:\n{''.join(self.lines)}")

    def starts(self):
        """{run name: node id prefix} of the runs started or resumed so far."""
        found = (re.match(r"(\S+) +(?:started|resumed) .* on 127\.0\.0\.1/([0-9a-f]{8})$",
                          line.rstrip()) for line in list(self.lines))
        return {m[1]: m[2] for m in found if m}

    def finish(self, timeout=90):
        self.proc.wait(timeout=timeout)
        for reader in self.readers:
            reader.join()
        return self.proc.returncode, "".join(self.lines), "".join(self.errors)


def step_back(run_dir):
    """The step of the checkpoint that has come back to the driver's copy, or 0."""
    try:
        return checkpoint_step(run_dir) if has_checkpoint(run_dir) else 0
    except (OSError, ValueError, KeyError):  # caught between two files of an arrival
        return 0


def training_children():
    """Processes of ``python -m dylam_np.train`` running in a Ray task's directory."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read().split(b"\0")
        except OSError:
            continue
        if b"dylam_np.train" in cmd and any(b"/dylam-ray-" in c for c in cmd):
            found.append(int(pid))
    return found


@pytest.fixture(scope="module")
def cluster():
    """A head node and one worker node, one CPU each, on this machine."""
    c = Cluster(initialize_head=True, head_node_args=dict(
        LOCAL, include_dashboard=False, _system_config={  # a dead node is known in seconds
            "health_check_period_ms": 500, "health_check_failure_threshold": 3}))
    try:
        c.add_node(**LOCAL)
        c.wait_for_nodes()
        yield c
    finally:
        c.shutdown()


@pytest.fixture(scope="module")
def local_runs(tmp_path_factory):
    """The same two runs with the local backend."""
    out = str(tmp_path_factory.mktemp("local"))
    proc = sweep(*RUNS, "--out", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


def read(path):
    with open(path, "rb") as f:
        return f.read()


def rows_up_to(path, step):
    lines = read(path).splitlines(keepends=True)
    return [lines[0]] + [r for r in lines[1:] if int(float(r.split(b",")[0])) <= step]


def test_two_nodes_run_the_sweep_and_write_the_local_backends_bytes(cluster, local_runs,
                                                                   tmp_path):
    out = str(tmp_path / "ray")
    proc = sweep(*RUNS, "--backend", "ray", "--address", cluster.address, "--out", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "on the cluster at 127.0.0.1" in proc.stdout and "(2 nodes, 2 CPUs)" in proc.stdout
    nodes = set(re.findall(r"__1 +started .* on 127\.0\.0\.1/([0-9a-f]{8})$", proc.stdout, re.M))
    assert len(nodes) == 2  # one CPU per node: one run on each
    assert len(re.findall(r"__1 +finished .* on 127\.0\.0\.1/[0-9a-f]{8}$", proc.stdout,
                          re.M)) == 2
    assert sorted(os.listdir(out)) == ["Balanced__1", "DyLam__1"]
    for name in ("Balanced__1", "DyLam__1"):
        here, there = os.path.join(local_runs, name), os.path.join(out, name)
        for csv in CSVS:
            assert read(os.path.join(there, csv)) == read(os.path.join(here, csv)), (name, csv)
        assert run_state(there) == run_state(here)
        ray_config, local_config = (json.load(open(os.path.join(d, "config.json")))
                                    for d in (there, here))
        assert ray_config.pop("out") == there and local_config.pop("out") == here
        assert ray_config == local_config
        (call,) = read_invocations(there)
        assert call["returncode"] == 0 and re.fullmatch(r"127\.0\.0\.1/[0-9a-f]{8}", call["node"])
        assert sorted(os.listdir(there)) == sorted(os.listdir(here))

    again = sweep(*RUNS, "--backend", "ray", "--address", cluster.address, "--out", out)
    assert again.returncode == 0 and len(re.findall(r"__1 +skipped", again.stdout)) == 2


def test_a_node_lost_mid_run_its_task_resumes_on_another_from_the_checkpoint_back(
        cluster, local_runs, tmp_path):
    cluster.add_node(**LOCAL)  # three nodes: the retry finds a free CPU at once
    cluster.wait_for_nodes()
    out = str(tmp_path / "ray")
    run = Sweep(*RUNS, "--checkpoint-every", "1000", "--sync-every", "0", "--backend", "ray",
                "--address", cluster.address, "--out", out)
    workers = {n.node_id[:8]: n for n in cluster.worker_nodes}
    name, prefix = run.wait_for(
        lambda: next(((n, p) for n, p in run.starts().items() if p in workers), None),
        "run started on a worker node")
    run.wait_for(lambda: step_back(os.path.join(out, name)) >= 2000,
                 "checkpoint back from the worker node")
    lost = step_back(os.path.join(out, name))
    cluster.remove_node(workers[prefix], allow_graceful=False)  # as if its machine died
    code, stdout, stderr = run.finish()
    assert code == 0, stdout + stderr

    assert sorted(os.listdir(out)) == ["Balanced__1", "DyLam__1"]  # nothing missing, ...
    assert len(re.findall(rf"^{name} +retried +on 127\.0\.0\.1/(?!{prefix})", stdout, re.M)) == 1, stdout
    assert len(re.findall(r"__1 +finished", stdout)) == 2 and "1 retry" in stdout
    lost_call, resumed = read_invocations(os.path.join(out, name))
    assert lost_call["action"] == "lost" and lost_call["node"].endswith(prefix)
    assert resumed["action"] == "resumed" and resumed["returncode"] == 0
    assert resumed["start_step"] == lost_call["checkpoint_back"] >= lost
    assert not resumed["node"].endswith(prefix)
    start = resumed["start_step"]
    for run_name in ("Balanced__1", "DyLam__1"):
        there, here = os.path.join(out, run_name), os.path.join(local_runs, run_name)
        assert [f for f in os.listdir(there) if f.startswith(".")] == []
        assert run_state(there)[0] == "finished"
        for csv in CSVS:
            steps = [int(float(r.split(b",")[0])) for r in read(os.path.join(there, csv))
                     .splitlines()[1:]]
            assert steps == sorted(steps)  # (several episodes may end at one step)
            if csv != "metrics.csv":  # one row per iteration: each step once
                assert len(set(steps)) == len(steps)
            if run_name == name:  # what came back before the loss is the local run's, once
                kept = rows_up_to(os.path.join(there, csv), start)
                assert kept == rows_up_to(os.path.join(here, csv), start)
                assert all(s > start for s in steps[len(kept) - 1:])
            else:
                assert read(os.path.join(there, csv)) == read(os.path.join(here, csv))
    assert training_children() == []  # the lost node's child died with it
    cluster.wait_for_nodes()  # the head knows it is gone, for the next test


def test_ctrl_c_cancels_what_has_not_begun_and_a_rerun_resumes_what_came_back(cluster,
                                                                            tmp_path):
    out = str(tmp_path / "ray")
    argv = ["--only", "Balanced,DyLam,Move_null", "--seeds", "1", "--total-steps", "50000",
            "--checkpoint-every", "1000", "--sync-every", "0", "--backend", "ray",
            "--address", cluster.address, "--out", out]
    run = Sweep(*argv)
    running = run.wait_for(lambda: len(run.starts()) == 2 and run.starts(), "two runs started")
    run.wait_for(lambda: all(step_back(os.path.join(out, n)) for n in running),
                 "checkpoints back from both")  # so both children handle SIGINT by now
    os.killpg(run.proc.pid, signal.SIGINT)  # what Ctrl-C does: the whole group
    code, stdout, stderr = run.finish()
    assert code == 130, stdout + stderr
    (waiting,) = {"Balanced__1", "DyLam__1", "Move_null__1"} - set(running)
    assert re.search(rf"^{waiting} +not started \(interrupted\)$", stdout, re.M)
    assert not os.path.exists(os.path.join(out, waiting))
    steps = {}
    for name in running:
        assert re.search(rf"^{name} +interrupted at step [\d,]+ .* on 127\.0\.0\.1/", stdout,
                         re.M), stdout
        state, steps[name], total = run_state(os.path.join(out, name))
        assert state == "interrupted" and 0 < steps[name] < total == 50000

    argv[1] = ",".join(name.split("__")[0] for name in running)
    again = Sweep(*argv)  # the same command for those two: each from what came back
    again.wait_for(lambda: len(again.starts()) == 2, "two runs resumed or started")
    os.killpg(again.proc.pid, signal.SIGINT)
    code, stdout, stderr = again.finish()
    assert code == 130, stdout + stderr
    for name in running:
        assert re.search(rf"^{name} +resumed +at step {steps[name]:,} of 50,000 on ", stdout,
                         re.M), stdout
    assert training_children() == []


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("argv, message", [
    (["--address", f"127.0.0.1:{_free_port()}"], "no Ray cluster answers there"),
    (["--address", "nowhere"], "expected HOST:PORT or auto"),
    (["--address", "ray://127.0.0.1:10001"], "Ray Client (ray://) is not supported"),
    (["--address", "auto", "--workers", "2"], "--workers sizes a local Ray instance"),
    (["--only", "Nope"], "unknown experiment(s) Nope"),
    (["--sync-every", "-1"], "--sync-every: expected seconds >= 0"),
])
def test_bad_input_is_one_line_and_exit_2_before_anything_is_written(tmp_path, argv, message):
    out = str(tmp_path / "out")
    proc = sweep("--backend", "ray", *argv, "--out", out, timeout=60)
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert proc.stderr.startswith("python -m dylam_np.sweep: error:") and message in proc.stderr
    assert not os.path.exists(out)
