"""A careless user's fuzz of every entry point, through the real command line (issue 17).

    python tools/fuzz_cli.py                    # every case, 2 at a time
    python tools/fuzz_cli.py --only resume      # the cases whose name holds "resume"
    python tools/fuzz_cli.py --list             # the case names; nothing runs
    python tools/fuzz_cli.py --jobs 1 --keep    # one at a time; keep the scratch directory

The promise it counts: whatever a new user types (wrong types, ranges and paths; each file
of a run damaged in turn; two writers at once; signals), every command ends with no
traceback, no silent wrong result and no lost or duplicated row. ``CASES`` is data: an entry
point (``train``, ``evaluate``, ``sweep``, ``run_summary``, ``thesis_figures``, ``compare``,
``check_env``, ``execute`` for notebooks/execute.py), its arguments, setup steps that copy a fixture into the case's
own scratch directory and damage a file of it, and the outcome README.md ("Bad input") and
docs/experiments.md ("What the files promise") promise: ``refused``, exit 2 with exactly one
stderr line ``PROG: error: ...`` and no file of the case's directory changed (each hashed
before and after, ``.lock`` aside; a new directory is a change: "nothing is written");
``works``, exit 0 and, where it applies, the CSVs sound (steps in order, no row twice, the
rows that were there kept); ``stops``, a documented status (1 diverged or a write failed,
130 SIGINT, 143 SIGTERM) with one line (``warning:`` lines aside). The expectations are the
promises, not today's behaviour; where these leave the outcome open, a comment says which
was chosen.

The fixtures (a PPO Lunar Lander run with a best.npz, a DDPG soccer run, a two-run soccer
sweep) are made by the real CLI in a ``tempfile.mkdtemp`` directory, in about 15 s. Each
case is a subprocess of this interpreter run from the repository root (4 GB of address
space, a timeout), at most ``--jobs`` at a time; those that could write into the repository
(docs/data, runs/, a relative path) run alone at the end, and what they leave is removed.
Nothing of the project is imported: this measures the command line a user has.

Output: a line per case that did not behave as expected, ``OUTCOME  case: why | last line of
its stderr``, OUTCOME one of TRACEBACK (stderr holds one), WRONG (exit 0 where a refusal was
due, a refusal or another status where it should work or stop, or a check of the files that
failed), CHANGED (a refusal that changed files), MULTILINE (not exactly one line, or not
``PROG: error: ...``), TIMEOUT; then per entry point the number of cases and of each outcome,
and a total line like ``212 cases: 208 as expected, 2 traceback, 1 wrong, 1 changed``. Exit
status 0 if every case behaved as expected, else 1.
"""
import argparse
import hashlib
import io
import json
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCS, RUNS = os.path.join(ROOT, "docs", "data"), os.path.join(ROOT, "runs")
MODULES = {e: "dylam_np." + e for e in ("train", "evaluate", "sweep", "run_summary", "thesis_figures",
                                        "compare", "check_env")}
ENTRIES = (*MODULES, "execute")
ENV = {k: v for k, v in os.environ.items() if not k.startswith("DYLAM_")}
ENV.update(MPLBACKEND="Agg", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
MEMORY = 4 << 30  # a run-away allocation (a network of 10^10 weights) fails, not the machine
CSVS = ("metrics.csv", "weights.csv", "losses.csv", "ranges.csv")
OUTCOMES = ("TRACEBACK", "WRONG", "CHANGED", "MULTILINE", "TIMEOUT")
FIX = {}  # fixture name -> its directory
FIXTURES = {  # what the cases copy: the real CLI with tiny budgets (ppo has 129 episodes: best.npz)
    "ppo": ("train", "lunar --total-steps 12000 --checkpoint-every 4096 --quiet"),
    "ppo2": ("train", "lunar --total-steps 12000 --checkpoint-every 4096 --seed 2 --quiet"),  # same shapes
    "ddpg": ("train", "soccer --total-steps 2000 --set learning_starts=200 --set batch_size=64 "
                      "--checkpoint-every 1000 --quiet"),
    "sweep": ("sweep", "soccer-grid --only Balanced,DyLam --seeds 1 --total-steps 1600 "
                       "--checkpoint-every 800 --workers 2")}


def prog(entry):
    return "python notebooks/execute.py" if entry == "execute" else f"python -m {MODULES[entry]}"


def spawn(entry, argv, env=None):
    head = [os.path.join(ROOT, "notebooks", "execute.py")] if entry == "execute" else ["-m", MODULES[entry]]
    return subprocess.Popen([sys.executable, *head, *argv], cwd=ROOT, env={**ENV, **(env or {})}, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=_limits)


def _limits():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY,) * 2)
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # as at a terminal, if our shell ignores it


def finish(p, timeout):
    """``(exit status, or None after the timeout killed its process group; stderr)``."""
    try:
        err = p.communicate(timeout=timeout)[1]
        return p.returncode, err
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        return None, p.communicate()[1]


def run(entry, argv, timeout, env=None):
    return finish(spawn(entry, argv, env), timeout)


def fill(argv, w):
    return [a.replace("{W}", w).replace("{DOCS}", DOCS) for a in argv]


# --------------------------------------------------------------------------- setups and damages

def prepare(w, steps):
    """Run the setup steps in the case's directory ``w``: ``("cp", fixture, dest)``,
    ``("graft", fixture, file, dest)``, ``("put", rel, text)``, ``("mut", rel, f(bytes))``,
    ``("rm", rel)``, ``("mkdir", rel)``, ``("link", rel, target)``."""
    for op, *a in steps:
        path = Path(w, a[-1] if op in ("cp", "graft") else a[0])
        path.parent.mkdir(parents=True, exist_ok=True)
        if op == "cp":
            shutil.copytree(FIX[a[0]], path)
        elif op == "graft":
            shutil.copy(os.path.join(FIX[a[0]], a[1]), path)
        elif op == "rm":
            shutil.rmtree(path) if path.is_dir() else path.unlink()
        elif op == "mkdir":
            path.mkdir()
        elif op == "link":
            path.symlink_to(a[1])
        else:  # put a text, or mut: the file's bytes through a function
            path.write_bytes(a[1](path.read_bytes()) if op == "mut" else a[1].encode())


