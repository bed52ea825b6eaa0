"""The experiments as data: Table 1's grid, the smoothing ablation, DyLam against its rivals.

An ``Experiment`` is one arm (a weighting method and its settings), run for several seeds
by ``sweep.py`` through the real command line; ``SWEEPS`` names the sets of arms a sweep
runs (``Sweep``: on which presets, seeds and measures), and ``summarise_run`` /
``summarise_lunar_run`` / ``mean_stderr`` are the measures it reports.
Why the values are what they are (Table 1 as printed, the smoothed tau of Table 2) is in
``docs/experiments.md``.
"""
import json
import math
import os
from dataclasses import dataclass

import numpy as np

from .config import preset_algo_config
from .presets import PRESETS
from .run_dir import METRICS, WEIGHTS, read_table

COMPONENTS = ("Move", "Ball", "Energy", "Goal")

# Table 1 of the thesis, "Grid Search table for the static lambda vector" (Section 5.1.1):
# the weights of (Move, Ball, Energy, Goal), exactly as printed (three *_double rows sum to
# 1.16; docs/errata.md item 21).
TABLE_1 = {
    "Balanced":      (0.2500, 0.2500, 0.2500, 0.2500),
    "Move_double":   (0.4000, 0.2000, 0.2000, 0.2000),
    "Move_half":     (0.1428, 0.2857, 0.2857, 0.2857),
    "Move_null":     (0.0000, 0.3333, 0.3333, 0.3333),
    "Ball_double":   (0.2400, 0.4400, 0.2400, 0.2400),
    "Ball_half":     (0.2857, 0.1428, 0.2857, 0.2857),
    "Ball_null":     (0.3333, 0.0000, 0.3333, 0.3333),
    "Energy_double": (0.2400, 0.2400, 0.4400, 0.2400),
    "Energy_half":   (0.2857, 0.2857, 0.1428, 0.2857),
    "Energy_null":   (0.3333, 0.3333, 0.0000, 0.3333),
    "Goal_double":   (0.2400, 0.2400, 0.2400, 0.4400),
    "Goal_half":     (0.2857, 0.2857, 0.2857, 0.1428),
    "Goal_null":     (0.3333, 0.3333, 0.3333, 0.0000),
}

SMOOTH_TAU = 0.99999
"""DyLam's smoothing factor with smoothing (Table 2; once per DDPG gradient step)."""

THESIS_SOCCER_RUN = {"total_steps": 8_000_000, "learning_starts": 100_000,
                     "env_steps_per_update": 20}
"""The thesis's soccer runs: Fig. 13's ~8M steps, Table 2's warm-up and update rate."""

ABLATION_STEPS = 300_000
"""Environment steps of each run of the smoothing ablation (2 seeds, ``docs/results.md``)."""


def gradient_steps(total_steps, learning_starts, env_steps_per_update, **_):
    """DDPG's gradient steps in a run, each one update of DyLam's weights (errata item 6)."""
    return (total_steps - learning_starts) // env_steps_per_update


def tau_for_run(tau, updates, run_updates):
    """The smoothing factor whose time constant ``1 / (1 - tau)`` is the same fraction of
    ``run_updates`` weight updates as ``tau``'s is of ``updates`` (docs/experiments.md)."""
    return 1.0 - (1.0 - tau) * updates / run_updates


SMOOTH_TAU_SCALED = round(tau_for_run(
    SMOOTH_TAU, gradient_steps(**THESIS_SOCCER_RUN),
    gradient_steps(ABLATION_STEPS, **preset_algo_config("soccer"))), 7)
"""Table 2's smoothing rescaled to the ablation's 300k-step run: 0.9999455."""

GOAL_WINDOW = 100
"""Episodes averaged by the goal score and the Move return (the thesis's running mean)."""


