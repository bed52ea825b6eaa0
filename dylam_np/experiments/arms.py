"""The arms' settings, as data: Table 1 as printed, the smoothing of Table 2 rescaled, the seeds
settings are chosen on and reported on, and what each search tried and chose (the tuned static
weights, the plain-PPO and the rivals' searches, DyLam's mean weights as a control). Why each
value is what it is: ``docs/experiments.md``; which sweep runs which arm: ``sweeps.py``."""
import numpy as np

from ..runs.presets import preset_algo_config
from ..runs.run_dir import WEIGHTS, read_table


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


TUNED_PPO_NAME = "ppo0"
"""The candidate of ``lunar-ppo-search`` (plain PPO on Gymnasium's reward) with the highest
IQM final return over the tuning seeds 1-5, ``best_static``'s rule (docs/data/lunar_ppo_search;
a test recomputes it). It is the first candidate, RL Zoo's own settings: none of the eight
random draws around them beat them on the tuning seeds."""


TUNED_PPO = ppo_candidates()[int(TUNED_PPO_NAME[len("ppo"):])]
"""The tuned plain PPO's hyperparameters (``--set`` pairs). Being ``PPO_ZOO``, its
report-seed runs are the ``scalar_zoo`` arm of ``lunar-compare`` (and DyLam on them,
``dylam_zoo``), which ran before the search; the search chose on the tuning seeds only."""


TUNED_PPO_SUM_NAME = "ppo0"
"""The same search on the sum of the ten components (``lunar-ppo-search-sum``,
docs/data/lunar_ppo_search_sum), by the same rule: RL Zoo's settings again, though no
candidate lands there. Its report-seed runs are ``scalar_sum_zoo``, made before the search."""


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


MO_LUNAR = "mo_gymnasium:mo-lunar-lander-v3"
"""MO-Gymnasium's Lunar Lander with a vector reward (landing, shaping, two fuels)."""


MO_LUNAR_RANGES = "-100:100,-100:150,-100:0,-100:0"
"""Its DyLam ranges, a designer's reading of the reward's definition (``studies/auto_ranges.py``).
Against Gymnasium's scripted lander (``studies/mo_lunar_heuristic.py``, 20 episodes) they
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
