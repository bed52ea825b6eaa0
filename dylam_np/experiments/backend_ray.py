"""The sweep runner's Ray backend: ``python -m dylam_np.sweep ... --backend ray``.

Each run is one Ray task (``run_task``, ``--cpus-per-run`` CPUs). On whichever node Ray
gives it, the task writes the driver's copy of the run directory into a temporary directory
and calls ``experiments.backend_local.run_job`` on it: the same ``python -m dylam_np.train`` command line as the
local backend, so the same seed writes the same CSVs byte for byte. No filesystem is shared.
A run directory travels as ``{file name: bytes}`` through ``DriverDisk``, an actor pinned to
the driver's node, so that what it writes lands in the driver's sweep directory::

    the task (any node)                          DriverDisk (the driver's node)
    begin(name, node)                  ---->     the driver's copy of the run directory
    a new checkpoint, at most one per
    --sync-every seconds: sync(files)  ---->     written into the driver's run directory
    the child has ended: sync(files)   ---->     written; then the task returns its result

A task lost with its node is retried by Ray (``MAX_RETRIES``) and its retry begins from the
newest checkpoint that came back. A sweep stopped, or whose driver died, is started again
with the same command: the driver's copies decide, as for the local backend. Ctrl-C: the
tasks not yet begun are cancelled; the running ones pass SIGINT to their child (which
writes a checkpoint), send the directory back and end. Why Ray core tasks rather than Ray
Tune, and what this design does not do: docs/experiments.md.
"""
import dataclasses
import json
import math
import os
import signal
import socket
import sys
import tempfile
import threading
import time

from . import backend_local as runner
from ..runs.errors import UsageError
from ..runs.locking import DirLock
from ..runs.run_dir import (CHECKPOINT, CONFIG, append_invocation, checkpoint_step, config_text,
                      has_checkpoint)

INSTALL = "pip install -r requirements-ray.txt"
MAX_RETRIES = 3
"""Ray's retries of a task whose node or worker died (Ray's default)."""
POLL_S = 1.0
"""Seconds between a task's looks at its checkpoint and at the driver's Ctrl-C."""
PACKAGE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # dylam_np/


# --------------------------------------------------------------------------- files

def read_files(run_dir):
    """A run directory's files as ``{name: bytes}`` (``{}`` if it does not exist), safe to
    take while it trains: the checkpoint is read first (train.py writes a checkpoint after
    its CSV rows), a CSV's unfinished last line is left out, temporary files are skipped."""
    if not os.path.isdir(run_dir):
        return {}
    files = {}
    for name in sorted(os.listdir(run_dir), key=lambda n: n != CHECKPOINT):
        path = os.path.join(run_dir, name)
        if name.startswith(".") or name.endswith(".tmp.npz") or not os.path.isfile(path):
            continue
        try:
            with open(path, "rb") as f:
                data = f.read()
        except FileNotFoundError:  # replaced while we looked
            continue
        files[name] = data[:data.rfind(b"\n") + 1] if name.endswith(".csv") else data
    return files


def write_files(run_dir, files):
    """Write ``{name: bytes}`` into ``run_dir``, each file atomically and the checkpoint last:
    a kill halfway leaves a checkpoint with all its CSV rows (and maybe later ones, which
    ``runs.run_writer.RunWriter`` drops on resume)."""
    os.makedirs(run_dir, exist_ok=True)
    for name in sorted(files, key=lambda n: n == CHECKPOINT):
        if os.path.basename(name) != name or name.startswith("."):
            raise ValueError(f"not a run directory's file name: {name!r}")
        tmp = os.path.join(run_dir, f".{name}.arriving")
        with open(tmp, "wb") as f:
            f.write(files[name])
        os.replace(tmp, os.path.join(run_dir, name))


def _checkpoint_mark(run_dir):
    try:
        st = os.stat(os.path.join(run_dir, CHECKPOINT))
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_mtime_ns, st.st_size


# --------------------------------------------------------------------------- the driver's disk

