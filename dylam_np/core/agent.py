"""What PPO and DDPG share: one interface, the environment-step bookkeeping, and seeding.

Both agents are built the same way and present the same attributes, so the command line
builds and drives either without asking which it is::

    agent = PPO(envs, weighting, config, seed=1, total_steps=2_000_000, success_key="landed")
    agent = DDPG(envs, weighting, config, seed=1, total_steps=1_000_000, success_key="goal")
    losses = agent.iterate()          # one rollout (PPO) or a block of env steps (DDPG)
    agent.pop_episodes()              # the episodes finished since the last call
    agent.pop_weights()               # the (global_step, lambda) records since the last call
    agent.global_step, agent.n_updates, agent.loss_names, agent.act(obs, greedy=True)
    agent.actor                       # the policy network (what best.npz and evaluate keep)
    agent.state_dict(), agent.load_state_dict(state)

=====================  ==================================================================
``envs``               a Gymnasium 1.x vector env (next-step autoreset), rewards ``[K, N]``
``weighting``          a weighter of ``weighting/`` (``StaticWeights``, ``DyLam``, a rival), with ``N`` components
``config``             ``PPOConfig`` or ``DDPGConfig``
``total_steps``        the run's budget; PPO anneals its learning rate over it, DDPG ignores it
``success_key``        the info flag of a successful episode (``"landed"``, ``"goal"``) or None
``global_step``        environment transitions so far, summed over the ``K`` envs; the reset
                       step of Gymnasium's autoreset is not a transition and is not counted
``n_updates``          gradient steps so far (DDPG); None for PPO
=====================  ==================================================================

Seeding
-------
Every random source derives from the one integer ``seed``; the same seed gives the same
numbers bit for bit. The two agents derive their generators differently, and both schemes
are kept because changing either would change every number the project has published:

* PPO: ``default_rng([seed, 0])`` initialises the networks, ``[seed, 1]`` samples actions,
  ``[seed, 2]`` shuffles minibatches; the envs are reset with ``seed``. On resume, the
  envs (whose Box2D state cannot be saved) are reset with ``seed + 7919 * (iteration + 1)``.
* DDPG: ``SeedSequence(seed).spawn(3)`` gives the generators of network initialisation,
  exploration noise and replay sampling; the envs are reset with ``seed`` on the first
  ``iterate``. On resume they are reset with a seed drawn from ``SeedSequence([seed,
  global_step])``.

In both, a resumed run continues with the restored generators, so it is reproducible too,
though not identical to a run that never stopped (its envs were reset).
"""
import math
from dataclasses import asdict

import numpy as np

from .fields import validate


class AgentConfig:
    """What ``PPOConfig`` and ``DDPGConfig`` share: ``to_dict``, and the check of every field
    against its declared range (``core.fields.validate``) when the dataclass is made."""

    relations = ()
    """Checks between fields: functions of the config returning a message, or a false value
    when the fields go together (``core.fields.validate``)."""

    def __post_init__(self):
        validate(self)

    def to_dict(self):
        """The fields as JSON-able values (tuples as lists), for ``config.json``."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


class NonFiniteError(ArithmeticError):
    """A reward component or a loss became NaN or infinite; ``what`` names it, ``step`` is
    the agent's ``global_step`` when it was seen."""

    def __init__(self, message, what, step):
        super().__init__(message)
        self.what, self.step = what, int(step)