def _npz(**arrays):
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _csv(kind):
    def how(data):
        lines = data.decode().splitlines(True)
        if len(lines) < 2:  # a header alone: damage a row of its own
            lines.append(",".join(["1"] * (lines[0].count(",") + 1)) + "\n")
        mid = max(1, len(lines) // 2)
        if kind == "header":
            lines[0] = lines[0].replace(",", ",x_", 1)
        elif kind == "cell":
            cells = lines[mid].split(",")
            lines[mid] = ",".join(cells[:1] + ["abc"] + cells[2:])
        elif kind == "short":
            lines[mid] = ",".join(lines[mid].split(",")[:2]) + "\n"
        else:  # torn: the last line cut in the middle of its write
            lines[-1] = lines[-1][:len(lines[-1]) // 2]
        return "".join(lines).encode()
    return how


def _json(edit):
    return lambda data: json.dumps(edit(json.loads(data))).encode()


BLOB = {"truncated": lambda b: b[:len(b) // 2], "empty": lambda b: b"",
        "random": lambda b: random.Random(7).randbytes(4096),
        "foreign keys": lambda b: _npz(foo=np.arange(3), bar=np.ones((2, 2)))}
CONFIG_DAMAGE = {
    "not JSON": lambda b: b"{not json", "a list": lambda b: b"[1, 2, 3]", "empty": lambda b: b"",
    "missing env": _json(lambda c: {k: v for k, v in c.items() if k != "env"}),
    "missing algo_config": _json(lambda c: {k: v for k, v in c.items() if k != "algo_config"}),
    "total_steps a string": _json(lambda c: {**c, "total_steps": "many"}),
    "seed a string": _json(lambda c: {**c, "seed": "one"}),
    "algo sac": _json(lambda c: {**c, "algo": "sac"}),
    "env unknown": _json(lambda c: {**c, "env": "nope-v0"}),
    "weighting bogus": _json(lambda c: {**c, "weighting": "bogus"}),
    "ranges inverted": _json(lambda c: {**c, "ranges": c["ranges"][::-1]}),
    "num_envs 0": _json(lambda c: {**c, "algo_config": {**c["algo_config"], "num_envs": 0}}),
    "reward_names short": _json(lambda c: {**c, "reward_names": c["reward_names"][:3]}),
    # what the weighting's from_config reads (issue 32): one line naming it, not a KeyError
    "missing queue_len": _json(lambda c: {k: v for k, v in c.items() if k != "queue_len"}),
    "static weights all zero": _json(lambda c: {**c, "weighting": "static", "weights": [0.0] * 10}),
    "dwa temperature true": _json(lambda c: {**c, "weighting": "dwa", "params": {"temperature": True}})}


def damages(r="run", other="ddpg", csvs=("metrics.csv", "weights.csv", "losses.csv")):
    """``{what: setup steps}``: each file of the run in ``r`` damaged in turn."""
    out = {f"checkpoint {k}": [("mut", f"{r}/checkpoint.npz", f)] for k, f in BLOB.items()}
    out["checkpoint missing"] = [("rm", f"{r}/checkpoint.npz")]
    out[f"checkpoint of the {other} run"] = [("graft", other, "checkpoint.npz", f"{r}/checkpoint.npz")]
    out.update({f"config {k}": [("mut", f"{r}/config.json", f)] for k, f in CONFIG_DAMAGE.items()})
    out.update({f"{n} {kind}": [("rm", f"{r}/{n}") if kind == "missing" else ("mut", f"{r}/{n}", _csv(kind))]
                for n in csvs for kind in ("missing", "header", "cell", "short", "torn")})
    out.update({f"best.npz {k}": [("mut", f"{r}/best.npz", BLOB[k])] for k in ("truncated", "random")})
    return out


# --------------------------------------------------------------------------- checks: f(w, stderr)

def lines_of(path):
    """The complete lines of a file (a line still being written is left out)."""
    text = Path(path).read_text()
    return text[:text.rfind("\n") + 1].splitlines()


def kept_rows(run_dir):
    """What a resume must keep: each CSV's rows up to the checkpoint's step."""
    with np.load(os.path.join(run_dir, "checkpoint.npz")) as data:
        step = int(json.loads(str(data["global_step" if "global_step" in data.files else "json:global_step"])))
    return {n: [r for r in lines_of(os.path.join(run_dir, n))[1:] if float(r.split(",")[0]) <= step]
            for n in CSVS if os.path.isfile(os.path.join(run_dir, n))}


def sound(rel="out", keep=None):
    """A check: every CSV of ``rel`` has its steps in order and no row twice, and ``keep``
    (a fixture's name, or ``{csv: rows}``) as its first rows."""
    def check(w, err):
        old = keep or {}
        if isinstance(keep, str):
            old = {n: lines_of(os.path.join(FIX[keep], n))[1:] for n in CSVS
                   if os.path.isfile(os.path.join(FIX[keep], n))}
        for name in CSVS:
            path = os.path.join(w, rel, name)
            if not os.path.isfile(path):
                if name in old:
                    return f"{rel}/{name} is gone"
                continue
            body = lines_of(path)[1:]
            try:
                steps = [float(r.split(",")[0]) for r in body]
            except ValueError:
                return f"{rel}/{name} holds a row that is not numbers"
            if steps != sorted(steps):
                return f"{rel}/{name}: steps out of order"
            if name != "metrics.csv" and len(set(body)) != len(body):  # two episodes may tie
                return f"{rel}/{name}: {len(body) - len(set(body))} rows twice"
            if body[:len(old.get(name, []))] != old.get(name, []):
                return f"{rel}/{name}: rows that were there are lost or changed"
        return None
    return check


def torn(name, fixture="ppo"):
    """A resume over a torn last line: one notice naming the file, its other rows kept."""
    def check(w, err):
        notices = [x for x in err.splitlines() if x.startswith("notice:")]
        if len(notices) != 1 or name not in notices[0]:
            return f"{len(notices)} notice lines naming {name}, expected 1"
        if lines_of(os.path.join(w, "run", name)) != lines_of(os.path.join(FIX[fixture], name))[:-1]:
            return f"{name} is not its rows before the torn line"
        return sound("run")(w, err)
    return check


# --------------------------------------------------------------------------- the catalogue

@dataclass
class Case:
    name: str
    entry: str
    argv: list
    expect: str = "refused"  # "refused", "works" or "stops"
    setup: tuple = ()
    code: int = 0  # the exit status of "stops"
    check: object = None  # works, stops: f(w, stderr) -> what is wrong, or None
    shared: bool = False  # may write the repository's docs/data or runs/: hash them, run alone
    special: object = None  # concurrency and signals: f(case, w) -> (outcome, why, last line)
    timeout: float = 60
    env: dict = None  # environment variables of this case (the shell's settings)


CASES = []


def C(name, entry, argv, expect="refused", setup=(), **kw):
    assert all(c.name != name for c in CASES), name
    CASES.append(Case(name, entry, list(argv), expect, tuple(setup), **kw))


def show(v):
    return v if v else "''"


HUGE, TEN = "9" * 30, lambda x: ",".join([x] * 10)  # Lunar Lander has 10 components


def without(argv, opt):
    """``argv`` without ``opt`` and its value: a case that gives ``opt`` tests its value, not
    the refusal of an option given twice."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a == opt:
            skip = True
        elif not a.startswith(opt + "="):
            out.append(a)
    return out


LUNAR_ = ["lunar", "--total-steps", "512", "--quiet"]
LUNAR, SOCCER = LUNAR_ + ["--out", "{W}/out"], ["soccer", "--total-steps", "200", "--quiet", "--out", "{W}/out"]
STATIC = ["--weighting=static", "--weights=" + TEN("0.1")]
RESUME, EVAL = ["--resume", "{W}/run", "--quiet"], ["{W}/run", "--episodes", "1", "--policy", "greedy"]
PPO, DDPG, SWEEP = ("cp", "ppo", "run"), ("cp", "ddpg", "run"), ("cp", "sweep", "sw")

# train: each option with what a careless user types. Chosen: a count too large to allocate
# or to hold in int64 is refused; a seed is any integer >= 0 however large (works, below).
for opt, values in {
        "--total-steps": ["x", "", "-1", "0", "1.5", "nan", HUGE], "--seed": ["x", "", "1.5", "-1", "-" + HUGE],
        "--num-envs": ["x", "", "0", "-1", "10000000"], "--tau": ["x", "nan", "inf", "-0.1", "1", "1.5"],
        "--queue-len": ["x", "0", "-1", HUGE], "--floor": ["x", "nan", "-0.1", "0.1", "1"],  # < 1/N
        "--checkpoint-every": ["x", "", "0", "-1", HUGE], "--weighting": ["dyn", "", "STATIC"],
        "--adv-norm": ["best", ""], "--ranges": ["x", "", "0:1", TEN("1:0"), TEN("nan:1"), TEN("0:0")],
        "--env": ["", "nope-v0", "nosuchmodule:Nope-v0", "CartPole-v1", "dylam/LunarLanderStrat-v99"]}.items():
    for v in values:
        C(f"train {opt}={show(v)}", "train", without(LUNAR, opt) + [f"{opt}={v}"], timeout=30)
for v in ["x", "", "1,2", TEN("nan"), TEN("-1"), TEN("0")]:  # all zero: nothing to learn from
    C(f"train static --weights={show(v)}", "train", LUNAR + ["--weighting=static", f"--weights={v}"])

# train --set: each field of PPOConfig and DDPGConfig with a wrong type and out-of-range
# values. Chosen out of range: entropy or value coefficients below 0, an Adam epsilon or a
# hidden gain of 0, a sigma decay above 1, a network too large to allocate.
PPO_SET = {
    "learning_rate": ["fast", "0", "-1e-3", "1e400"], "anneal_lr": ["maybe"], "adam_eps": ["x", "0"],
    "num_envs": ["four", "0"], "num_steps": ["1.5", "0"], "num_minibatches": ["x", "0", "4096"],
    "update_epochs": ["x", "0"], "gamma": ["x", "-1", "1.5"], "gae_lambda": ["x", "2"],
    "clip_coef": ["x", "-1"], "clip_vloss": ["maybe"], "ent_coef": ["x", "-1"], "vf_coef": ["x", "-1"],
    "max_grad_norm": ["x", "0", "-1"], "adv_norm": ["best", ""], "hidden": ["64,x", "0", "", "100000,100000"],
    "log_heads": ["sometimes"], "dtype": ["float16", ""]}
DDPG_SET = {
    "actor_hidden": ["x", "0"], "critic_hidden": ["256,x", ""], "actor_lr": ["x", "0", "-1"],
    "critic_lr": ["x", "0"], "adam_eps": ["x", "-1"], "gamma": ["x", "-1", "2"],
    "soft_update_rate": ["x", "0", "2"], "batch_size": ["x", "0"], "buffer_size": ["x", "0"],
    "learning_starts": ["x", "-1"], "env_steps_per_update": ["x", "0"],
    "vector_steps_per_iteration": ["x", "0"], "num_envs": ["x", "0"], "noise_theta": ["x", "-1"],
    "noise_mu": ["x"], "sigma_init": ["x", "-1"], "sigma_decay": ["x", "-1", "2"],
    "sigma_decay_every": ["x", "0"], "sigma_min": ["x", "-1"], "max_grad_norm": ["x", "0", "-1"],
    "actor_output_gain": ["x"], "critic_output_gain": ["x"], "hidden_gain": ["x", "0"],
    "dtype": ["double"], "checkpoint_replay": ["x"]}
for algo, base, table in (("ppo", LUNAR, PPO_SET), ("ddpg", SOCCER, DDPG_SET)):
    for key, values in table.items():
        for v in values:
            C(f"train {algo} --set {key}={show(v)}", "train", base + ["--set", f"{key}={v}"])

# train: options that do not apply, collide or contradict each other
for name, argv in {
        "--ranges with static": LUNAR + STATIC + ["--ranges=" + TEN("-1:1")],
        "--ranges with scalar": LUNAR + ["--weighting=scalar", "--ranges=" + TEN("-1:1")],
        "--ranges auto with static": LUNAR + STATIC + ["--ranges=auto"],
        "--adv-norm with soccer": SOCCER + ["--adv-norm=joint"],
        "--tau with scalar": LUNAR + ["--weighting=scalar", "--tau=0.5"],
        "--queue-len with static": LUNAR + STATIC + ["--queue-len=5"],
        "--floor with scalar": LUNAR + ["--weighting=scalar", "--floor=0.01"],
        "--weights with dylam": LUNAR + STATIC[1:], "static without --weights": LUNAR + STATIC[:1],
        "--set num_envs and --num-envs": LUNAR + ["--num-envs=2", "--set", "num_envs=4"],
        "--set adv_norm and --adv-norm": LUNAR + ["--adv-norm=none", "--set", "adv_norm=joint"],
        "the same --set key twice": LUNAR + ["--set", "gamma=0.9", "--set", "gamma=0.8"],
        "--seed twice": LUNAR + ["--seed", "1", "--seed", "2"],
        "--ranges twice": LUNAR + ["--ranges=" + TEN("-1:1"), "--ranges=" + TEN("-2:1")],
        "--ranges split by a space": LUNAR + ["--ranges", TEN("-1:1") + ",", "-1:1"],
        "--weights split by a space": LUNAR + STATIC[:1] + ["--weights", "0.1,", "0.1"],
        "--set a DDPG field on PPO": LUNAR + ["--set", "actor_lr=3e-4"],
        "--set a PPO field on DDPG": SOCCER + ["--set", "clip_coef=0.1"],
        "--set without =": LUNAR + ["--set", "gamma"], "--set =0.9": LUNAR + ["--set", "=0.9"],
        "--set unknown key": LUNAR + ["--set", "nosuch=1"],
        "ddpg batch_size > buffer_size": SOCCER + ["--set", "batch_size=512", "--set", "buffer_size=256"],
        "ddpg learning_starts > buffer_size": SOCCER + ["--set", "buffer_size=100", "--set",
                                                       "learning_starts=200"],
        "no preset, no --env": ["--total-steps=512", "--out={W}/out"], "unknown preset": ["moon"] + LUNAR[1:],
        "empty preset": [""] + LUNAR[1:], "two presets": ["lunar"] + SOCCER,
        "unknown option": LUNAR + ["--lr=3e-4"], "--seed without a value": LUNAR + ["--seed"]}.items():
    C(f"train {name}", "train", argv)

# train --out: paths that cannot be written, another run's files, docs/data (also through a
# symlink). Chosen: a directory of unrelated files is no run, so a new run may go there.
for name, out, setup in (
        ("/proc/...", "/proc/dylam_fuzz", []), ("a regular file", "{W}/file", [("put", "file", "x")]),
        ("under a regular file", "{W}/file/sub", [("put", "file", "x")]),
        *[(f"over a run's {n} only", "{W}/old", [("graft", "ppo", n, f"old/{n}")])
          for n in ("config.json", "metrics.csv", "best.npz", "checkpoint.npz")]):
    C(f"train --out {name}", "train", LUNAR_ + ["--out", out], setup=setup)
for name, out, setup in (("''", "", []), ("docs/data/_fuzz", "{DOCS}/_fuzz_train", []),
                         ("docs/data", "{DOCS}", []),
                         ("a symlink into docs/data", "{W}/link/_fuzz", [("link", "link", DOCS)])):
    C(f"train --out {name}", "train", LUNAR_ + ["--out", out], setup=setup, shared=True)

# train: what works
for name, argv in {
        "lunar": LUNAR, "soccer": SOCCER, "GridWorld": LUNAR + ["--env=dylam/GridWorld-v0"],
        "CartPole scalar": LUNAR + ["--env=CartPole-v1", "--weighting=scalar"],
        "Pendulum scalar (DDPG)": SOCCER + ["--env=Pendulum-v1", "--weighting=scalar"],
        "static weights": LUNAR + STATIC, "scalar": LUNAR + ["--weighting=scalar"],
        "--ranges auto": LUNAR + ["--ranges=auto"], "--seed 0": LUNAR + ["--seed=0"],
        "--seed huge": LUNAR + ["--seed=" + HUGE],
        "--checkpoint-every 2**62": LUNAR + ["--checkpoint-every=" + str(2 ** 62)],
        "--total-steps 1_000": without(LUNAR, "--total-steps") + ["--total-steps=1_000"], "lunar-thesis": ["lunar-thesis"] + LUNAR[1:],
        "--set hidden, dtype": LUNAR + ["--set", "hidden=32,32", "--set", "dtype=float64"],
        "--set max_grad_norm=none": SOCCER + ["--set", "max_grad_norm=none"]}.items():
    C(f"train works: {name}", "train", argv, "works", check=sound())
C("train works: --out over unrelated files", "train", LUNAR, "works", [("put", "out/notes.txt", "mine")],
  check=sound())

# train --resume: each option it would ignore is refused, and so is a --total-steps below the
# step it reached (it would silently do nothing); --checkpoint-every applies to the resumed run
# (run_config.py's design: a new rhythm of checkpoints changes no result)
for opt in ["--seed=5", "--weighting=static", "--weights=" + TEN("0.1"), "--ranges=" + TEN("-1:1"), "--tau=0.5",
            "--queue-len=5", "--floor=0.01", "--adv-norm=joint", "--num-envs=2", "--env=dylam/GridWorld-v0",
            "--out={W}/other", "--set=gamma=0.9", "lunar", "--total-steps=1000"]:
    C(f"train --resume with {opt[:24]}", "train", RESUME + [opt], setup=[PPO])
C("train --resume works: --checkpoint-every=2048", "train", RESUME + ["--checkpoint-every=2048"],
  "works", setup=[PPO])
for name, path, setup in (("a missing dir", "{W}/nope", []), ("a file", "{W}/file", [("put", "file", "x")]),
                          ("an empty dir", "{W}/empty", [("mkdir", "empty")]), ("''", "", []),
                          ("a sweep's dir", "{W}/sw", [SWEEP])):
    C(f"train --resume {name}", "train", ["--resume", path, "--quiet"], setup=setup)
C("train --resume a docs/data run", "train", ["--resume", "{DOCS}/ppo_lunar/dylam__1"], shared=True)
C("train --resume works: longer", "train", RESUME + ["--total-steps=14000"], "works", [PPO],
  check=sound("run", "ppo"))
C("train --resume works: finished", "train", RESUME, "works", [PPO], check=sound("run", "ppo"))
C("train --resume works: ddpg longer", "train", RESUME + ["--total-steps=2400"], "works", [DDPG],
  check=sound("run", "ddpg"))

# each file of a finished run damaged in turn: refused, but for a torn last line (a kill
# during a write), dropped with one notice. A damaged best.npz is refused too (chosen).
PPO_DAMAGE = {**damages(), "best.npz of the ddpg run": [("graft", "ddpg", "checkpoint.npz", "run/best.npz")]}
DDPG_DAMAGE = {k: v for k, v in damages(other="ppo").items() if k in (
    "checkpoint truncated", "checkpoint of the ppo run", "config not JSON", "metrics.csv torn",
    "weights.csv header", "losses.csv short")}
for algo, fixture, table in (("", PPO, PPO_DAMAGE), (" ddpg", DDPG, DDPG_DAMAGE)):
    for what, setup in table.items():
        is_torn = what.endswith("torn")
        C(f"train --resume{algo}, {what}", "train", RESUME, "works" if is_torn else "refused", [fixture, *setup],
          check=torn(what.split()[0], fixture[1]) if is_torn else None)

# evaluate: the damaged files it reads are refused. Chosen: a CSV it never reads, or a
# damaged best.npz while it evaluates the final policy, changes nothing (works).
for what, setup in PPO_DAMAGE.items():
    reads = what.startswith("config") or what.startswith("checkpoint")
    extra = ["--checkpoint=best"] if what.startswith("best") else []
    if reads or extra or what in ("metrics.csv header", "losses.csv torn"):
        C(f"evaluate{' ' * bool(extra)}{' '.join(extra)}, {what}", "evaluate", EVAL + extra,
          "refused" if reads or extra else "works", [PPO, *setup])
C("evaluate works: best.npz truncated, final", "evaluate", EVAL, "works", [PPO, *PPO_DAMAGE["best.npz truncated"]])
for name, extra, setup in (
        ("--episodes 0", ["--episodes=0"], []), ("--episodes -1", ["--episodes=-1"], []),
        ("--episodes x", ["--episodes=x"], []), ("--seed x", ["--seed=x"], []), ("--seed -1", ["--seed=-1"], []),
        ("--policy junk", ["--policy=junk"], []), ("--checkpoint junk", ["--checkpoint=junk"], []),
        ("--checkpoint best without best.npz", ["--checkpoint=best"], [("rm", "run/best.npz")]),
        ("--gif into a missing dir", ["--gif={W}/nope/ep.gif"], []),
        ("--gif a directory", ["--gif={W}/gifdir"], [("mkdir", "gifdir")]),
        ("--gif without .gif", ["--gif={W}/ep"], []), ("--gif ''", ["--gif="], [])):
    C(f"evaluate {name}", "evaluate", EVAL + extra, setup=[PPO, *setup])
C("evaluate --policy sampled on DDPG", "evaluate", ["{W}/run", "--episodes=1", "--policy=sampled"], setup=[DDPG])
C("evaluate --checkpoint best on DDPG without one", "evaluate", EVAL + ["--checkpoint=best"], setup=[DDPG])
for name, path, setup in (("a missing path", "{W}/nope", []), ("an empty dir", "{W}/empty", [("mkdir", "empty")]),
                          ("a file", "{W}/file", [("put", "file", "x")]), ("a sweep's dir", "{W}/sw", [SWEEP])):
    C(f"evaluate {name}", "evaluate", [path, "--episodes=1"], setup=setup)
C("evaluate a docs/data run", "evaluate", ["{DOCS}/ppo_lunar/dylam__1", "--episodes=1"], shared=True)
C("evaluate works: ppo", "evaluate", ["{W}/run", "--episodes=2"], "works", [PPO])
C("evaluate works: ddpg", "evaluate", ["{W}/run", "--episodes=1"], "works", [DDPG])
C("evaluate works: best", "evaluate", EVAL + ["--checkpoint=best"], "works", [PPO])
C("evaluate works: --gif", "evaluate", EVAL + ["--gif={W}/ep.gif"], "works", [PPO], timeout=180,
  check=lambda w, err: None if os.path.getsize(os.path.join(w, "ep.gif")) else "ep.gif is empty")

# sweep. Chosen: a directory holding another run, or a run whose files are damaged, is
# refused before anything runs (as train --out over another run; docs: the sweep's table)
SW = ["soccer-tau", "--only", "DyLam_tau0", "--seeds", "1", "--total-steps", "200", "--out", "{W}/sw"]
GRID = ["soccer-grid", "--only", "DyLam", "--seeds", "1", "--total-steps", "1600", "--out", "{W}/sw"]
for name, argv, setup in (
        ("unknown sweep", ["soccer-moon"] + SW[1:], []), ("empty sweep name", [""] + SW[1:], []),
        *[(f"--only {show(v)}", SW[:1] + [f"--only={v}"] + SW[3:], [])
          for v in ("Nope", "", ",", "DyLam_tau0,Nope")],
        *[(f"{o} {v[:30]}", without(SW, o) + [f"{o}={v}"], []) for o, vs in (
            ("--seeds", ("0", "-1", "x", "101", "1-100000000", "0-1000", "1-" + HUGE, "-5-100000000",
                         ",".join(map(str, range(1001))))),
            ("--total-steps", ("-1", "0", "x", HUGE)),
            ("--checkpoint-every", ("0",)),
            ("--workers", ("0", "x")), ("--preset", ("lunar", "junk")), ("--backend", ("junk",)),
            ("--address", ("auto",)), ("--cpus-per-run", ("2",)), ("--sync-every", ("5", "x"))) for v in vs],
        ("--backend ray --sync-every -1", SW + ["--backend=ray", "--sync-every=-1"], []),
        ("--backend ray --address and --workers", SW + ["--backend=ray", "--address=auto", "--workers=2"], []),
        ("--out a regular file", SW[:-1] + ["{W}/file"], [("put", "file", "x")]),
        ("--out under a regular file", SW[:-1] + ["{W}/file/sub"], [("put", "file", "x")]),
        ("--out /proc/...", SW[:-1] + ["/proc/dylam_fuzz"], []),
        ):
    C(f"sweep {name}", "sweep", argv, setup=setup)
# a sweep over a directory it must not touch runs the other runs and reports that one FAILED:
# exit 1, as docs/experiments.md says (not 2: the command itself was good)
for name, setup in (("over another run", [SWEEP, ("rm", "sw/DyLam__1"), ("cp", "ppo", "sw/DyLam__1")]),
                    *[(f"over a run with {what}", [SWEEP, *damages("sw/DyLam__1")[what]])
                      for what in ("config not JSON", "metrics.csv header", "checkpoint truncated")]):
    C(f"sweep {name}", "sweep", GRID, "stops", setup, code=1)
C("sweep --out ''", "sweep", SW[:-1] + [""], shared=True)
C("sweep --out docs/data/_fuzz", "sweep", SW[:-1] + ["{DOCS}/_fuzz_sweep"], shared=True)
C("sweep works: new", "sweep", SW, "works", check=sound("sw/DyLam_tau0__1"))
C("sweep works: rerun of a finished sweep", "sweep", GRID, "works", [SWEEP], check=sound("sw/DyLam__1"))

# a refused --out leaves nothing behind (issue 32): longer than a path may be, or a part
# longer than a file name may be, refused before any directory is made
DEEP, WIDE = "{W}/" + "/".join(["d" * 200] * 25), "{W}/" + "x" * 300
for what, out in (("too long", DEEP), ("with a part too long", WIDE)):
    C(f"train --out {what}", "train", LUNAR_ + ["--out", out])
    C(f"sweep --out {what}", "sweep", SW[:-1] + [out])
    C(f"run_summary --out {what}", "run_summary", ["--out", out, "{W}/run"], setup=[PPO])
    C(f"thesis_figures --out {what}", "thesis_figures", ["--out", out, "{W}/sw"], setup=[SWEEP])

# the weighting methods' own options. Chosen: --param is refused for a method without
# parameters, and a flag a method does not read is refused, as --tau is for static weights.
for name, extra in (("dwa --param temperature=x", ["--weighting=dwa", "--param", "temperature=x"]),
                    ("dwa --param temperature=0", ["--weighting=dwa", "--param", "temperature=0"]),
                    ("dwa --param temperature=nan", ["--weighting=dwa", "--param", "temperature=nan"]),
                    ("dwa --param temperature", ["--weighting=dwa", "--param", "temperature"]),
                    ("dwa --param lr=1 (not dwa's)", ["--weighting=dwa", "--param", "lr=1"]),
                    ("dwa --param twice", ["--weighting=dwa", "--param", "temperature=1", "--param",
                                           "temperature=2"]),
                    ("uniform --param lr=1", ["--weighting=uniform", "--param", "lr=1"]),
                    ("lagrangian --ranges auto", ["--weighting=lagrangian", "--ranges=auto"]),
                    ("lagrangian --param lr=-1", ["--weighting=lagrangian", "--param", "lr=-1"]),
                    ("dwa --tau 0.5", ["--weighting=dwa", "--tau=0.5"]),
                    ("uniform --weights", ["--weighting=uniform", "--weights=" + TEN("0.1")])):
    C(f"train {name}", "train", LUNAR + extra, timeout=30)
C("train works: lagrangian", "train", LUNAR + ["--weighting=lagrangian", "--param", "lr=0.1"], "works",
  check=sound("out"))

# compare. Chosen: a summary without the facts of --target is refused (its metrics.csv is
# smoothed, so the exact numbers cannot be read from it), as is a directory without runs.
for name, argv, setup in (("a missing path", ["{W}/nope"], []), ("a file", ["{W}/file"], [("put", "file", "x")]),
                          ("no paths", [], []), ("an empty dir", ["{W}/empty"], [("mkdir", "empty")]),
                          ("--reference nope", ["{W}", "--reference=nope"], [PPO]),
                          ("--target nan", ["{W}", "--target=nan"], [PPO]),
                          ("--reps 0", ["{W}", "--reps=0"], [PPO]),
                          ("--seed x", ["{W}", "--seed=x"], [PPO])):
    C(f"compare {name}", "compare", argv, setup=setup)

# run_summary and thesis_figures. Chosen: two runs of one name (one summary written over the
# other; one seed counted twice) and a directory without runs are refused; a torn last line
# or a damaged checkpoint, which neither needs, still works.
for entry, out, runs, fixture, r in (("run_summary", "{W}/sum", "{W}/run", PPO, "run"),
                                     ("thesis_figures", "{W}/figs", "{W}/sw", SWEEP, "sw/DyLam__1")):
    pre = ["--out", out]
    for name, argv, setup in (
            ("a missing path", pre + ["{W}/nope"], []), ("a file", pre + ["{W}/file"], [("put", "file", "x")]),
            ("no paths", pre, []), ("an empty dir", pre + ["{W}/empty"], [("mkdir", "empty")]),
            *[(f"a run with {what}", pre + [runs], [fixture, *damages(r)[what]]) for what in (
                "config not JSON", "config a list", "config missing env", "metrics.csv header", "metrics.csv cell",
                "weights.csv short", "losses.csv header", "metrics.csv missing")],
            ("--out a regular file", ["--out", "{W}/file", runs], [("put", "file", "x"), fixture]),
            ("--loss-window 0", pre + ["--loss-window=0", runs], [fixture]),
            ("--loss-window x", pre + ["--loss-window=x", runs], [fixture]),
            ("the same dir twice", pre + [runs, runs], [fixture])):
        C(f"{entry} {name}", entry, argv, setup=setup)
    C(f"{entry} --out ''", entry, ["--out=", runs], setup=[fixture], shared=True)  # relative paths
    for what in ("metrics.csv torn", "checkpoint truncated"):
        C(f"{entry} works: a run with {what}", entry, pre + [runs], "works", [fixture, *damages(r)[what]])
for name in ("--points=0", "--points=x", "--points=-1", "--window=0", "--window=x", "--target=nan", "--target=inf",
             "--target=-inf", "--target=x"):
    C(f"run_summary {name}", "run_summary", ["--out", "{W}/sum", "{W}/run", name], setup=[PPO])
C("run_summary two runs of one name", "run_summary", ["--out", "{W}/sum", "{W}/a/run", "{W}/b/run"],
  setup=[("cp", "ppo", "a/run"), ("cp", "ddpg", "b/run")])
C("run_summary --out the run itself", "run_summary", ["--out", "{W}", "{W}/run"], setup=[PPO])
C("run_summary without --out", "run_summary", ["{W}/run"], setup=[PPO])
C("run_summary a sweep's dir", "run_summary", ["--out", "{W}/sum", "{W}/sw"], setup=[SWEEP])
C("run_summary works", "run_summary", ["--out", "{W}/sum", "{W}/ppo", "{W}/ddpg"], "works",
  [("cp", "ppo", "ppo"), ("cp", "ddpg", "ddpg")])
C("run_summary --points 1", "run_summary", ["--out", "{W}/sum", "--points=1", "{W}/run"], setup=[PPO])  # a curve needs 2
C("run_summary works: --out docs/data/_fuzz", "run_summary", ["--out", "{DOCS}/_fuzz_sum", "{W}/run"], "works",
  [PPO], shared=True)  # the one command that may write docs/data
for name, argv, setup in (
        ("--loss-window 1", ["--loss-window=1"], []), ("--loss-window -5", ["--loss-window=-5"], []),
        ("two sweeps with the same run", ["{W}/sw2"], [("cp", "sweep", "sw2")]),
        ("a Lunar Lander run as Balanced", [], [("rm", "sw/Balanced__1"), ("cp", "ppo", "sw/Balanced__1")])):
    C(f"thesis_figures {name}", "thesis_figures", ["--out", "{W}/figs", "{W}/sw"] + argv, setup=[SWEEP, *setup])
C("thesis_figures --out docs/data/_fuzz", "thesis_figures", ["--out", "{DOCS}/_fuzz_fig", "{W}/sw"],
  setup=[SWEEP], shared=True)
C("thesis_figures works", "thesis_figures", ["--out", "{W}/figs", "{W}/sw"], "works", [SWEEP])
C("thesis_figures works: default --out", "thesis_figures", ["{W}/sw"], "works", [SWEEP])

# notebooks/execute.py: names that are no notebook, files that are none, a bad --timeout
# (with a scratch notebook, so that nothing of the repository runs if it is accepted); a
# failing cell stops with status 1 and one line, the notebook left as it was
TINY = json.dumps({"cells": [{"cell_type": "code", "execution_count": None, "id": "a1", "metadata": {},
                              "outputs": [], "source": ["print(1 + 1)"]}], "metadata": {},
                   "nbformat": 4, "nbformat_minor": 5})
for name, argv, setup in (
        ("nope", ["nope"], []), ("''", [""], []), ("a missing .ipynb", ["{W}/missing.ipynb"], []),
        ("a text file", ["{W}/x.txt"], [("put", "x.txt", "hello")]),
        ("a junk .ipynb", ["{W}/bad.ipynb"], [("put", "bad.ipynb", "not a notebook")]),
        ("an empty .ipynb", ["{W}/empty.ipynb"], [("put", "empty.ipynb", "")]),
        ("a JSON list .ipynb", ["{W}/list.ipynb"], [("put", "list.ipynb", "[1, 2]")]),
        ("a directory .ipynb", ["{W}/d.ipynb"], [("mkdir", "d.ipynb")]),
        ("--check a junk .ipynb", ["--check", "{W}/bad.ipynb"], [("put", "bad.ipynb", "{")]),
        ("unknown option", ["--fast", "{W}/tiny.ipynb"], [("put", "tiny.ipynb", TINY)]),
        *[(f"--timeout {show(v)}", [f"--timeout={v}", "{W}/tiny.ipynb"], [("put", "tiny.ipynb", TINY)])
          for v in ("x", "-1", "0", "nan", "inf", "")]):
    C(f"execute {name}", "execute", argv, setup=setup)
C("execute a failing cell", "execute", ["{W}/fail.ipynb"], "stops", code=1, timeout=120,
  setup=[("put", "fail.ipynb", TINY.replace("print(1 + 1)", "1 / 0"))])
C("execute a dead kernel", "execute", ["{W}/dead.ipynb"], "stops", code=1, timeout=120,
  setup=[("put", "dead.ipynb", TINY.replace("print(1 + 1)", "import os; os._exit(1)"))])
C("execute works: --check ch1", "execute", ["--check", "ch1"], "works")
C("execute works: a scratch notebook", "execute", ["{W}/tiny.ipynb"], "works", [("put", "tiny.ipynb", TINY)],
  timeout=120)


# A user's own environment (issue 32): tests/broken_envs.py registers one environment per
# broken reward contract (its names are data here: nothing of the project is imported). What
# it declares, or its first step, is refused before anything is written; a step that breaks
# later stops the run with one line, exit 1 and a checkpoint, and the CSVs sound.
BROKEN = "tests.broken_envs:"
for name in ("RangesRows", "Ranges1D", "RangesInverted", "RangesNaN", "NamesFew", "NamesRepeated",
             "NamesEmpty", "RewardSpace2D", "FloatReward", "StrFlag", "RaisesFirst",
             "NamesNotColumns", "RangesStrings", "NaNReward", "NaNObs", "FlagSeven", "TermString",
             "SysExitFirst", "ResetNoInfo", "ResetObsOnly", "NeedsPackage", "NeedsBox2D"):
    C(f"train own-env: broken {name}", "train", ["--env", f"{BROKEN}{name}-v0", "--total-steps", "600",
                                              "--quiet", "--out", "{W}/out"])
    C(f"check_env own-env: broken {name}", "check_env", [f"{BROKEN}{name}-v0", "--episodes", "5"],
      "refused" if name.startswith("Needs") else "stops", code=1)


def checkpointed(rel="out"):
    """A check: ``rel`` has a checkpoint, and its CSVs are sound."""
    def check(w, err):
        if not os.path.isfile(os.path.join(w, rel, "checkpoint.npz")):
            return "no checkpoint"
        return sound(rel)(w, err)
    return check


for name in ("LongerReward", "ObsShape", "FlagLater", "Raises", "FloatLater", "FlagSevenLater",
             "TermNoneLater", "SysExit", "ResetNoInfoLater", "ResetObsOnlyLater", "NaNObsLater"):
    C(f"train own-env: {name} mid-run", "train", ["--env", f"{BROKEN}{name}-v0", "--total-steps", "6000",
                                              "--quiet", "--out", "{W}/out"], "stops", code=1,
      check=checkpointed(), timeout=120)
    C(f"check_env own-env: {name} mid-episodes", "check_env", [f"{BROKEN}{name}-v0"], "stops", code=1)
for name in ("LongerRewardCont", "RaisesCont"):
    C(f"train own-env: ddpg {name} mid-run", "train",
      ["--env", f"{BROKEN}{name}-v0", "--total-steps", "3000", "--set", "learning_starts=100",
       "--set", "batch_size=32", "--quiet", "--out", "{W}/out"], "stops", code=1,
      check=checkpointed(), timeout=120)
C("check_env own-env: a NaN reward mid-episodes", "check_env", [f"{BROKEN}NaNLater-v0"], "stops",
  code=1)
C("train own-env: an ImportError of the module itself", "train",
  ["--env", "tests.raises_on_import:X-v0", "--out", "{W}/out"])
C("check_env own-env: Gymnasium's checker fails", "check_env", [f"{BROKEN}Unseeded-v0", "--episodes", "5"],
  "stops", code=1)
# ids as a user types them: without the module, a module that is not there, a namespace
# that is not; and --ranges whose value starts with '-' (no '=')
for env in ("mo-lunar-lander-v3", "resource-gathering-v0", "tests.nosuch:X-v0", "nosuchspace/X-v0",
            "dylam/Nope-v0", "mo_gymnasium:nope-v0"):
    C(f"train own-env: --env {env}", "train", LUNAR_[1:] + ["--env", env, "--out", "{W}/out"])
    C(f"check_env own-env: {env}", "check_env", [env])
for v in ("", "0", "-1", "x", HUGE):
    C(f"check_env own-env: --episodes={show(v)}", "check_env", ["dylam/GridWorld-v0", f"--episodes={v}"])
C("check_env own-env: --seed=-1", "check_env", ["dylam/GridWorld-v0", "--seed=-1"])
C("check_env own-env: no id", "check_env", [])
C("check_env own-env works: the grid world", "check_env", ["dylam/GridWorld-v0", "--episodes", "20"], "works")
C("check_env own-env works: LunarLanderStrat", "check_env", ["dylam/LunarLanderStrat-v0", "--episodes", "5"],
  "works")
C("check_env own-env works: MO-Gymnasium's lander", "check_env",
  ["mo_gymnasium:mo-lunar-lander-v3", "--episodes", "5"], "works")
C("train own-env works: --ranges -1:0,... without '='", "train", LUNAR + ["--ranges", TEN("-1:1")], "works",
  check=sound())
# --names (issue 32): as many as the components, non-empty, CSV-safe, none twice, --env only
for v in ("a", "a,b,c", "a,a", "a,", ",", "", "a,b c", 'a,"b"', "a,b\nc"):
    C(f"train own-env: --names={show(v)!r}", "train", ["--env", "dylam/GridWorld-v0", "--total-steps", "512",
                                                 "--quiet", "--out", "{W}/out", f"--names={v}"])
C("train own-env: --names with a preset", "train", LUNAR + ["--names=" + TEN("a")])
C("train own-env: --names with a scalar reward", "train", LUNAR_[1:] + ["--env=CartPole-v1", "--weighting=scalar",
                                                                      "--names=a", "--out", "{W}/out"])
C("train --resume with --names", "train", RESUME + ["--names=" + TEN("a")], setup=[PPO])
C("train own-env works: --names", "train", ["--env", "dylam/GridWorld-v0", "--total-steps", "512", "--quiet",
                                           "--out", "{W}/out", "--names", "fuel,goal"], "works",
  check=lambda w, err: sound()(w, err) or (None if lines_of(os.path.join(w, "out", "weights.csv"))[0]
                                           == "step,lambda_fuel,lambda_goal" else "not the names given"))
C("train own-env: --ranges -1:0 of the wrong length", "train", LUNAR + ["--ranges", "-1:0"])
C("train own-env: --weights -1,... without '='", "train", LUNAR + ["--weighting=static", "--weights",
                                                              TEN("-0.1")])


def then(first, second, code):
    """Run ``first`` (``(entry, argv)``, to work), then ``second``; expect ``code`` and one
    line from the second."""
    def go(case, w):
        rc, err = run(first[0], fill(first[1], w), case.timeout)
        outcome = verdict(first[0], rc, err, 0, case.timeout)
        if outcome[0] != "ok":
            return outcome[0], "the first command: " + outcome[1], last_of(err)
        rc, err = run(second[0], fill(second[1], w), case.timeout)
        return (*verdict(second[0], rc, err, code, case.timeout), last_of(err))
    return go


def _without_seed(data):
    """A checkpoint as PPO wrote it before it stored its seed."""
    with np.load(io.BytesIO(data)) as z:
        return _npz(**{k: z[k] for k in z.files if k != "json:counters/seed"})


# Whose checkpoint (issue 32): another seed's PPO run has the same shapes; its seed tells it
OTHER_SEED = {n: ("graft", "ppo2", n, f"run/{n}") for n in ("checkpoint.npz", "best.npz")}
C("train --resume, checkpoint of another seed's run", "train", RESUME + ["--total-steps=14000"],
  setup=[PPO, OTHER_SEED["checkpoint.npz"]])
C("evaluate, checkpoint of another seed's run", "evaluate", EVAL, setup=[PPO, OTHER_SEED["checkpoint.npz"]])
C("evaluate --checkpoint best, best.npz of another seed's run", "evaluate", EVAL + ["--checkpoint=best"],
  setup=[PPO, OTHER_SEED["best.npz"]])
NO_SEED = ("mut", "run/checkpoint.npz", _without_seed)
C("train --resume works: a checkpoint without its seed (older PPO)", "train", RESUME + ["--total-steps=14000"],
  "works", [PPO, NO_SEED], check=sound("run", "ppo"))
C("evaluate works: a checkpoint without its seed (older PPO)", "evaluate", EVAL, "works", [PPO, NO_SEED])


def _actor_times(factor):
    """A checkpoint whose actor's weight matrices are multiplied by ``factor`` (nan: NaN)."""
    def how(data):
        with np.load(io.BytesIO(data)) as z:
            state = {k: z[k] for k in z.files}
        for k in [k for k in state if k.startswith("actor/") and k.endswith(".W")]:
            state[k] = (state[k] * factor).astype(state[k].dtype)
        return _npz(**state)
    return how


# A NaN policy (issue 32): NaN weights are refused before any episode (a damaged checkpoint);
# finite weights whose action overflows mid-episode stop with one line, exit 1
for algo, fixture in (("", PPO), (" ddpg", DDPG)):
    C(f"evaluate{algo}, an actor of NaN weights", "evaluate", ["{W}/run", "--episodes=1"],
      setup=[fixture, ("mut", "run/checkpoint.npz", _actor_times(np.nan))])
C("run_summary --evaluate, an actor of NaN weights", "run_summary", ["--out", "{W}/sum", "--evaluate=1", "{W}/run"],
  setup=[PPO, ("mut", "run/checkpoint.npz", _actor_times(np.nan))])
C("evaluate ddpg, an action that overflows mid-episode", "evaluate", ["{W}/run", "--episodes=1"], "stops",
  [DDPG, ("mut", "run/checkpoint.npz", _actor_times(1e20))], code=1)


C("evaluate own-env: the env breaks mid-episodes", "evaluate", [], "stops", code=1, timeout=120,
  special=then(("train", ["--env", f"{BROKEN}Raises-v0", "--total-steps", "600", "--quiet", "--out",
                          "{W}/out"]), ("evaluate", ["{W}/out", "--episodes", "400"]), 1))


# The shell's MPLBACKEND (issue 32): one matplotlib does not know is refused at once by every
# command that draws (nothing trained, no episode played); one it knows but cannot show (no
# display), or a command that draws nothing, works
BAD_MPL = {"MPLBACKEND": "nonsense"}
for name, entry, argv, setup in (
        ("train", "train", LUNAR, []), ("train --dry-run", "train", LUNAR + ["--dry-run"], []),
        ("train --resume", "train", RESUME + ["--total-steps=14000"], [PPO]),
        ("evaluate --gif", "evaluate", EVAL + ["--gif={W}/ep.gif"], [PPO]),
        ("thesis_figures", "thesis_figures", ["--out", "{W}/figs", "{W}/sw"], [SWEEP])):
    C(f"{name}: MPLBACKEND=nonsense", entry, argv, setup=setup, env=BAD_MPL)
C("evaluate works: MPLBACKEND=nonsense without --gif", "evaluate", EVAL, "works", [PPO], env=BAD_MPL)
C("run_summary works: MPLBACKEND=nonsense", "run_summary", ["--out", "{W}/sum", "{W}/run"], "works", [PPO],
  env=BAD_MPL)
C("train works: MPLBACKEND=tkagg without a display", "train", LUNAR, "works", check=sound(),
  env={"MPLBACKEND": "tkagg", "DISPLAY": ""})


# --------------------------------------------------------------------------- concurrency, signals

def one_line(entry, err, refusal):
    # the notebook kernel's own log lines ("[IPKernelApp] WARNING | ...") are not the program's
    lines = [x for x in err.splitlines() if x.strip() and not x.startswith(("warning:", "[IPKernelApp]"))]
    return len(lines) == 1 and (not refusal or lines[0].startswith(prog(entry) + ": error: "))


def last_of(err):
    lines = [x for x in err.splitlines() if x.strip()]
    return lines[-1] if lines else ""


def verdict(entry, rc, err, want, timeout):
    """The outcome of a process that should exit ``want`` (2: with one ``PROG: error:``)."""
    if rc is None:
        return "TIMEOUT", f"no end in {timeout:.0f} s"
    rc = 128 - rc if rc < 0 else rc  # killed by signal N: the shell's status 128 + N
    if "Traceback" in err:
        return "TRACEBACK", f"exit {rc}"
    if rc != want:
        return "WRONG", f"exit {rc}, expected {want}"
    if want and not one_line(entry, err, want == 2):
        return "MULTILINE", f"{len(err.splitlines())} stderr lines"
    return "ok", ""


def race(entry, argv, rel):
    """Two processes with the same arguments at once: one works, the other is refused."""
    def go(case, w):
        ps = [spawn(entry, fill(argv, w)) for _ in range(2)]
        (a, ea), (b, eb) = [finish(p, case.timeout) for p in ps]
        if a == 2:
            (a, ea), (b, eb) = (b, eb), (a, ea)  # a: the one that should work
        outcome = verdict(entry, a, ea, 0, case.timeout)
        outcome = outcome if outcome[0] != "ok" else verdict(entry, b, eb, 2, case.timeout)
        why = outcome[0] == "ok" and sound(rel)(w, "")
        return ("WRONG", why, "") if why else (*outcome, last_of(ea + eb))
    return go


def signalled(entry, argv, sigs, code, second=None, rerun=None, rel="D"):
    """Start ``argv``; once ``rel`` has a checkpoint, run ``second`` (to be refused) and send
    ``sigs`` (after a SIGKILL, ``rerun`` must work and keep the rows up to the checkpoint);
    expect ``code``, one line and sound CSVs."""
    def go(case, w):
        p, t = spawn(entry, fill(argv, w)), time.time()
        while (not os.path.exists(os.path.join(w, rel, "checkpoint.npz")) and p.poll() is None
               and time.time() < t + 60):
            time.sleep(0.05)
        if second is not None:
            rc, err = run(second[0], fill(second[1], w), case.timeout)
            outcome = verdict(second[0], rc, err, 2, case.timeout)
            if outcome[0] != "ok":
                p.send_signal(signal.SIGTERM)
                finish(p, case.timeout)
                return outcome[0], "the second writer: " + outcome[1], last_of(err)
        time.sleep(0.5)
        for s in sigs:
            p.send_signal(s)  # the process alone: a sweep's child must notice by itself
            time.sleep(0.1)
        rc, err = finish(p, case.timeout)
        keep = None
        if rerun is not None:
            t = time.time()  # a sweep's child stops by itself once its parent is gone
            while entry == "sweep" and os.path.exists(os.path.join(w, rel, ".lock")) and time.time() < t + 30:
                time.sleep(0.1)
            keep = kept_rows(os.path.join(w, rel))
            rc, err = run(entry, fill(rerun, w), case.timeout)
        outcome = verdict(entry, rc, err, code, case.timeout)
        if outcome[0] == "ok" and not os.path.isfile(os.path.join(w, rel, "checkpoint.npz")):
            outcome = "WRONG", "no checkpoint"
        why = outcome[0] == "ok" and sound(rel, keep)(w, err)
        return ("WRONG", why, last_of(err)) if why else (*outcome, last_of(err))
    return go


LONG = ["lunar", "--total-steps", "200000", "--checkpoint-every", "1024", "--quiet", "--out", "{W}/D"]
KILL = ["lunar", "--total-steps", "8192", "--checkpoint-every", "2048", "--quiet", "--out", "{W}/D"]
LONG_SW = SW[:6] + ["100000", "--checkpoint-every", "400", "--out", "{W}/sw"]
KILL_SW, SWD = LONG_SW[:6] + ["4000"] + LONG_SW[7:], "sw/DyLam_tau0__1"
for name, entry, go, setup in (
        ("train: two --out D at once", "train", race("train", LUNAR_ + ["--out", "{W}/D"], "D"), []),
        ("train: two --resume D at once", "train", race("train", RESUME + ["--total-steps=14000"], "run"), [PPO]),
        ("train: --resume D while D trains", "train",
         signalled("train", LONG, [signal.SIGTERM], 143, ("train", ["--resume", "{W}/D"])), []),
        ("train: --out D while D trains", "train",
         signalled("train", LONG, [signal.SIGTERM], 143, ("train", LUNAR_ + ["--out", "{W}/D"])), []),
        ("train: SIGTERM mid-run", "train", signalled("train", LONG, [signal.SIGTERM], 143), []),
        ("train: SIGINT mid-run", "train", signalled("train", LONG, [signal.SIGINT], 130), []),
        ("train: SIGTERM twice", "train", signalled("train", LONG, [signal.SIGTERM] * 2, 143), []),
        ("train: ddpg SIGTERM mid-run", "train",
         signalled("train", ["soccer"] + LONG[1:], [signal.SIGTERM], 143), []),
        ("train: kill -9 then --resume", "train",
         signalled("train", KILL, [signal.SIGKILL], 0, rerun=["--resume", "{W}/D", "--quiet"]), []),
        ("sweep: two sweeps on one --out", "sweep", race("sweep", SW, SWD), []),
        ("sweep: SIGTERM mid-run", "sweep", signalled("sweep", LONG_SW, [signal.SIGTERM], 130, rel=SWD), []),
        ("sweep: kill -9 then rerun", "sweep",
         signalled("sweep", KILL_SW, [signal.SIGKILL], 0, rerun=KILL_SW, rel=SWD), [])):
    C(name, entry, [], "works", setup, special=go, timeout=150)




def ctrl_c(entry, argv, lib="numpy", after=0.0):
    """Start ``argv``; once its process has mapped a shared library whose path holds ``lib``
    (numpy: its imports have begun; Box2D: Lunar Lander is made), or once the path ``lib``
    exists if it starts with ``{W}/`` (a directory it makes as its work begins), and
    ``after`` seconds more, Ctrl-C: exit 130 and one line, ``PROG: interrupted``."""
    def started(p, w):
        if lib.startswith("{W}/"):
            return os.path.exists(fill([lib], w)[0])
        try:
            with open(f"/proc/{p.pid}/maps") as f:
                return lib in f.read()
        except OSError:
            return False

    def go(case, w):
        p, t = spawn(entry, fill(argv, w)), time.time()
        while p.poll() is None and time.time() < t + 60 and not started(p, w):
            time.sleep(0.002)
        time.sleep(after)
        p.send_signal(signal.SIGINT)
        rc, err = finish(p, case.timeout)
        outcome = verdict(entry, rc, err, 130, case.timeout)
        if outcome[0] == "ok" and not err.startswith(prog(entry) + ": interrupted"):
            outcome = "WRONG", "not PROG: interrupted"
        return (*outcome, last_of(err))
    return go


# Ctrl-C in every command (issue 32): while the libraries load, and amid its work
for entry, argv, setup in (("train", LUNAR, []), ("evaluate", EVAL, [PPO]), ("sweep", SW, []),
                           ("compare", ["{DOCS}/lunar_compare"], []),
                           ("run_summary", ["--out", "{W}/sum", "{W}/run"], [PPO]),
                           ("thesis_figures", ["--out", "{W}/figs", "{W}/sw"], [SWEEP]),
                           ("check_env", ["dylam/LunarLanderStrat-v0"], [])):
    C(f"{entry}: Ctrl-C while loading", entry, [], "stops", setup, code=130, special=ctrl_c(entry, argv))
for name, entry, argv, setup, lib, after in (
        ("evaluate: Ctrl-C mid-episodes", "evaluate", ["{W}/run", "--episodes", "100000"], [PPO], "Box2D", 0.5),
        ("evaluate: ddpg Ctrl-C mid-episodes", "evaluate", ["{W}/run", "--episodes", "100000"], [DDPG],
         "numpy", 4),
        ("run_summary: Ctrl-C mid --evaluate", "run_summary", ["--out", "{W}/sum", "--evaluate", "100000",
                                                             "{W}/run"], [PPO], "Box2D", 0.5),
        ("compare: Ctrl-C mid-bootstrap", "compare", ["{DOCS}/lunar_compare", "--reps", "1000000"], [],
         "numpy", 1.5),
        ("thesis_figures: Ctrl-C mid-drawing", "thesis_figures", ["--out", "{W}/figs", "{W}/sw"], [SWEEP],
         "{W}/figs", 0),
        ("check_env: Ctrl-C mid-episodes", "check_env", ["dylam/LunarLanderStrat-v0", "--episodes", "100000"],
         [], "Box2D", 1)):
    C(name, entry, [], "stops", setup, code=130, special=ctrl_c(entry, argv, lib, after))


# --------------------------------------------------------------------------- running

def snapshot(dirs):
    """``{path: sha256 | "dir" | "link:target"}`` of everything under ``dirs`` but ``.lock``."""
    seen = {}
    for top in dirs:
        for base, subdirs, files in os.walk(top):
            seen[base] = "dir"
            for n in subdirs + files:
                path = os.path.join(base, n)
                if os.path.islink(path):
                    seen[path] = "link:" + os.readlink(path)
                elif n in files and n != ".lock":
                    with open(path, "rb") as f:
                        seen[path] = hashlib.sha256(f.read()).hexdigest()
    return seen


def run_case(case, scratch):
    w = os.path.join(scratch, "cases", f"{CASES.index(case):03d}")
    os.makedirs(w)
    prepare(w, case.setup)
    if case.special:
        return case.special(case, w)
    tops = {t: set(os.listdir(t)) for t in (ROOT, DOCS, RUNS) if case.shared and os.path.isdir(t)}
    before = snapshot([w] + [DOCS] * case.shared)
    rc, err = run(case.entry, fill(case.argv, w), case.timeout, case.env)
    after = snapshot([w] + [DOCS] * case.shared)
    left = [os.path.join(t, n) for t, names in tops.items() if os.path.isdir(t)
            for n in os.listdir(t) if n not in names]  # what it left in the repository: removed
    for path in left:
        shutil.rmtree(path) if os.path.isdir(path) and not os.path.islink(path) else os.remove(path)
    want = {"refused": 2, "works": 0}.get(case.expect, case.code)
    outcome = verdict(case.entry, rc, err, want, case.timeout)
    if want == 2 and outcome[0] == "ok":
        diff = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k)) + left
        if diff:
            where = os.path.relpath(diff[0], w) if diff[0].startswith(w) else diff[0]
            outcome = "CHANGED", f"{where} changed" + (f" (+{len(diff) - 1})" * (len(diff) > 1))
    elif outcome[0] == "ok" and case.check:
        why = case.check(w, err)
        outcome = ("WRONG", why) if why else outcome
    return (*outcome, last_of(err))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--only", default="", metavar="PATTERN", help="only the cases whose name holds PATTERN")
    p.add_argument("--list", action="store_true", help="print the case names and exit")
    p.add_argument("--jobs", type=int, default=2, help="cases at a time (default 2)")
    p.add_argument("--keep", action="store_true", help="keep the scratch directory")
    args = p.parse_args(argv)
    cases = [c for c in CASES if args.only in c.name]
    if args.list:
        print("\n".join(f"{c.entry:<15}{c.expect:<9}{c.name}" for c in cases))
        return 0
    t0, scratch = time.perf_counter(), tempfile.mkdtemp(prefix="fuzz_cli_")
    docs, top = snapshot([DOCS]), sorted(os.listdir(ROOT))
    results = {}

    def one(case):
        results[case.name] = outcome = run_case(case, scratch)
        if outcome[0] != "ok":
            print(f"{outcome[0]:<10} {case.name}: {outcome[1]} | {outcome[2][:200]}", flush=True)
    try:
        for name, (entry, argv) in FIXTURES.items():
            FIX[name] = os.path.join(scratch, "fixtures", name)
            rc, err = run(entry, argv.split() + ["--out", FIX[name]], 300)
            if rc != 0:
                sys.exit(f"fuzz_cli.py: the fixture {name!r} failed (exit {rc}): {last_of(err)}")
        print(f"{len(cases)} cases, {args.jobs} at a time; fixtures made in {time.perf_counter() - t0:.0f} s "
              f"in {scratch}", flush=True)
        with ThreadPoolExecutor(max(1, args.jobs)) as pool:
            list(pool.map(one, [c for c in cases if not c.shared]))
        for case in (c for c in cases if c.shared):
            one(case)
    finally:
        if not args.keep:
            shutil.rmtree(scratch, ignore_errors=True)
    if snapshot([DOCS]) != docs or sorted(os.listdir(ROOT)) != top:
        print("warning: docs/data or the repository's top is not as it was (git status)")
    print(f"\n{'entry point':<16}{'cases':>6}{'expected':>10}" + "".join(f"{o.lower():>11}" for o in OUTCOMES))
    for entry in ENTRIES + ("total",):
        mine = [results[c.name][0] for c in cases if entry in ("total", c.entry)]
        if mine:
            print(f"{entry:<16}{len(mine):>6}{mine.count('ok'):>10}"
                  + "".join(f"{mine.count(o):>11}" for o in OUTCOMES))
    counts = [results[c.name][0] for c in cases]
    print(f"\n{len(counts)} cases: {counts.count('ok')} as expected"
          + "".join(f", {counts.count(o)} {o.lower()}" for o in OUTCOMES if counts.count(o))
          + f" ({time.perf_counter() - t0:.0f} s" + (f"; scratch kept in {scratch})" if args.keep else ")"))
    return 0 if counts.count("ok") == len(counts) else 1


if __name__ == "__main__":
    sys.exit(main())