class DriverDisk:
    """The driver's copies of the run directories: served to the tasks as they begin, kept
    up to date by them. A Ray actor on the driver's node (so its files are the driver's);
    it also collects the progress lines the driver prints."""

    def __init__(self, run_dirs):
        self.run_dirs = run_dirs  # run name -> the driver's run directory
        self.nodes = {}  # run name -> the node of each attempt, oldest first
        self.lines = []
        self.stopping = False

    def begin(self, name, node):
        """A task's attempt begins: ``(token, files)`` to start from, ``(None, None)`` after
        Ctrl-C. A second attempt is Ray's retry after a lost node or worker: it is reported
        and recorded in ``invocations.jsonl``."""
        if self.stopping:
            return None, None
        run_dir, nodes = self.run_dirs[name], self.nodes.setdefault(name, [])
        if nodes:
            step = checkpoint_step(run_dir) if has_checkpoint(run_dir) else None
            os.makedirs(run_dir, exist_ok=True)
            append_invocation(run_dir, {"action": "lost", "node": nodes[-1], "returncode": None,
                                        "start_step": None, "end_step": None,
                                        "checkpoint_back": step})
            self.lines.append(
                f"{name:<18} retried  on {node}: {nodes[-1]} was lost; "
                + (f"its checkpoint at step {step:,} had come back" if step is not None else
                   "no checkpoint of it had come back, so from step 0"))
        nodes.append(node)
        return len(nodes), read_files(run_dir)

    def sync(self, name, token, files, lines=()):
        """Files and progress lines of a task; the files are written into the driver's run
        directory unless Ray has retried that attempt since (``token`` is not the newest).
        Returns whether Ctrl-C asked the tasks to stop."""
        if files and token == len(self.nodes.get(name, ())):
            files = dict(files)
            if CONFIG in files:  # the config names the run directory: the driver's here
                config = json.loads(files[CONFIG])
                config["out"] = self.run_dirs[name]
                files[CONFIG] = config_text(config).encode()
            write_files(self.run_dirs[name], files)
        self.lines.extend(lines)
        return self.stopping

    def stop(self):
        """Ctrl-C: no attempt begins from now on. Returns the runs that have begun."""
        self.stopping = True
        return sorted(self.nodes)

    def news(self):
        """The progress lines since the last call, and the retries of each run so far."""
        lines, self.lines = self.lines, []
        return lines, {name: len(nodes) - 1 for name, nodes in self.nodes.items()}


# --------------------------------------------------------------------------- the task

def _await(ref):
    """``ray.get`` for a task, without telling Ray the task is blocked: Ray lends a blocked
    task's CPUs to the next task, which would then train on the same cores as this one."""
    future = ref.future()
    while not future.done():
        time.sleep(0.02)
    return future.result()


def run_task(job, disk, sync_every):
    """One run on the node Ray chose: begin, ``experiments.backend_local.run_job`` in a temporary copy of the
    run directory while sending checkpoints back, send the directory back, return."""
    import ray
    node = f"{ray.util.get_node_ip_address()}/{ray.get_runtime_context().get_node_id()[:8]}"
    token, files = _await(disk.begin.remote(job.name, node))
    if token is None:
        return {"status": "not started", "name": job.name, "returncode": None,
                "lines": [f"{job.name:<18} not started (interrupted)"]}
    lines, children, outcome, stop = [], [], {}, runner.Stop()

    def log(line):  # every line names the node
        first, newline, rest = line.partition("\n")
        lines.append(f"{first} on {node}{newline}{rest}")

    def started(proc):  # the lines so far ("started", "resumed") go out at once
        children.append(proc)
        _await(disk.sync.remote(job.name, token, {}, lines[:]))
        del lines[:]

    def work(here):
        # Ray's worker threads block SIGINT, and a child inherits the mask of the thread that
        # starts it: unblocked here, the child's Ctrl-C handler can hear interrupt() below
        signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])
        try:
            outcome["result"] = runner.run_job(here, stop, log, started, {"node": node})
        except BaseException as e:  # re-raised below, after the files went back
            outcome["error"] = e

    def interrupt():
        if not stop.is_set():
            stop.set()
            for proc in children:
                if proc.returncode is None:  # not reaped yet, so the pid is still its own
                    os.kill(proc.pid, signal.SIGINT)

    with tempfile.TemporaryDirectory(prefix="dylam-ray-") as tmp:
        here = dataclasses.replace(job, run_dir=os.path.join(tmp, job.name), result={})
        write_files(here.run_dir, files)
        worker = threading.Thread(target=work, args=(here,))
        worker.start()
        seen, sent_at = _checkpoint_mark(here.run_dir), -math.inf
        try:
            while worker.is_alive():
                worker.join(POLL_S)
                files, mark = {}, _checkpoint_mark(here.run_dir)
                if mark != seen and worker.is_alive() and time.monotonic() - sent_at >= sync_every:
                    files, seen, sent_at = read_files(here.run_dir), mark, time.monotonic()
                if _await(disk.sync.remote(job.name, token, files)):
                    interrupt()
        except KeyboardInterrupt:  # ray.cancel of a running task
            interrupt()
            worker.join()
        _await(disk.sync.remote(job.name, token, read_files(here.run_dir)))
    if "error" in outcome:
        raise outcome["error"]
    return dict(outcome["result"], node=node, lines=lines)