def _same_ranges(saved, text):
    """Whether a config.json's ``ranges`` are the ``--ranges`` text ``text``."""
    if text == "auto" or saved == "auto":
        return saved == text
    from .validation import parse_ranges
    return saved is not None and np.allclose(saved, parse_ranges(text), rtol=0, atol=1e-12)


@dataclass(frozen=True)
class Experiment:
    """One arm: a weighting method and its settings, run for several seeds."""

    name: str
    weighting: str
    """A ``--weighting`` name (``weighting.METHODS``)."""
    weights: tuple = None
    """The static weights, one per reward component."""
    tau: float = None
    """DyLam's smoothing factor; None keeps the preset's."""
    preset: str = None
    """The train preset of this arm's runs; None: the sweep's."""
    params: tuple = ()
    """The method's parameters, ``(("temperature", 2.0),)``; () keeps its defaults."""
    ranges: str = None
    """``--ranges`` (``"auto"``, or ``lo:hi,...``); None keeps the environment's."""
    env: str = None
    """``--env``: the environment of this arm's runs; None keeps the preset's."""
    floor: float = None
    """DyLam's ``--floor`` under every weight; None keeps the preset's."""
    sets: tuple = ()
    """Hyperparameters over the preset's, ``(("gamma", 0.999),)``: ``--set gamma=0.999``."""

    def train_args(self):
        """The arm's options of ``python -m dylam_np.train PRESET``."""
        args = ["--weighting", self.weighting]
        if self.env is not None:
            args += ["--env", self.env]
        if self.weights is not None:
            args += ["--weights", ",".join(repr(float(w)) for w in self.weights)]
        if self.tau is not None:
            args += ["--tau", repr(float(self.tau))]
        if self.ranges is not None:
            args += [f"--ranges={self.ranges}"]
        if self.floor is not None:
            args += ["--floor", repr(float(self.floor))]
        for key, value in self.params:
            args += ["--param", f"{key}={float(value)!r}"]
        for key, value in self.sets:
            text = str(value).lower() if isinstance(value, bool) else repr(value)
            args += ["--set", f"{key}={text}"]
        return args

    def conflicts_with(self, config, seed, preset=None):
        """Why a run directory's ``config.json`` is not this experiment's (with ``preset``'s
        hyperparameters, if given), or None."""
        if config.get("weighting") != self.weighting:
            return f"weighting {config.get('weighting')!r}, expected {self.weighting!r}"
        env = self.env
        if env is None and (self.preset or preset) in PRESETS:  # the preset's environment
            env = PRESETS[self.preset or preset]["env"]
        if env is not None and config.get("env") != env:
            return f"env {config.get('env')!r}, expected {env!r}"
        if self.weights is not None and not np.allclose(config.get("weights") or [],
                                                        self.weights, rtol=0, atol=1e-12):
            return f"weights {config.get('weights')}, expected {list(self.weights)}"
        if self.tau is not None and not math.isclose(config.get("tau", math.nan), self.tau,
                                                     rel_tol=0, abs_tol=1e-15):
            return f"tau {config.get('tau')}, expected {self.tau}"
        if self.floor is not None and config.get("floor") != float(self.floor):
            return f"floor {config.get('floor')}, expected {self.floor}"
        if self.ranges is not None and not _same_ranges(config.get("ranges"), self.ranges):
            return f"ranges {config.get('ranges')!r}, expected {self.ranges!r}"
        for key, value in self.params:
            if (config.get("params") or {}).get(key) != float(value):
                return f"{key} {(config.get('params') or {}).get(key)}, expected {value}"
        if config.get("seed") != seed:
            return f"seed {config.get('seed')}, expected {seed}"
        saved = config.get("algo_config")
        preset = self.preset or preset
        if preset is not None and saved is not None:
            expected = json.loads(json.dumps(dict(preset_algo_config(preset, self.weighting),
                                                  **dict(self.sets))))
            differ = sorted(k for k in expected if saved.get(k) != expected[k])
            if differ:
                return f"not the {preset} preset's {', '.join(differ[:3])}"
        return None


