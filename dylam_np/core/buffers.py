"""Experience storage: PPO's rollout buffer with per-component GAE, and DDPG's replay buffer.

Rollouts come from a Gymnasium 1.x vector env in its default *next-step* autoreset mode:
when a sub-environment ends at step ``t``, the observation it returns is the true final
observation ``s_{t+1}``, and the *following* call to ``step`` resets it, returning reward 0
and ignoring the action. That reset step is not a transition of the MDP, so it is stored
with ``valid = False`` and never trained on. Its value ``V(s_{t+1})`` is still computed
(the policy looks at the final observation), which is exactly what bootstrapping a
time-limit truncation needs.

Shapes: ``T`` steps per rollout, ``K`` environments, ``N`` reward components.
"""
import numpy as np

from .state_dicts import check_array, check_int, check_parts


def gae(rewards, values, terminated, truncated, valid, gamma, gae_lambda):
    """Generalised advantage estimates per reward component (the ``A_i`` of Eq. 4.12).

    ``rewards[T, K, N]``, ``values[T + 1, K, N]`` (the last row is the value of the
    observation after the rollout), ``terminated``, ``truncated``, ``valid``: ``[T, K]``.
    For a valid step::

        delta_t = r_t + gamma * V(s_{t+1}) * (1 - terminated_t) - V(s_t)
        A_t     = delta_t + gamma * gae_lambda * A_{t+1}    (if the episode goes on)
        A_t     = delta_t                                   (if it ended at t)

    A truncated step is bootstrapped from ``V(s_{t+1})``; a terminated one is not. All N
    components share the done mask. Returns ``(advantages, returns)`` with
    ``returns = advantages + values[:T]``; both are 0 on invalid steps.
    """
    T = rewards.shape[0]
    not_terminated = (1.0 - terminated.astype(rewards.dtype))[..., None]
    goes_on = (1.0 - (terminated | truncated).astype(rewards.dtype))[..., None]
    mask = valid.astype(rewards.dtype)[..., None]
    # everything but the recursion is computed for all steps at once (the same arithmetic,
    # in the same order, as step by step), so the loop is three operations per step
    advantages = rewards + gamma * values[1:] * not_terminated - values[:T]  # delta_t
    decay = gamma * gae_lambda * goes_on
    last = np.zeros_like(rewards[0])
    for t in reversed(range(T)):
        a = advantages[t]  # a view: delta_t becomes A_t in place
        a += decay[t] * last
        a *= mask[t]
        last = a
    returns = (advantages + values[:T]) * mask
    return advantages, returns


class RolloutBuffer:
    """Preallocated storage for one PPO rollout of ``T`` steps in ``K`` environments."""

    def __init__(self, n_steps, n_envs, obs_dim, n_components, dtype=np.float64):
        T, K, N = n_steps, n_envs, n_components
        self.obs = np.zeros((T, K, obs_dim), dtype=dtype)
        self.actions = np.zeros((T, K), dtype=np.int64)
        self.log_probs = np.zeros((T, K), dtype=dtype)
        self.rewards = np.zeros((T, K, N), dtype=dtype)
        self.values = np.zeros((T + 1, K, N), dtype=dtype)
        self.terminated = np.zeros((T, K), dtype=bool)
        self.truncated = np.zeros((T, K), dtype=bool)
        self.valid = np.ones((T, K), dtype=bool)

    def flat_valid(self, advantages, returns):
        """The valid transitions as flat arrays ``[M, ...]`` for minibatching."""
        idx = self.valid.reshape(-1)
        T, K = self.actions.shape
        flat = lambda a: a.reshape(T * K, *a.shape[2:])[idx]  # noqa: E731
        return {
            "obs": flat(self.obs),
            "actions": flat(self.actions),
            "log_probs": flat(self.log_probs),
            "values": flat(self.values[:T]),
            "advantages": flat(advantages),
            "returns": flat(returns),
        }