# --------------------------------------------------------------------------- the driver

def _import_ray(local):
    if local:
        # A local instance is this machine alone: keep Ray on loopback. Ray otherwise turns
        # 127.0.0.1 into the machine's network address; this variable (read when ray is
        # imported), despite its name, is its switch for that on Linux too.
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    try:
        import ray
    except ImportError:
        raise UsageError(f"--backend ray needs Ray, which is not installed: {INSTALL}")
    return ray


def _probe(address):
    """UsageError unless something listens at HOST:PORT (Ray itself waits minutes)."""
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise UsageError(f"--address: expected HOST:PORT or auto, got {address!r}")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=5).close()
    except OSError as e:
        raise UsageError(f"--address {address}: no Ray cluster answers there "
                         f"({e.strerror or e}); start one with `ray start --head`, or leave "
                         "--address out for a local Ray instance")


def check_address(address):
    """What is checked before Ray is started or a cluster joined (``--dry-run`` stops here):
    the address's form, Ray installed, and for HOST:PORT that something answers there.
    Returns the ``ray`` module; UsageError otherwise."""
    if address is not None and address.startswith("ray://"):
        raise UsageError("--address: Ray Client (ray://) is not supported; run the sweep "
                         "on a node of the cluster, with --address HOST:PORT or auto")
    ray = _import_ray(local=address is None)
    if address not in (None, "auto"):
        _probe(address)
    return ray


