"""Episode bookkeeping and the run directory: results are files, not screens.

A run directory holds::

    config.json      every setting of the run (enough to resume it)
    metrics.csv      one row per finished episode: step, original return, each component's
                     return, length, and the success flag (``landed`` or ``goal``)
    weights.csv      step and each lambda_i, once per weight update
    losses.csv       step and each loss, once per iteration
    checkpoint.npz   networks, optimiser, weighting and RNG state
    *.png            figures drawn from the CSVs at the end

Rows are appended and flushed as the run goes; ``Run.open(..., resume_step=S)`` drops any
row written after the checkpoint at step ``S`` (a run killed between two checkpoints), so a
resumed run's files read as if it had never stopped.
"""
import csv
import json
import os
import time
from collections import deque

import numpy as np


class EpisodeTracker:
    """Sums each sub-environment's rewards into episode returns.

    Feed it every vector-env step; it returns the episodes that ended at that step, each
    with two return vectors: ``train_returns``, the sum of the reward the agent trains on
    (what goes into DyLam's reward queue), and ``returns``, the logged components, taken
    from ``info["vector_reward"]`` when a wrapper replaced the training reward (scalar PPO
    on the original reward) and otherwise the same as ``train_returns``. The original
    (Gymnasium) return comes from ``info["original_reward"]`` where the env provides it;
    the success flag from ``info[success_key]`` on the final step.
    """

    def __init__(self, n_envs, success_key=None):
        self.n_envs = n_envs
        self.success_key = success_key
        self.reset()

    def reset(self):
        """Forget every partial episode (after the environments are reset)."""
        self.train = self.comps = None
        self.original = np.zeros(self.n_envs)
        self.lengths = np.zeros(self.n_envs, dtype=np.int64)
        self.has_original = None

    def _info_array(self, infos, key):
        if key in infos:
            return np.asarray(infos[key], dtype=np.float64).reshape(self.n_envs, -1)
        return None

    def step(self, rewards, terminated, truncated, infos, valid, global_step):
        rewards = np.asarray(rewards, dtype=np.float64).reshape(self.n_envs, -1)
        comps = self._info_array(infos, "vector_reward")
        comps = rewards if comps is None else comps
        original = self._info_array(infos, "original_reward")
        if self.train is None:
            self.train = np.zeros_like(rewards)
            self.comps = np.zeros_like(comps)
            self.has_original = original is not None
        v = valid.astype(np.float64)[:, None]
        self.train += rewards * v
        self.comps += comps * v
        if original is not None:
            self.original += original[:, 0] * v[:, 0]
        self.lengths += valid
        finished = []
        for i in np.flatnonzero((terminated | truncated) & valid):
            success = np.nan
            if self.success_key is not None and self.success_key in infos:
                success = float(infos[self.success_key][i])
            finished.append({
                "step": int(global_step),
                "original_return": float(self.original[i]) if self.has_original else np.nan,
                "train_returns": self.train[i].copy(),
                "returns": self.comps[i].copy(),
                "length": int(self.lengths[i]),
                "success": success,
            })
            self.train[i] = self.comps[i] = 0.0
            self.original[i] = 0.0
            self.lengths[i] = 0
        return finished

    def state_dict(self):
        """The partial episode sums, to continue a rollout exactly (DDPG's resume)."""
        state = {"original": self.original.copy(), "lengths": self.lengths.copy()}
        if self.train is not None:  # allocated at the first step
            state.update(train=self.train.copy(), comps=self.comps.copy(),
                         has_original=bool(self.has_original))
        return state

    def load_state_dict(self, state):
        self.original = np.array(state["original"], dtype=np.float64)
        self.lengths = np.array(state["lengths"], dtype=np.int64)
        if "train" in state:
            self.train = np.array(state["train"], dtype=np.float64)
            self.comps = np.array(state["comps"], dtype=np.float64)
            self.has_original = bool(state["has_original"])


def _fmt(x):
    if isinstance(x, (float, np.floating)):
        return "" if np.isnan(x) else repr(float(x))
    return str(x)