class ReplayBuffer:
    """DDPG's experience replay ``D`` (Algorithms 1 and 3): a circular store of transitions.

    Each row is one transition ``(s, a, r, s', terminated)`` with the reward as the vector of
    ``N`` components. Arrays are preallocated in ``float32`` (``terminated`` as ``bool``) to
    halve the memory of a large buffer; ``sample`` converts the minibatch to the networks'
    dtype (``float64`` by default). ``terminated`` is the MDP's terminal flag only: a
    time-limit truncation is stored with ``terminated = False`` so that its target is
    bootstrapped, and the reset step of a next-step autoreset is never added.

    Once ``capacity`` rows are stored, each new row overwrites the oldest one.

    Shapes: ``obs``, ``next_obs``: ``[capacity, obs_dim]``; ``action``: ``[capacity, A]``;
    ``reward``: ``[capacity, N]``; ``terminated``: ``[capacity]``.

    Checkpoints: ``state_dict`` holds the filled rows, so a restored agent samples exactly the
    same minibatches; at Table 2's sizes (5M rows) that is gigabytes, which is why the DDPG
    agent can leave it out (``DDPGConfig.checkpoint_replay``).
    """

    FIELDS = ("obs", "action", "reward", "next_obs", "terminated")

    def __init__(self, capacity, obs_dim, action_dim, n_components, dtype=np.float32):
        if int(capacity) != capacity or capacity < 1:
            raise ValueError(f"capacity must be a positive integer, got {capacity!r}")
        self.capacity = int(capacity)
        self.obs = np.zeros((self.capacity, obs_dim), dtype=dtype)
        self.action = np.zeros((self.capacity, action_dim), dtype=dtype)
        self.reward = np.zeros((self.capacity, n_components), dtype=dtype)
        self.next_obs = np.zeros((self.capacity, obs_dim), dtype=dtype)
        self.terminated = np.zeros(self.capacity, dtype=bool)
        self.ptr = 0   # the row the next transition goes to
        self.size = 0  # how many rows hold data

    def __len__(self):
        return self.size

    def add(self, obs, action, reward, next_obs, terminated):
        """Store ``M`` transitions given as arrays with a leading dimension ``M``."""
        rows = [np.asarray(obs), np.asarray(action), np.asarray(reward),
                np.asarray(next_obs), np.asarray(terminated, dtype=bool)]
        m = rows[0].shape[0]
        for name, row in zip(self.FIELDS, rows):
            store = getattr(self, name)
            if row.shape != (m,) + store.shape[1:]:
                raise ValueError(f"{name} must have shape {(m,) + store.shape[1:]}, "
                                 f"got {row.shape}")
        if m == 0:
            return
        if m > self.capacity:  # only the newest ``capacity`` rows survive
            rows = [row[m - self.capacity:] for row in rows]
            self.ptr = (self.ptr + m - self.capacity) % self.capacity
            m = self.capacity
        idx = (self.ptr + np.arange(m)) % self.capacity
        for name, row in zip(self.FIELDS, rows):
            getattr(self, name)[idx] = row
        self.ptr = int((self.ptr + m) % self.capacity)
        self.size = min(self.size + m, self.capacity)

    def sample(self, batch_size, rng, dtype=np.float64):
        """A minibatch of ``batch_size`` rows drawn uniformly, with replacement, from the
        filled rows, as a dict of ``dtype`` arrays (``terminated`` as 0.0 / 1.0)."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        return {name: getattr(self, name)[idx].astype(dtype) for name in self.FIELDS}

    def state_dict(self):
        n = self.size
        state = {name: getattr(self, name)[:n].copy() for name in self.FIELDS}
        state.update(ptr=self.ptr, size=self.size)
        return state

    def check_state_dict(self, state, where=""):
        """``ValueError`` (one line) unless ``state`` is a state of this buffer (at most
        ``capacity`` rows, each field of its shape); changes nothing."""
        check_parts(state, {"size": lambda v, w: check_int(v, w, 0, self.capacity),
                            "ptr": lambda v, w: check_int(v, w, 0, self.capacity - 1)}, where)
        n = int(state["size"])
        check_parts(state, {name: lambda v, w, s=getattr(self, name).shape[1:]:
                            check_array(v, w, (n, *s), kinds="fiub") for name in self.FIELDS},
                    where)

    def load_state_dict(self, state):
        self.check_state_dict(state)  # every field before loading any
        n = int(state["size"])
        for name in self.FIELDS:
            getattr(self, name)[:n] = np.asarray(state[name])
        self.ptr, self.size = int(state["ptr"]), n