class EpisodeTracker:
    """Sums each sub-environment's rewards into episode returns, a block of steps at a time.

    ``add`` books ``T`` vector steps in one call (PPO: a whole rollout; DDPG: one step) and
    returns the episodes that ended in them, each with two return vectors:
    ``train_returns``, the sum of the reward the agent trains on (what goes into DyLam's
    reward queue), and ``returns``, the logged components, taken from
    ``info["vector_reward"]`` when a wrapper replaced the training reward (scalar PPO on the
    original reward) and otherwise the same as ``train_returns``. The original (Gymnasium)
    return comes from ``info["original_reward"]`` where the env provides it; the success
    flag from ``info[success_key]`` on the final step.

    Each return is the sum of its rewards taken in step order, as if added one step at a
    time (``np.cumsum`` along the steps, never a difference of two running sums), so a
    block of ``T`` steps gives the same bits as ``T`` blocks of one.
    """

    def __init__(self, n_envs, success_key=None):
        self.n_envs = n_envs
        self.success_key = success_key
        self.reset()

    def reset(self):
        """Forget every partial episode (after the environments are reset)."""
        self.sums = None  # [K, C]: the unfinished episodes' train | comps | original sums
        self.lengths = np.zeros(self.n_envs, dtype=np.int64)
        self.n_train = self.has_comps = self.has_original = None

    def add(self, rewards, valid, ended, steps, infos_at, comps=None, original=None):
        """Book ``T`` vector steps; returns the episodes that ended, in step order (env
        order within a step), each with ``info``, its env's entries of the final step's
        info dict.

        ``rewards[T, K, N]``: what the agent trains on; ``valid[T, K]``: False on a reset
        step, which is no transition and adds nothing; ``ended[T, K]``: an episode ended
        there; ``steps[T]``: the global step after each step (the episodes' ``step``);
        ``infos_at[t]``: the info dict of step ``t`` (a list, or a dict holding at least
        the steps where an episode ended);
        ``comps[T, K, N']`` and ``original[T, K]``: the info's ``vector_reward`` and
        ``original_reward`` at each step, when the env gives them.
        """
        if self.sums is not None:  # keep the first block's columns: an info entry that a
            # block lacks (a step where every env was resetting has no step info) adds 0
            width = self.sums.shape[1] - self.n_train - self.has_original
            if not self.has_comps:
                comps = None
            elif comps is None:
                comps = np.zeros(rewards.shape[:2] + (width,))
            if not self.has_original:
                original = None
            elif original is None:
                original = np.zeros(rewards.shape[:2])
        parts = [rewards]
        if comps is not None:
            parts.append(comps)
        if original is not None:
            parts.append(original[..., None])
        x = parts[0] if len(parts) == 1 else np.concatenate(parts, axis=2)
        if self.sums is None:
            self.sums = np.zeros(x.shape[1:])
            self.n_train, self.has_comps = rewards.shape[2], comps is not None
            self.has_original = original is not None
        x = x * valid[..., None]  # a reset step adds 0 (and x * 1.0 is x exactly)
        if len(x) == 1 and not ended[0].any():  # DDPG's usual step: one plain addition
            self.sums = self.sums + x[0]
            self.lengths = self.lengths + valid[0]
            return []
        # sums[t + 1]: each env's running sums after step t
        sums = np.cumsum(np.concatenate([self.sums[None], x]), axis=0)
        counts = np.cumsum(valid, axis=0)
        lengths = self.lengths + counts[-1]
        zero = np.zeros((1, x.shape[2]))
        found = []
        for k in np.flatnonzero(ended.any(axis=0)):
            length_before, count_before = self.lengths[k], 0
            for t in np.flatnonzero(ended[:, k]):
                found.append((t, k, sums[t + 1, k].copy(),
                              int(length_before + counts[t, k] - count_before)))
                # the next episode sums from zero, step by step, from step t + 1 on
                sums[t + 1:, k] = np.cumsum(np.concatenate([zero, x[t + 1:, k]]), axis=0)
                length_before, count_before = 0, counts[t, k]
            lengths[k] = counts[-1, k] - count_before
        self.sums, self.lengths = sums[-1], lengths
        n, c = self.n_train, self.n_train + (x.shape[2] - self.n_train - self.has_original)
        finished = []
        for t, k, total, length in sorted(found, key=lambda e: (e[0], e[1])):
            infos = infos_at[t]
            success = np.nan
            if self.success_key is not None and self.success_key in infos:
                success = float(infos[self.success_key][k])
            finished.append({
                "step": int(steps[t]),
                "original_return": float(total[-1]) if self.has_original else np.nan,
                "train_returns": total[:n],
                "returns": total[n:c] if self.has_comps else total[:n].copy(),
                "length": length,
                "success": success,
                "info": single_info(infos, k),
            })
        return finished


