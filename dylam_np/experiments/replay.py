"""DyLam replayed on a logged run: the weights it would have given the same episode returns with
other ranges, smoothing ``tau``, queue length ``E`` or floor (``recompute``, ``recompute_run``),
from a run directory's ``metrics.csv`` and ``config.json`` (``load_run``, ``dylam_ranges``). The
explorer (``figures/explorer.py``) draws it; Chapter 4 reads it."""
import dataclasses
import os

import numpy as np

from ..runs.run_dir import METRICS, WEIGHTS, is_summary, read_config, read_table
from ..weighting import METHODS, DyLam, inverse_score


@dataclasses.dataclass
class LoggedRun:
    """What the explorer needs of a DyLam run: ``returns[T, N]`` at ``steps[T]`` (the rows of
    its ``metrics.csv``), its ranges and settings, and the weights it logged."""

    name: str
    names: list
    steps: np.ndarray
    returns: np.ndarray
    r_min: np.ndarray
    r_max: np.ndarray
    tau: float
    queue_len: int
    floor: float
    summary: bool
    updates_per_row: float
    logged_steps: np.ndarray
    logged_lam: np.ndarray

    def index(self, component):
        """The column of ``component`` (a name); ``ValueError`` naming the valid ones."""
        if component not in self.names:
            raise ValueError(f"no component {component!r} in {self.name}; its components are "
                             f"{', '.join(self.names)}")
        return self.names.index(component)

    def defaults(self):
        """The settings nearest the run's own, per row: its ranges and floor, ``E = 1`` row
        on a summary (a row is a 100-episode mean already) or the run's ``E`` on a run
        directory (a row is an episode), and ``tau ** updates_per_row``, the run's smoothing
        with the same time constant counted in rows."""
        return {"r_min": self.r_min.copy(), "r_max": self.r_max.copy(),
                "tau": float(self.tau ** self.updates_per_row) if self.tau else 0.0,
                "queue_len": 1 if self.summary else self.queue_len, "floor": self.floor}

    def setting(self, component=None, **changes):
        """``defaults()`` with ``changes``: ``r_min``/``r_max`` (a number) of ``component``,
        ``tau``, ``queue_len`` or ``floor``."""
        s = self.defaults()
        for key, value in changes.items():
            if key in ("r_min", "r_max"):
                s[key][self.index(component)] = value
            elif key in s:
                s[key] = value
            else:
                raise ValueError(f"unknown setting {key!r}; the settings are r_min, r_max, "
                                 "tau, queue_len, floor")
        return s


def steps_per_update(config):
    """Environment steps between two of DyLam's weight updates: one rollout of PPO
    (``num_envs * num_steps``), one gradient step of DDPG (``env_steps_per_update``)."""
    algo = config.get("algo_config", {})
    if config.get("algo") == "ppo":
        return int(algo["num_envs"]) * int(algo["num_steps"])
    if config.get("algo") == "ddpg":
        return int(algo["env_steps_per_update"])
    raise ValueError(f"unknown algorithm {config.get('algo')!r} (expected 'ppo' or 'ddpg')")


def load_run(run_dir):
    """A DyLam run directory, or its summary (``docs/data``), as a ``LoggedRun``; the rows
    whose every component return is finite. ``ValueError`` (one line) unless it is a DyLam
    run with ranges set by hand and at least two such rows."""
    config = read_config(run_dir)
    r_min, r_max = dylam_ranges(config, repr(run_dir))
    names = list(config["reward_names"])
    metrics = read_table(run_dir, METRICS, config=config)
    weights = read_table(run_dir, WEIGHTS, config=config)
    returns = np.column_stack([metrics[f"return_{n}"] for n in names])
    keep = np.all(np.isfinite(returns), axis=1)
    steps = metrics["step"][keep]
    if steps.size < 2:
        raise ValueError(f"{run_dir!r} has {steps.size} row(s) of finite returns; the "
                         "explorer needs at least two")
    spacing = float(np.median(np.diff(steps)))
    return LoggedRun(
        name=os.path.basename(os.path.normpath(run_dir)), names=names, steps=steps,
        returns=returns[keep], r_min=r_min, r_max=r_max, tau=float(config["tau"]),
        queue_len=int(config["queue_len"]), floor=float(config.get("floor", 0.0)),
        summary=is_summary(config), updates_per_row=spacing / steps_per_update(config),
        logged_steps=weights["step"],
        logged_lam=np.column_stack([weights[f"lambda_{n}"] for n in names]))


@dataclasses.dataclass
class Recomputed:
    """What ``weighting.DyLam`` computed after each row: the smoothed queue mean ``r_bar``
    (Eq. 4.5), ``zeta`` (Eq. 4.6), both NaN until the queue is full, and ``lam`` (Eq. 4.7;
    uniform, 1/N, until the queue is full); each ``[T, N]``."""

    r_bar: np.ndarray
    zeta: np.ndarray
    lam: np.ndarray