@dataclass(frozen=True)
class Sweep:
    """A set of arms run together: on which presets, with which seeds, measured how."""

    experiments: tuple
    presets: tuple
    """The ``--preset`` choices of the sweep; the first is the default."""
    out: str
    """The default directory of its run directories."""
    measure: str = "soccer"
    """``soccer`` (goal score, Move return) or ``lunar`` (first step at 200, return, landing)."""
    seeds: tuple = (1, 2, 3)
    """The default seeds."""
    total_steps: int = None
    """The default budget of each run; None: the preset's."""

    def __iter__(self):
        return iter(self.experiments)


TUNING_SEEDS = (1, 2, 3, 4, 5)
"""The seeds on which settings may be chosen (docs/experiments.md, "The protocol")."""
REPORT_SEEDS = tuple(range(1001, 1011))
"""The seeds results are reported on; nothing is chosen by looking at them."""

RANGE_SHIFTS = (-0.5, -0.25, 0.25, 0.5)
"""The shifts of ``lunar-ranges``: each range moved by this share of its width."""


def shifted_ranges(share, ranges=None):
    """``--ranges`` text with every ``[R_min, R_max]`` of LunarLanderStrat (or ``ranges``,
    ``(N, 2)``) moved by ``share`` of its width, up for a positive share: a designer who set
    every range too high (or too low) by that much."""
    if ranges is None:
        from envs.ranges import LUNAR_LANDER_STRAT as ranges
    lo, hi = np.asarray(ranges, dtype=np.float64).T
    d = share * (hi - lo)
    return ",".join(f"{round(a, 9)!r}:{round(b, 9)!r}"
                    for a, b in zip((lo + d).tolist(), (hi + d).tolist()))


PRESET_TUNING_STEPS = (17 * 1 + 6 * 2 + 5 * 1 + 5 * 2) * 1_000_000
"""What choosing the lunar preset's levers cost on the tuning seeds, 44M environment steps:
docs/lunar_study.md's lever runs (17 of 1M and 6 of 2M) and the ten that settled tau 0 (five of
1M, five of 2M; docs/errata.md entry 39)."""

STATIC_SEARCH_SIZE = 8
"""Candidates of the tuned static arm's random search: 8 weight vectors x the 5 tuning seeds
x 1M steps is 40M steps, what choosing the lunar preset's three levers cost (docs/experiments.md)."""


def static_candidates(n=STATIC_SEARCH_SIZE, dim=10, seed=0):
    """The random search's weight vectors: ``n`` draws from the uniform distribution on the
    ``dim``-component simplex (Dirichlet(1, ..., 1)), rounded to 4 decimals, with a fixed
    seed so the search is data, not luck. ``(n, dim)``."""
    w = np.random.default_rng(seed).dirichlet(np.ones(dim), size=n)
    return np.round(w, 4)


TUNED_STATIC_NAME = "static6"
"""The candidate of ``lunar-static-search`` with the highest IQM final return over the
tuning seeds 1-5 (``best_static`` of docs/data/lunar_static_search; a test recomputes it)."""
TUNED_STATIC = tuple(static_candidates()[int(TUNED_STATIC_NAME[len("static"):])].tolist())
"""The tuned static arm's weights on LunarLanderStrat's ten components."""


#: RL Baselines3 Zoo's PPO hyperparameters for LunarLander (``hyperparams/ppo.yml``), over
#: Table 3's: 16 envs x 1024 steps, minibatches of 64, gamma 0.999, GAE lambda 0.98, a
#: constant learning rate of 3e-4 and no value clipping (its 4 epochs, entropy 0.01, clip
#: 0.2, value coefficient 0.5 and gradient norm 0.5 are Table 3's already).
PPO_ZOO = (("num_envs", 16), ("num_steps", 1024), ("num_minibatches", 256), ("gamma", 0.999),
           ("gae_lambda", 0.98), ("learning_rate", 3e-4), ("anneal_lr", False),
           ("clip_vloss", False))