class RayBackend:
    """The sweep's runs as Ray tasks on a cluster (``address``) or a local instance."""

    def __init__(self, address, cpus_per_run=1, workers=None, sync_every=300.0):
        ray = self.ray = check_address(address)
        self.cpus_per_run, self.sync_every = cpus_per_run, sync_every
        options = {"log_to_driver": False, "logging_level": "WARNING",
                   "runtime_env": {"py_modules": [PACKAGE, os.path.join(os.path.dirname(
                       PACKAGE), "envs")], "excludes": ["__pycache__", "*.pyc"],
                       "env_vars": {"MPLBACKEND": "Agg"}}}
        try:
            if address is None:  # its runs get the niceness the local backend's get, not
                # the 15 Ray gives its workers (a cluster's nodes keep their own setting)
                ray.init(address="local", include_dashboard=False,
                         num_cpus=None if workers is None else workers * cpus_per_run,
                         _system_config={"worker_niceness": 0}, **options)
            else:
                ray.init(address=address, **options)
        except (ConnectionError, RuntimeError, ValueError) as e:
            raise UsageError(f"--address {address}: {str(e).strip().splitlines()[0]}")
        nodes = [n for n in ray.nodes() if n["Alive"]]
        cpus = int(sum(n["Resources"].get("CPU", 0) for n in nodes))
        self.where = (f"one Ray task of {cpus_per_run} CPU{'s' * (cpus_per_run > 1)} per run "
                      f"on {'a local Ray instance' if address is None else 'the cluster at ' + address}"
                      f" ({len(nodes)} node{'s' * (len(nodes) > 1)}, {cpus} CPUs)")

    def run(self, jobs, log=None):
        """Run ``jobs`` as tasks; ``(results, interrupted)`` as ``experiments.backend_local.run_jobs`` returns."""
        ray = self.ray
        from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

        def say(line):
            (log or print)(line)
            sys.stdout.flush()

        results, todo, locks = {}, [], []
        try:
            for i, job in enumerate(jobs):  # what the driver's copies settle needs no task
                try:  # the driver holds each copy's lock while the sweep runs
                    locks.append(DirLock(job.run_dir, tidy=True).acquire())
                except UsageError as e:
                    say(f"{job.name:<18} FAILED   {e}")
                    results[i] = {"status": "failed", "name": job.name, "returncode": None}
                    continue
                settled = runner.check_job(job, say)
                if settled is None:
                    runner.remove_if_broken(job, say)
                    todo.append(i)
                results[i] = settled
            return self._run(jobs, results, todo, say)
        finally:
            for lock in locks:
                lock.release()

    def _run(self, jobs, results, todo, say):
        ray = self.ray
        from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy
        here = NodeAffinitySchedulingStrategy(ray.get_runtime_context().get_node_id(), soft=False)
        disk = ray.remote(num_cpus=0)(DriverDisk).options(scheduling_strategy=here).remote(
            {jobs[i].name: jobs[i].run_dir for i in todo})
        task = ray.remote(run_task).options(num_cpus=self.cpus_per_run, max_retries=MAX_RETRIES,
                                            retry_exceptions=False)
        refs = {task.remote(jobs[i], disk, self.sync_every): i for i in todo}
        ctrl_c, pending, retries, cancelled = _CtrlC(), set(refs), {}, False
        in_main = threading.current_thread() is threading.main_thread()
        old = ({sig: signal.signal(sig, ctrl_c) for sig in (signal.SIGINT, signal.SIGTERM)}
               if in_main else {})
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=len(pending), timeout=0.5)
                lines, retries = ray.get(disk.news.remote())
                for line in lines:
                    say(line)
                if ctrl_c.count and not cancelled:  # the tasks not begun are cancelled,
                    begun = set(ray.get(disk.stop.remote()))  # the others told to stop
                    for ref in pending - set(ready):
                        if jobs[refs[ref]].name not in begun:
                            ray.cancel(ref)
                    cancelled = True
                for ref in ready:
                    pending.discard(ref)
                    results[refs[ref]] = self._result(ref, jobs[refs[ref]], say)
                if ctrl_c.count > 1:  # a second Ctrl-C: kill what is still running
                    for ref in pending:
                        ray.cancel(ref, force=True)
                        say(f"{jobs[refs[ref]].name:<18} interrupted (killed by a second "
                            "Ctrl-C); rerun to resume from the last checkpoint that came back")
                        results[refs[ref]] = {"status": "interrupted",
                                              "name": jobs[refs[ref]].name, "returncode": None}
                    pending = set()
            lines, retries = ray.get(disk.news.remote())
            for line in lines:
                say(line)
        finally:
            for sig, handler in old.items():
                signal.signal(sig, handler)
        out = [results[i] for i in range(len(jobs))]
        for i, job in enumerate(jobs):
            out[i]["retries"] = retries.get(job.name, 0)
            job.result = out[i]
        interrupted = ctrl_c.count > 0 or any(r["status"] == "interrupted" for r in out)
        return out, interrupted

    def _result(self, ref, job, say):
        ray = self.ray
        try:
            result = ray.get(ref)
        except ray.exceptions.TaskCancelledError:
            say(f"{job.name:<18} not started (interrupted)")
            return {"status": "not started", "name": job.name, "returncode": None}
        except ray.exceptions.RayError as e:  # retries used up, or a bug in run_task
            why = str(e).strip().splitlines()
            say(f"{job.name:<18} FAILED   as a Ray task: {why[-1] if why else type(e).__name__}"
                "; rerun to resume from the last checkpoint that came back")
            return {"status": "failed", "name": job.name, "returncode": None}
        for line in result.pop("lines"):
            say(line)
        return result

    def close(self):
        self.ray.shutdown()


class _CtrlC:
    """SIGINT in the driver, counted: the first stops the sweep gently, a second kills."""

    def __init__(self):
        self.count = 0

    def __call__(self, signum=None, frame=None):
        self.count += 1
        print("\ninterrupt: " + ("cancelling the runs not begun; the running ones write "
                                 "their checkpoints and send them back (Ctrl-C again to kill "
                                 "them)" if self.count == 1 else "killing the running runs"),
              file=sys.stderr, flush=True)