def _check(returns, r_min, r_max, tau, queue_len, floor, names):
    """The settings as arrays and numbers, or a ``ValueError`` that names the component and
    the value: what a slider can get wrong, said in the explorer's words."""
    returns = np.asarray(returns, dtype=np.float64)
    if returns.ndim != 2 or returns.shape[0] < 1 or returns.shape[1] < 1:
        raise ValueError(f"returns must be a [rows, components] array, got shape "
                         f"{returns.shape}")
    if not np.all(np.isfinite(returns)):
        raise ValueError("returns must be finite (a NaN or an infinity is in them)")
    n = returns.shape[1]
    names = list(names) if names is not None else [f"component {i}" for i in range(n)]
    r_min, r_max = (np.array(v, dtype=np.float64).reshape(-1) for v in (r_min, r_max))
    for label, v in (("R_min", r_min), ("R_max", r_max)):
        if v.size != n:
            raise ValueError(f"{label} has {v.size} values, the returns {n} components")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{label} must be finite, got {v.tolist()}")
    bad = np.flatnonzero(r_max <= r_min)
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"R_max of {names[i]} ({r_max[i]:g}) must be above its R_min "
                         f"({r_min[i]:g}): Eq. 4.6 divides by R_max - R_min")
    if not (np.isfinite(tau) and 0.0 <= tau < 1.0):
        raise ValueError(f"tau must be in [0, 1) (Eq. 4.5; 1 would never move), got {tau!r}")
    if isinstance(queue_len, bool) or int(queue_len) != queue_len or queue_len < 1:
        raise ValueError(f"E, the queue length, must be a whole number >= 1, got {queue_len!r}")
    if queue_len > returns.shape[0]:
        raise ValueError(f"E = {int(queue_len)} rows is more than the {returns.shape[0]} rows "
                         "of returns: the queue would never fill")
    if not (np.isfinite(floor) and 0.0 <= floor * n < 1.0):
        raise ValueError(f"floor must be in [0, 1/N) = [0, {1.0 / n:.4g}), got {floor!r}")
    return returns, r_min, r_max, float(tau), int(queue_len), float(floor)


def recompute(returns, r_min, r_max, tau, queue_len, floor=0.0, names=None):
    """DyLam (Eqs. 4.5-4.7, ``weighting.DyLam``) run over ``returns[T, N]``, one row into its
    queue and one weight update per row; returns ``Recomputed`` (the smoothed mean, ``zeta``
    and ``lambda`` after each row). ``ValueError`` (one line, naming the component from
    ``names``) for a setting DyLam cannot take: ``R_max <= R_min``, ``tau`` outside [0, 1),
    ``E`` not a whole number >= 1 or longer than the rows, a floor outside [0, 1/N)."""
    returns, r_min, r_max, tau, queue_len, floor = _check(returns, r_min, r_max, tau,
                                                          queue_len, floor, names)
    dylam = DyLam(r_min, r_max, queue_len=queue_len, tau=tau, floor=floor, keep_history=False)
    shape = returns.shape
    r_bar, zeta, lam = np.full(shape, np.nan), np.full(shape, np.nan), np.empty(shape)
    for t, row in enumerate(returns):
        dylam.add_episode(row)
        lam[t] = dylam.update()
        if dylam.r_bar is not None:
            r_bar[t] = dylam.r_bar
            zeta[t] = inverse_score(dylam.r_bar, dylam.r_min, dylam.r_max)
    return Recomputed(r_bar=r_bar, zeta=zeta, lam=lam)


def recompute_run(run, setting):
    """``recompute`` of a ``LoggedRun`` with a ``setting`` (``LoggedRun.setting``)."""
    return recompute(run.returns, setting["r_min"], setting["r_max"], setting["tau"],
                     setting["queue_len"], setting.get("floor", 0.0), run.names)


def dylam_ranges(config, where="the run"):
    """``(r_min, r_max)`` of a run's ``config.json`` as arrays; ``ValueError`` (one line)
    unless its weighting reads ranges and they were set by hand (with ``--ranges auto`` they
    move during the run, and ``ranges.csv`` holds them)."""
    method = METHODS.get(config.get("weighting"))
    if method is None or "ranges" not in method.options:
        raise ValueError(f"{where} is not a run of a method with ranges, such as DyLam (its "
                         f"weighting is {config.get('weighting')!r})")
    ranges = config.get("ranges")
    if not isinstance(ranges, list):
        raise ValueError(f"{where} has ranges {ranges!r}, not [R_min, R_max] set by hand")
    return np.asarray(ranges[0], dtype=np.float64), np.asarray(ranges[1], dtype=np.float64)