#: The plain-PPO search space around it: the values each draw picks from (the learning rate
#: log-uniformly between its two bounds), 16 environments throughout.
PPO_SPACE = {"gamma": (0.99, 0.995, 0.999), "gae_lambda": (0.9, 0.95, 0.98),
             "num_steps": (128, 256, 512, 1024), "minibatch": (64, 128, 256, 512),
             "learning_rate": (1e-4, 1e-3), "anneal_lr": (True, False),
             "clip_vloss": (True, False)}
PPO_SEARCH_SIZE = 8
"""Random draws of the plain-PPO search besides RL Zoo's settings: 9 candidates x the 5
tuning seeds x 1M steps is 45M steps, at least the 44M that choosing the lunar preset's
levers cost (``PRESET_TUNING_STEPS``)."""


def ppo_candidates(n=PPO_SEARCH_SIZE, seed=0):
    """The plain-PPO search's hyperparameters, each a ``sets`` tuple: RL Zoo's
    (``PPO_ZOO``) first, then ``n`` draws from ``PPO_SPACE`` with a fixed seed (drawn
    before any of them ran), the learning rate rounded to two significant digits."""
    rng = np.random.default_rng(seed)
    found = [PPO_ZOO]
    for _ in range(n):
        pick = {k: v[rng.integers(len(v))] for k, v in PPO_SPACE.items() if k != "learning_rate"}
        lo, hi = np.log10(PPO_SPACE["learning_rate"])
        lr = float(f"{10 ** rng.uniform(lo, hi):.2g}")
        steps = int(pick["num_steps"])
        found.append((("num_envs", 16), ("num_steps", steps),
                      ("num_minibatches", 16 * steps // int(pick["minibatch"])),
                      ("gamma", float(pick["gamma"])), ("gae_lambda", float(pick["gae_lambda"])),
                      ("learning_rate", lr), ("anneal_lr", bool(pick["anneal_lr"])),
                      ("clip_vloss", bool(pick["clip_vloss"]))))
    return tuple(found)


def mean_weights(run_dirs):
    """DyLam's weights averaged over each run's ``weights.csv`` rows, then over the runs,
    rounded to 4 decimals: the static control for "moving the weights". ``(N,)``."""
    per_run = []
    for run in run_dirs:
        w = read_table(run, WEIGHTS)
        per_run.append(np.mean([w[k] for k in w if k.startswith("lambda_")], axis=1))
    return tuple(np.round(np.mean(per_run, axis=0), 4).tolist())


DYLAM_MEAN_WEIGHTS = (0.1986, 0.0237, 0.0296, 0.0248, 0.1159, 0.0513, 0.0327, 0.0743, 0.0787,
                      0.3702)
"""``mean_weights`` of the ``dylam`` arm of docs/data/lunar_compare (the report seeds
1001-1010): the ``dylam_mean_weights`` arm, DyLam's own weights held fixed (a test
recomputes them). Chosen from report-seed runs, so it is flagged where it is reported."""

#: The rivals' search on the tuning seeds: DWA's temperature and the Lagrangian's learning
#: rate, each without and with DyLam's floor of 0.02; 8 settings x 5 seeds x 1M steps is
#: 40M steps per method, the tuned static arm's budget.
DWA_TEMPERATURES = (0.5, 1.0, 2.0, 4.0)
LAGRANGIAN_LRS = (0.01, 0.05, 0.2, 1.0)
RIVAL_FLOORS = (0.0, 0.02)


def best_static(finals):
    """The tuned static arm's choice: ``finals`` maps each candidate's name to its runs'
    final returns on the tuning seeds; the name with the highest interquartile mean."""
    from .stats import iqm
    return max(sorted(finals), key=lambda name: iqm(np.asarray(finals[name], dtype=float)))


from envs.ranges import VSS_STRAT  # noqa: E402

MO_LUNAR = "mo_gymnasium:mo-lunar-lander-v3"
"""MO-Gymnasium's Lunar Lander with a vector reward (landing, shaping, two fuels)."""
MO_LUNAR_RANGES = "-100:100,-100:150,-100:0,-100:0"
"""Its DyLam ranges, a designer's reading of the reward's definition (``benchmarks/auto_ranges.py``).
Against Gymnasium's scripted lander (``benchmarks/mo_lunar_heuristic.py``, 20 episodes) they
are rough: its shaping return, 193 on average, lies above R_max = 150, and its main-engine
fuel, -96 on average (down to -311), at about R_min = -100."""

SOCCER_TUNED_STATIC = "Ball_double"
"""The soccer task's tuned static arm: the row of Table 1 with the highest goal score over
the tuning seeds 1-2 at 300k steps (``best_static`` of docs/data/soccer_grid; a test
recomputes it). Table 1 is the thesis's own search over static weights."""

VSS3V3_MOVE1 = "0:1,0:1,-2:-1,0:1"
"""VSSStrat's ranges with Move's R_max raised from 0.5 to 1 (``vss3v3-diagnosis``): among
opponents the preset's DyLam reads Move as nearly mastered (the median of its 100-episode Move
mean is 0.37-0.45 on the report seeds) and starves it (docs/vss3v3_study.md)."""

SOCCER = ("soccer", "soccer-table2", "soccer-vss", "soccer-vss-table2")
SWEEPS = {
    # Table 1's 13 static weight vectors (Figs. 8-12) and DyLam (Figs. 13-14)
    "soccer-grid": Sweep(tuple(Experiment(name, "static", w) for name, w in TABLE_1.items())
                         + (Experiment("DyLam", "dylam"),), SOCCER,
                         os.path.join("runs", "sweep_soccer_grid")),
    # the smoothing ablation of Section 5.2.5 (Fig. 18)
    "soccer-tau": Sweep((Experiment("DyLam_tau0", "dylam", tau=0.0),
                         Experiment("DyLam_smooth", "dylam", tau=SMOOTH_TAU),
                         Experiment("DyLam_smooth_scaled", "dylam", tau=SMOOTH_TAU_SCALED)),
                        SOCCER, os.path.join("runs", "sweep_soccer_tau")),
    # DyLam against its rivals on Lunar Lander, on the report seeds (docs/experiments.md)
    "lunar-compare": Sweep((Experiment("scalar", "scalar"),
                            Experiment("uniform", "uniform"),
                            Experiment("uniform_thesis", "uniform", preset="lunar-thesis"),
                            Experiment("static_tuned", "static", TUNED_STATIC),
                            Experiment("dylam_thesis", "dylam", preset="lunar-thesis"),
                            Experiment("dylam", "dylam"),
                            Experiment("dylam_auto", "dylam", ranges="auto"),
                            Experiment("dwa", "dwa", floor=0.0),
                            Experiment("lagrangian", "lagrangian", floor=0.0),
                            Experiment("dylam_mean_weights", "static", DYLAM_MEAN_WEIGHTS)),
                           ("lunar",), os.path.join("runs", "sweep_lunar_compare"),
                           measure="lunar", seeds=REPORT_SEEDS, total_steps=1_000_000),
    # Section 6.3's limitation measured: DyLam with every range shifted by a share of its width
    "lunar-ranges": Sweep(tuple(Experiment(f"dylam_shift{int(100 * k):+d}", "dylam",
                                           ranges=shifted_ranges(k))
                                for k in RANGE_SHIFTS), ("lunar",),
                          os.path.join("runs", "sweep_lunar_ranges"), measure="lunar",
                          seeds=REPORT_SEEDS[:5], total_steps=1_000_000),
    # the tuned static arm's random search over the simplex, on the tuning seeds only
    "lunar-static-search": Sweep(tuple(Experiment(f"static{k}", "static", tuple(w))
                                       for k, w in enumerate(static_candidates().tolist())),
                                 ("lunar",), os.path.join("runs", "sweep_lunar_static_search"),
                                 measure="lunar", seeds=TUNING_SEEDS, total_steps=1_000_000),
    # plain PPO tuned with DyLam's budget on the tuning seeds: RL Zoo's settings and 8 random
    # draws around them, on Gymnasium's reward and on the sum of the ten components
    **{name: Sweep(tuple(Experiment(f"ppo{k}", weighting, sets=sets)
                         for k, sets in enumerate(ppo_candidates())),
                   ("lunar",), os.path.join("runs", "sweep_" + name.replace("-", "_")),
                   measure="lunar", seeds=TUNING_SEEDS, total_steps=1_000_000)
       for name, weighting in (("lunar-ppo-search", "scalar"),
                               ("lunar-ppo-search-sum", "scalar_sum"))},
    # the rivals given the tuned static arm's budget on the tuning seeds
    "lunar-rival-search": Sweep(
        tuple(Experiment(f"dwa_T{t:g}_floor{f:g}", "dwa", floor=f, params=(("temperature", t),))
              for t in DWA_TEMPERATURES for f in RIVAL_FLOORS)
        + tuple(Experiment(f"lagrangian_lr{lr:g}_floor{f:g}", "lagrangian", floor=f,
                           params=(("lr", lr),)) for lr in LAGRANGIAN_LRS for f in RIVAL_FLOORS),
        ("lunar",), os.path.join("runs", "sweep_lunar_rival_search"), measure="lunar",
        seeds=TUNING_SEEDS, total_steps=1_000_000),
    # the same arms on another project's vector-reward Lunar Lander (MO-Gymnasium), with the
    # ranges a designer reads off its reward definition (benchmarks/auto_ranges.py)
    "mo-lunar-compare": Sweep(tuple(
        Experiment(name, weighting, env=MO_LUNAR, preset=preset,
                   ranges=None if weighting in ("scalar", "uniform") else ranges,
                   floor=0.0 if weighting in ("dwa", "lagrangian") else None)
        for name, weighting, ranges, preset in (
            ("scalar", "scalar", None, None), ("uniform", "uniform", None, None),
            ("uniform_thesis", "uniform", None, "lunar-thesis"),
            ("dylam", "dylam", MO_LUNAR_RANGES, None),
            ("dylam_thesis", "dylam", MO_LUNAR_RANGES, "lunar-thesis"),
            ("dylam_auto", "dylam", "auto", None),
            ("dwa", "dwa", MO_LUNAR_RANGES, None),
            ("lagrangian", "lagrangian", MO_LUNAR_RANGES, None))),
        ("lunar",), os.path.join("runs", "sweep_mo_lunar_compare"), measure="lunar",
        seeds=REPORT_SEEDS[:5], total_steps=1_000_000),
    # DyLam against its rivals on the reduced robot soccer (DDPG), on report seeds
    "vss-compare": Sweep((Experiment("scalar", "scalar"),
                          Experiment("uniform", "uniform"),
                          Experiment("static_tuned", "static", TABLE_1[SOCCER_TUNED_STATIC]),
                          Experiment("dylam", "dylam"),
                          Experiment("dylam_auto", "dylam", ranges="auto"),
                          Experiment("dwa", "dwa"),
                          Experiment("lagrangian", "lagrangian")),
                         ("soccer",), os.path.join("runs", "sweep_vss_compare"),
                         seeds=REPORT_SEEDS[:5], total_steps=ABLATION_STEPS),
    # issue 21's question in the thesis's own setting (3 against 3, rSoccer's VSS-v0):
    # DyLam against Table 1's Balanced weights, on report seeds at the preset's 2M steps
    "vss3v3-compare": Sweep((Experiment("Balanced", "static", TABLE_1["Balanced"]),
                             Experiment("DyLam", "dylam")),
                            ("soccer-vss",), os.path.join("runs", "sweep_vss3v3_compare"),
                            seeds=REPORT_SEEDS[:3]),
    # why DyLam trails Balanced there (docs/vss3v3_study.md), on the tuning seeds only: the
    # preset's DyLam, Move's R_max raised from 0.5 to 1, ranges read from the run (--ranges
    # auto) and a floor of 0.1 under every weight, each beside Balanced
    "vss3v3-diagnosis": Sweep((Experiment("Balanced", "static", TABLE_1["Balanced"]),
                               Experiment("DyLam", "dylam"),
                               Experiment("DyLam_move1", "dylam", ranges=VSS3V3_MOVE1),
                               Experiment("DyLam_auto", "dylam", ranges="auto"),
                               Experiment("DyLam_floor", "dylam", floor=0.1)),
                              ("soccer-vss",), os.path.join("runs", "sweep_vss3v3_diagnosis"),
                              seeds=TUNING_SEEDS[:2], total_steps=1_000_000),
    # Section 6.3's limitation on the soccer task: VSSStrat's ranges shifted
    "vss-ranges": Sweep(tuple(Experiment(f"dylam_shift{int(100 * k):+d}", "dylam",
                                         ranges=shifted_ranges(k, VSS_STRAT))
                              for k in RANGE_SHIFTS), ("soccer",),
                        os.path.join("runs", "sweep_vss_ranges"),
                        seeds=REPORT_SEEDS[:5], total_steps=ABLATION_STEPS),
}
DEFAULT_OUT = {name: sweep.out for name, sweep in SWEEPS.items()}


# --------------------------------------------------------------------------- measures

def summarise_run(run_dir, window=GOAL_WINDOW):
    """Goal score and Move return of a run: means over its last ``window`` episodes
    (NaN without episodes), with the episode count and the last logged step.
    ``run_dir.DamagedRunFile`` if its config.json or metrics.csv is damaged, or has no goal
    or Move column (not a soccer run)."""
    m = read_table(run_dir, METRICS, required=("goal", "return_Move"))
    if m is None:
        return {"goal": math.nan, "move": math.nan, "episodes": 0, "step": 0}
    n = m["step"].size
    last = slice(max(0, n - window), n)
    return {"goal": float(np.mean(m["goal"][last])) if n else math.nan,
            "move": float(np.mean(m["return_Move"][last])) if n else math.nan,
            "episodes": int(n), "step": int(m["step"][-1]) if n else 0}


def summarise_lunar_run(run_dir, window=GOAL_WINDOW, target=200.0):
    """What a Lunar Lander sweep reports of a run, exact from its per-episode rows
    (``run_summary.episode_facts``): the first step at which the ``window``-episode mean
    original return reaches ``target`` (None if never), the final mean return and landing
    rate (NaN for an environment that reports no landing, as MO-Gymnasium's), with the
    episode count and the last logged step. ``run_dir.DamagedRunFile`` if its files are
    damaged."""
    from .run_summary import episode_facts
    m = read_table(run_dir, METRICS, required=("original_return",))
    if m is None or m["step"].size == 0:
        return {"first": None, "final": math.nan, "landed": math.nan, "episodes": 0, "step": 0}
    f = episode_facts(m, window, (target,))
    return {"first": f["first_reach"][f"{target:g}"], "final": f["final_return"],
            "landed": f.get("final_success", math.nan), "episodes": f["episodes"],
            "step": f["last_step"]}


def mean_stderr(values):
    """Mean and standard error (std with ddof=1 over sqrt(n)) of the finite values; the
    error is NaN for fewer than two."""
    x = np.asarray([v for v in values if np.isfinite(v)], dtype=np.float64)
    if x.size == 0:
        return math.nan, math.nan
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size)) if x.size > 1 else math.nan