class _Csv:
    def __init__(self, path, header, resume_step=None):
        self.path, self.header = path, list(header)
        if resume_step is not None and os.path.exists(path):
            with open(path, newline="") as f:
                rows = list(csv.reader(f))
            if rows and rows[0] != self.header:
                raise ValueError(f"{path} has columns {rows[0]}, expected {self.header}")
            keep = [r for r in rows[1:] if r and int(float(r[0])) <= resume_step]
            with open(path, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(self.header)
                w.writerows(keep)
        else:
            with open(path, "w", newline="") as f:
                csv.writer(f).writerow(self.header)
        self.file = open(path, "a", newline="")
        self.writer = csv.writer(self.file)

    def write(self, row):
        self.writer.writerow([_fmt(x) for x in row])

    def flush(self):
        self.file.flush()

    def close(self):
        self.file.close()


class Run:
    """Writes a run directory as training goes (see the module docstring)."""

    def __init__(self, out_dir, config, reward_names, loss_names, success_key=None,
                 resume_step=None, weight_names=None):
        self.dir = out_dir
        os.makedirs(out_dir, exist_ok=True)
        self.reward_names = list(reward_names)
        self.success_key = success_key
        # written on resume too: a resumed run may have been given a new --total-steps
        with open(os.path.join(out_dir, "config.json"), "w") as f:
            json.dump(config, f, indent=2, sort_keys=True)
        success_cols = [success_key] if success_key else []
        self.metrics = _Csv(os.path.join(out_dir, "metrics.csv"),
                            ["step", "original_return"] + [f"return_{n}" for n in self.reward_names]
                            + ["length"] + success_cols, resume_step)
        self.weights = _Csv(os.path.join(out_dir, "weights.csv"),
                            ["step"] + [f"lambda_{n}" for n in (weight_names or self.reward_names)],
                            resume_step)
        self.losses = _Csv(os.path.join(out_dir, "losses.csv"), ["step"] + list(loss_names),
                           resume_step)
        self.loss_names = list(loss_names)
        self.recent = deque(maxlen=100)
        self._t0, self._step0 = time.perf_counter(), None

    @property
    def checkpoint_path(self):
        return os.path.join(self.dir, "checkpoint.npz")

    def log_episode(self, ep):
        row = [ep["step"], ep["original_return"], *ep["returns"], ep["length"]]
        if self.success_key:
            row.append(ep["success"])
        self.metrics.write(row)
        self.recent.append(ep)

    def log_weights(self, step, weights):
        self.weights.write([step, *weights])

    def log_losses(self, step, losses):
        self.losses.write([step] + [losses.get(k, np.nan) for k in self.loss_names])

    def flush(self):
        for f in (self.metrics, self.weights, self.losses):
            f.flush()

    def close(self):
        for f in (self.metrics, self.weights, self.losses):
            f.close()

    def progress_line(self, step, total_steps, weights, updates=None):
        """``steps, steps/s, [updates/s,] mean original return (last 100), success rate,
        lambda``. Rates are since the first call; ``updates`` is the agent's count of
        gradient steps (DDPG), shown as updates per second when given."""
        now = time.perf_counter()
        if self._step0 is None:
            self._step0, self._t0, self._updates0 = step, now, updates
        elapsed = max(now - self._t0, 1e-9)
        sps = (step - self._step0) / elapsed
        ups = (f" | {(updates - self._updates0) / elapsed:6.0f} updates/s"
               if updates is not None and self._updates0 is not None else "")
        if self.recent:
            orig = [e["original_return"] for e in self.recent]
            ret = np.mean(orig) if not np.isnan(orig[0]) else np.mean(
                [e["returns"].sum() for e in self.recent])
            ret_s = f"{ret:8.1f}"
            succ = [e["success"] for e in self.recent]
            succ_s = f"{np.mean(succ):5.2f}" if self.success_key else "  n/a"
        else:
            ret_s, succ_s = "     n/a", "  n/a"
        w = " ".join(f"{x:.2f}" for x in weights)
        label = {"landed": "landed", "goal": "goal"}.get(self.success_key, "success")
        return (f"step {step:>9,}/{total_steps:,} | {sps:7.0f} steps/s{ups} | return(100) {ret_s} | "
                f"{label} {succ_s} | lambda [{w}]")