def single_info(infos, i):
    """Environment ``i``'s entries of a Gymnasium vector-env info dict (``"_key"`` masks)."""
    out = {}
    for key, value in infos.items():
        if key.startswith("_"):
            continue
        mask = infos.get("_" + key)
        if mask is not None and not mask[i]:
            continue
        item = single_info(value, i) if isinstance(value, dict) else value[i]
        out[key] = item.item() if isinstance(item, np.generic) else item
    return out


class Agent:
    """The interface of the module docstring; ``PPO`` and ``DDPG`` fill in the learning."""

    loss_names = ()
    """The keys of the dict ``iterate`` returns, in the order ``losses.csv`` writes them."""
    monitored_losses = ()
    """The losses that must stay finite; a NaN or inf among them stops the run."""
    n_updates = None

    def __init__(self, envs, weighting, config, seed, total_steps, success_key):
        self.envs, self.weighting, self.config = envs, weighting, config
        self.seed = int(seed)
        self.total_steps = None if total_steps is None else int(total_steps)
        self.num_envs = int(envs.num_envs)
        self.n_components = weighting.n
        self.global_step = 0
        self.tracker = EpisodeTracker(self.num_envs, success_key)
        self._episodes, self._weight_updates = [], []

    def record_step(self, rewards, terminated, truncated, infos, valid):
        """Book one vector step (``rewards[K, N]``, ``infos`` its info dict); see
        ``record_steps``."""
        K = self.num_envs
        comps, original = infos.get("vector_reward"), infos.get("original_reward")
        self.record_steps(
            np.reshape(rewards, (1, K, -1)), terminated[None], truncated[None], valid[None],
            {0: infos}, None if comps is None else np.reshape(comps, (1, K, -1)),
            None if original is None else np.reshape(original, (1, K, -1))[..., 0])

    def record_steps(self, rewards, terminated, truncated, valid, infos_at, comps=None,
                     original=None):
        """Book ``T`` vector steps: count their transitions, sum the episode returns, and
        push every finished episode's per-component return into the reward queue (RQ), in
        the order they finished.

        ``rewards[T, K, N]`` is what the agent trains on; the reset steps (``valid[T, K]``
        False) are not transitions. ``infos_at``, ``comps`` and ``original`` are as in
        ``EpisodeTracker.add``. A NaN or infinite reward component raises
        ``NonFiniteError`` after the steps before it are booked and before anything of its
        own step is.
        """
        if not np.isfinite(rewards).all():
            bad = ~np.isfinite(rewards) & valid[..., None]
            if bad.any():
                t, env, comp = (int(x[0]) for x in np.nonzero(bad))
                self.record_steps(rewards[:t], terminated[:t], truncated[:t], valid[:t],
                                  infos_at, None if comps is None else comps[:t],
                                  None if original is None else original[:t])
                raise NonFiniteError(f"reward component {comp} is {rewards[t, env, comp]} in "
                                     f"sub-environment {env}", comp, self.global_step)
        if not len(rewards):
            return
        steps = self.global_step + np.cumsum(np.count_nonzero(valid, axis=1))
        self.global_step = int(steps[-1])
        ended = (terminated | truncated) & valid
        for episode in self.tracker.add(rewards, valid, ended, steps, infos_at, comps, original):
            self.weighting.add_episode(episode["train_returns"])
            self._episodes.append(episode)

    def record_weights(self, lam):
        self._weight_updates.append((self.global_step, np.array(lam, dtype=np.float64)))

    def pop_episodes(self):
        """The finished episodes since the last call (and forget them): dicts with
        ``step``, ``returns``, ``train_returns``, ``original_return``, ``length``,
        ``success`` and ``info`` (the final step's info of that env)."""
        episodes, self._episodes = self._episodes, []
        return episodes

    def pop_weights(self):
        """The ``(global_step, weights)`` records since the last call (and forget them)."""
        records, self._weight_updates = self._weight_updates, []
        return records

    def nonfinite_loss(self, losses):
        """The first of ``monitored_losses`` that is NaN or infinite in ``losses``, or None."""
        for name in self.monitored_losses:
            value = losses.get(name)
            if value is not None and not math.isfinite(value):
                return name
        return None
