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

from ..runs.presets import PRESETS, preset_algo_config
from .arms import (ABLATION_STEPS, DWA_TEMPERATURES, DYLAM_MEAN_WEIGHTS, LAGRANGIAN_LRS,
                   MO_LUNAR, MO_LUNAR_RANGES, PPO_ZOO, RANGE_SHIFTS, REPORT_SEEDS, RIVAL_FLOORS,
                   SMOOTH_TAU, SMOOTH_TAU_SCALED, SOCCER_TUNED_STATIC, TABLE_1, TUNED_STATIC,
                   TUNING_SEEDS, VSS3V3_MOVE1, ppo_candidates, shifted_ranges, static_candidates)


def _same_ranges(saved, text):
    """Whether a config.json's ``ranges`` are the ``--ranges`` text ``text``."""
    if text == "auto" or saved == "auto":
        return saved == text
    from ..runs.options import parse_ranges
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


from envs.ranges import VSS_STRAT  # noqa: E402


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
                            Experiment("dylam_mean_weights", "static", DYLAM_MEAN_WEIGHTS),
                            # plain PPO with RL Baselines3 Zoo's published LunarLander
                            # settings (chosen by that project, not on these seeds), on
                            # Gymnasium's reward and on the sum of the ten components, and
                            # DyLam given the same settings
                            Experiment("scalar_zoo", "scalar", sets=PPO_ZOO),
                            Experiment("scalar_sum_zoo", "scalar_sum", sets=PPO_ZOO),
                            Experiment("dylam_zoo", "dylam", sets=PPO_ZOO)),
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
    # ranges a designer reads off its reward definition (studies/auto_ranges.py)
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


