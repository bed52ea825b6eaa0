"""The capstone: one iteration of DyLam-PPO (Algorithm 4) written by the student, checked bit for bit.

The student writes ``fn(agent, sums) -> (sums, episodes, lam, advantages, returns)``, one
iteration of ``ppo.PPO`` with DyLam: the rollout, the per-component episode returns under
vector environments with Gymnasium's next-step autoreset, when lambda moves, per-component GAE,
the N-head value targets and the weighted advantage (passed to ``agent.learn`` as ``weigh``).
``check_dylam_ppo_iteration`` runs it and ``PPO.iterate`` on two agents built from the same
seed, iteration after iteration, and compares every quantity with ``np.array_equal``, naming the
first that differs and, where the answer matches a known slip (``SLIPS``), which slip it is.

Stage 2, the PPO update, is ``capstone_update.py``; both share ``make_capstone_agent`` and the
comparisons ``same`` and ``number`` from here.
"""
import copy

import numpy as np

from ...core.blas import one_blas_thread
from ...core.buffers import gae
from ...core.ppo import PPO, PPOConfig, normalise, weighted_advantage
from ...weighting.dylam import DyLam
from .checking import NORMALISED_BEFORE_WEIGHTING, REFERENCES, ExerciseError, call_checked

#: Each planted slip of the capstone -> what the checker says about it.
SLIPS = {
    "no_reset": "episode returns not reset at autoreset: an env's sum must start from 0 "
                "after its episode ends, or each episode's return holds the episodes before it",
    "terminal_bootstrap": "GAE bootstraps through a terminal: at a terminated step delta_t = "
                          "r_t - V(s_t), with no gamma V(s_{t+1}) (a truncated step keeps it)",
    "truncation_as_terminal": "a truncation treated as a terminal: at a truncated step the "
                              "episode was cut by the time limit, not ended by the MDP, so GAE "
                              "bootstraps from V of the final observation, delta_t = r_t + gamma "
                              "V(s_{t+1}) - V(s_t) (only terminated drops that term)",
    "summed_target": "a single-head (summed) value target: each of the N heads V_i learns its "
                     "own component's return G_i = A_i + V_i, not the sum over components",
    "normalise_first": NORMALISED_BEFORE_WEIGHTING,
    "ddof": "Rhat's standard deviation with ddof=1 (PyTorch's std): PPO normalises with the "
            "population standard deviation, numpy's default ddof=0",
    "not_normalised": "Rhat not normalised: after weighting, Rhat = sum_i lam_i A_i is "
                      "normalised over the minibatch, (Rhat - mean) / (std + 1e-8) "
                      "(docs/errata.md entry 7)",
    "early_update": "lambda updated before this rollout's episodes were recorded: update it "
                    "once per rollout, after the rollout's finished episodes are in the reward "
                    "queue and before the update epochs (Algorithm 4)",
    "per_episode": "lambda updated after every episode: Algorithm 4 moves it once per rollout, "
                   "after the rollout, from the reward queue as the rollout left it",
}


def _toy_env_class():
    """A small episodic env with a 3-component reward: random terminations, and a time limit
    for truncations (built on first use: Gymnasium is imported only then)."""
    import gymnasium as gym
    from gymnasium import spaces

    class Toy(gym.Env):
        reward_dim = 3

        def __init__(self):
            self.observation_space = spaces.Box(-np.inf, np.inf, (3,), np.float32)
            self.action_space = spaces.Discrete(3)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self.s = self.np_random.normal(size=3)
            return self.s.astype(np.float32), {}

        def step(self, action):
            push = np.eye(3)[int(action)] - 1.0 / 3.0
            self.s = 0.8 * self.s + push + 0.3 * self.np_random.normal(size=3)
            reward = -np.abs(self.s) + np.array([0.2, -0.1, 0.05]) * int(action)
            terminated = bool(self.np_random.random() < 0.12)
            return self.s.astype(np.float32), reward, terminated, False, {}

    return Toy


def make_capstone_agent(seed=0, num_envs=3, num_steps=20, max_steps=9):
    """A ``PPO`` agent with ``DyLam`` (E = 4, tau = 0.5) on ``num_envs`` toy envs whose episodes
    end at random (terminated) or after ``max_steps`` steps (truncated), float64 networks."""
    import gymnasium as gym
    from envs.vector import make_vector_env
    toy = _toy_env_class()
    config = PPOConfig(num_envs=num_envs, num_steps=num_steps, hidden=(8,), update_epochs=2,
                       num_minibatches=2, anneal_lr=False, dtype="float64")
    envs = make_vector_env(lambda: gym.wrappers.TimeLimit(toy(), max_steps), num_envs, 3)
    dylam = DyLam(np.full(3, -12.0), np.zeros(3), queue_len=4, tau=0.5, keep_history=False)
    return PPO(envs, dylam, config, seed=seed)


def reference_iteration(agent, sums):
    """The library's iteration in the student's signature: ``PPO.iterate`` itself, its
    quantities read back from the agent. (``learn`` is given ``weighted_advantage`` as
    ``weigh``, which is what it uses without one, so that the checker sees a ``weigh`` when this
    function is checked as if it were a student's.)"""
    had, learn = "learn" in vars(agent), agent.learn
    library = lambda adv, lam: weighted_advantage(adv, lam, agent.config.adv_norm)  # noqa: E731
    agent.learn = lambda data, lam, weigh=None: learn(data, lam, weigh or library)
    try:
        agent.iterate()
    finally:
        if had:
            agent.learn = learn
        else:
            del agent.learn
    buf, cfg = agent.buffer, agent.config
    advantages, returns = gae(buf.rewards, buf.values, buf.terminated, buf.truncated, buf.valid,
                              cfg.gamma, cfg.gae_lambda)
    ended = (buf.terminated | buf.truncated) & buf.valid
    where = sorted(zip(*np.nonzero(ended)))
    episodes = [(e["step"], int(k), e["train_returns"])
                for e, (t, k) in zip(agent.pop_episodes(), where)]
    lam = agent.pop_weights()[-1][1]
    return agent.tracker.sums[:, :agent.n_components].copy(), episodes, lam, advantages, returns


REFERENCES["check_dylam_ppo_iteration"] = reference_iteration


def _differ(expected, got):
    """None if ``got`` equals ``expected`` bit for bit; else (index, expected, got) of the first
    entry that differs, or a phrase for a wrong type or shape."""
    exp = np.asarray(expected)
    if not isinstance(got, (np.ndarray, list, tuple, float, int, np.number)):
        return f"is a {type(got).__name__}, expected an array of shape {exp.shape}"
    got = np.asarray(got)
    if got.shape != exp.shape:
        return f"has shape {got.shape}, expected {exp.shape}"
    if np.array_equal(got, exp):
        return None
    idx = tuple(int(i) for i in np.argwhere(~(got == exp))[0])
    return idx, exp[idx], got[idx]


def _rounding(expected, got):
    """What to add when ``got`` agrees with ``expected`` to within rounding but not bit for
    bit: a sum taken in another order, not a wrong formula."""
    exp, got = np.asarray(expected, dtype=float), np.asarray(got, dtype=float)
    if exp.shape != got.shape or not np.allclose(got, exp, rtol=1e-12, atol=1e-12):
        return ""
    return (" (within rounding of the expected values everywhere: your formula is right, but the "
            "check is bit for bit, so compute in the library's order: one batched critic pass, "
            "delta_t = r_t + gamma V(s_{t+1}) (1 - terminated_t) - V(s_t), then the recursion)")


def _say(d):
    """A difference of ``_differ`` in words."""
    if isinstance(d, str):
        return d
    idx, e, g = d
    at = f"[{', '.join(map(str, idx))}]" if idx else ""
    return f"entry {at}: expected {number(e)}, got {number(g)}" if at else \
        f"expected {number(e)}, got {number(g)}"


def number(x):
    return repr(x.item()) if isinstance(x, np.generic) else repr(x)


def same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a, b)


def _slip(name):
    return f" ({SLIPS[name]})"


def _check_episodes(where, expected, got, no_reset):
    if not isinstance(got, (list, tuple)):
        raise ExerciseError(f"{where}: episodes is a {type(got).__name__}, expected a list of "
                            "(step, env, returns)")
    for i, exp in enumerate(expected):
        step, env, ret = exp
        if i >= len(got):
            raise ExerciseError(f"{where}: you recorded {len(got)} episodes, expected "
                                f"{len(expected)}; the first missing one ended in env {env} at "
                                f"global step {step} (an episode ends where terminated or "
                                "truncated on a valid step)")
        g = got[i]
        if not isinstance(g, (list, tuple)) or len(g) != 3:
            raise ExerciseError(f"{where}: episode {i} is not a (step, env, returns) triple")
        if (int(g[0]), int(g[1])) != (step, env):
            raise ExerciseError(f"{where}: episode {i} ended in env {env} at global step {step}, "
                                f"you recorded env {g[1]} at step {g[0]} (the step counts valid "
                                "transitions only; episodes in step order, env order within a step)")
        d = _differ(ret, g[2])
        if d is not None:
            hint = _slip("no_reset") if same(g[2], no_reset[i]) else ""
            what = d if isinstance(d, str) else (f"component {d[0][0]} is {number(d[2])}, "
                                                 f"expected {number(d[1])}")
            raise ExerciseError(f"{where}: the episode returns recorded for env {env} (ended at "
                                f"global step {step}) differ: {what}{hint}")
    if len(got) > len(expected):
        raise ExerciseError(f"{where}: you recorded {len(got)} episodes, expected "
                            f"{len(expected)} (a reset step, valid False, ends no episode)")


def _check_steps(where, name, expected, got, slips=(), deltas=None):
    """``expected`` and ``got`` of shape [T, K, N]: the first entry that differs, by component,
    step and env, with the slip ``got`` matches; ``deltas()``, if given, says where the first
    GAE delta that differs is."""
    d = _differ(expected, got)
    if d is None:
        return
    hint = next((_slip(s) for s, out in slips if same(got, out)), "") or _rounding(expected, got)
    if isinstance(d, str):
        raise ExerciseError(f"{where}: {name} {d}{hint}")
    (t, k, i), e, g = d
    at = deltas() if deltas is not None else ""
    raise ExerciseError(f"{where}: {name} of component {i} differ at step {t} (env {k}): "
                        f"expected {number(e)}, got {number(g)}{at}{hint}")


def _first_delta(buf, cfg, expected, got):
    """Where the recursion's input first differs: the TD errors ``delta_t`` read back from the
    student's advantages, ``delta_t = A_t - gamma lambda (1 - done_t) A_{t+1}`` (valid steps), against
    the library's. GAE runs backwards, so one wrong delta makes every earlier advantage of its
    episode wrong; the first wrong advantage is seldom where the mistake is."""
    got = np.asarray(got, dtype=float)
    done = (buf.terminated | buf.truncated)[..., None]
    later = np.concatenate([got[1:], np.zeros_like(got[:1])])
    implied = got - cfg.gamma * cfg.gae_lambda * (1.0 - done) * later
    true = (buf.rewards + cfg.gamma * buf.values[1:] * (1.0 - buf.terminated[..., None])
            - buf.values[:-1])
    valid = buf.valid[..., None]
    off = valid & ~(np.abs(implied - true) <= 1e-9 * (1.0 + np.abs(true)))
    if not off.any():
        return ""
    t, k, i = (int(j) for j in np.argwhere(off)[0])
    kind = ("terminated" if buf.terminated[t, k] else "truncated" if buf.truncated[t, k]
            else "mid-episode")
    return (f"; the first TD error delta_t that differs, read back from your advantages as A_t - "
            f"gamma lambda (1 - done_t) A_(t+1), is at step {t} (env {k}, a {kind} step), "
            f"component {i}: expected {float(true[t, k, i])!r}, yours {float(implied[t, k, i])!r}")


#: The library's code for what the capstone asks the student to write: the checker makes it
#: refuse to run while the student's function runs (the library's own iteration excepted).
WRITE_IT_YOURSELF = ("iterate", "collect", "record_steps", "record_step")


def _block_library(agent):
    """Make ``agent``'s rollout and bookkeeping methods (and its episode tracker) raise; returns
    the ``(object, name)`` pairs to remove afterwards."""
    def refuse(name):
        def refused(*args, **kwargs):
            raise ExerciseError(f"the capstone asks you to write what {name} does yourself; "
                                "call the networks, sample_actions, agent.envs.step, the "
                                "weighting and agent.learn instead")
        return refused
    blocked = []
    for name in WRITE_IT_YOURSELF:
        setattr(agent, name, refuse(f"PPO.{name}"))
        blocked.append((agent, name))
    agent.tracker.add = refuse("the episode tracker (EpisodeTracker.add)")
    blocked.append((agent.tracker, "add"))
    return blocked


def _per_episode(weighting, episodes):
    """The lambdas of an iteration that updates after every episode (slip per_episode): the
    last episode's, and that of one more update after the rollout."""
    weighting, lam = copy.deepcopy(weighting), []
    for _, _, returns in episodes:
        weighting.add_episode(returns)
        lam = [weighting.update()]
    return lam + [weighting.update()]


def _no_reset_returns(buf, sums0, n):
    """The episode returns of the rollout when an env's sum is never reset (slip no_reset)."""
    x = buf.rewards * buf.valid[..., None]
    run = sums0[None] + np.cumsum(x, axis=0)
    ended = (buf.terminated | buf.truncated) & buf.valid
    return [run[t, k] for t, k in sorted(zip(*np.nonzero(ended)))]


def check_dylam_ppo_iteration(fn, seed=0, iterations=4):
    """``fn(agent, sums) -> (sums, episodes, lam, advantages, returns)``: one iteration of
    DyLam-PPO on ``agent`` (a ``ppo.PPO``), as ``PPO.iterate`` does it, bit for bit.

    ``sums[K, N]``: each env's unfinished episode's per-component return so far (zeros at the
    start). ``fn`` steps ``agent.envs`` ``T = agent.config.num_steps`` times (actions from
    ``sample_actions(agent.actor.forward(obs), agent.act_rng)``), keeps ``agent.next_obs``,
    ``agent.next_done`` and ``agent.global_step`` (valid transitions) current, pushes each
    finished episode's returns into ``agent.weighting`` (``add_episode``), takes ``lam =
    agent.weighting.update()`` once, computes per-component GAE and value targets
    (``[T, K, N]``, 0 on reset steps) and trains with ``agent.learn(data, lam,
    weigh=your_weighted_advantage)``; ``data`` as ``RolloutBuffer.flat_valid`` makes it.
    ``episodes``: ``(global step, env, returns[N])`` of each episode that ended, in step order.
    """
    check = "check_dylam_ppo_iteration"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    cases = [("K=3 envs, T=20 steps, episodes of at most 9 steps", seed, 3, 20, 9),
             ("K=2 envs, T=7 steps: episodes span rollouts", seed + 1, 2, 7, 6)]
    for c, (label, s, K, T, max_steps) in enumerate(cases, 1):
        ref, mine = make_capstone_agent(s, K, T, max_steps), make_capstone_agent(s, K, T, max_steps)
        ref_sums = my_sums = np.zeros((K, ref.n_components))
        for it in range(1, iterations + 1):
            where = f"{check} failed on case {c} of {len(cases)} ({label}), iteration {it}"
            before = copy.deepcopy(ref.weighting)
            early_lam = copy.deepcopy(before).update()
            sums0 = ref_sums.copy()
            expected = REFERENCES[check](ref, ref_sums.copy())
            slipped = [("early_update", early_lam)] + [
                ("per_episode", lam) for lam in _per_episode(before, expected[1])]
            ref_sums = expected[0]
            calls = []
            learn = mine.learn
            mine.learn = lambda data, lam, weigh=None: (calls.append((data, lam, weigh)),
                                                        learn(data, lam, weigh))[1]
            blocked = [] if fn is REFERENCES[check] else _block_library(mine)
            try:
                # one BLAS thread, as the library's iteration runs: a matrix product split over
                # two threads adds in another order, and the comparison is bit for bit
                got = call_checked(where, one_blas_thread(fn), {"agent": mine,
                                                                "sums": my_sums.copy()})
            finally:
                del mine.learn
                for owner, name in blocked:
                    delattr(owner, name)
            if not isinstance(got, (tuple, list)) or len(got) != 5:
                raise ExerciseError(f"{where}: your function returned a {type(got).__name__}, "
                                    "expected (sums, episodes, lam, advantages, returns)")
            _compare(where, ref, mine, expected, got, calls, slipped, sums0)
            my_sums = np.asarray(got[0])
    return f"{check}: passed on {len(cases)} random cases"


def _compare(where, ref, mine, expected, got, calls, slipped, sums0):
    """Every quantity of one iteration, in the order the iteration makes them."""
    buf, cfg, n = ref.buffer, ref.config, ref.n_components
    sums, episodes, lam, advantages, returns = expected
    _check_episodes(where, episodes, got[1], _no_reset_returns(buf, sums0, n))
    d = _differ(sums, got[0])
    if d is not None:
        raise ExerciseError(f"{where}: the unfinished episodes' sums you return differ ({_say(d)}); "
                            "they carry into the next rollout")
    if mine.global_step != ref.global_step:
        raise ExerciseError(f"{where}: agent.global_step is {mine.global_step}, expected "
                            f"{ref.global_step} (count valid transitions only: a reset step is none)")
    if not (same(mine.next_obs, ref.next_obs) and same(mine.next_done, ref.next_done)):
        raise ExerciseError(f"{where}: agent.next_obs or agent.next_done after the rollout "
                            "differ (the next rollout starts from them)")
    queue, my_queue = list(ref.weighting.queue), list(getattr(mine.weighting, "queue", []))
    if len(my_queue) != len(queue) or not all(map(same, queue, my_queue)):
        raise ExerciseError(f"{where}: DyLam's reward queue holds {len(my_queue)} episodes or "
                            f"other returns, expected {len(queue)} (push each finished episode's "
                            "returns with agent.weighting.add_episode, in the order they ended)")
    d = _differ(lam, got[2])
    if d is not None:
        hint = next((_slip(k) for k, v in slipped if same(got[2], v)), "")
        raise ExerciseError(f"{where}: lambda after the update differs ({_say(d)}){hint}")
    flips = gae(buf.rewards, buf.values, np.zeros_like(buf.terminated),
                buf.terminated | buf.truncated, buf.valid, cfg.gamma, cfg.gae_lambda)
    cut = gae(buf.rewards, buf.values, buf.terminated | buf.truncated, buf.truncated, buf.valid,
              cfg.gamma, cfg.gae_lambda)
    _check_steps(where, "the advantages", advantages, got[3],
                 [("terminal_bootstrap", flips[0]), ("truncation_as_terminal", cut[0])],
                 deltas=lambda: _first_delta(buf, cfg, advantages, got[3]))
    summed = np.repeat(returns.sum(axis=2, keepdims=True), n, axis=2)
    _check_steps(where, "the value targets", returns, got[4],
                 [("summed_target", summed), ("summed_target", summed[..., :1]),
                  ("summed_target", summed[..., 0])])
    if len(calls) != 1:
        raise ExerciseError(f"{where}: agent.learn was called {len(calls)} times, expected "
                            "once per iteration")
    data, my_lam, weigh = calls[0]
    flat = buf.flat_valid(advantages, returns)
    for key, value in flat.items():
        d = _differ(value, data.get(key) if isinstance(data, dict) else None)
        if d is not None:
            hint = _slip("summed_target") if key == "returns" else ""
            raise ExerciseError(f"{where}: data[{key!r}] passed to agent.learn differs ({_say(d)}){hint}"
                                " (build it as RolloutBuffer.flat_valid does: the valid steps, "
                                "step-major)")
    if not same(my_lam, lam):
        raise ExerciseError(f"{where}: the lambda passed to agent.learn is not the updated one")
    if weigh is None or not callable(weigh):
        raise ExerciseError(f"{where}: pass your weighted advantage to agent.learn(data, lam, "
                            "weigh=...)")
    mb = flat["advantages"][: max(len(flat["advantages"]) // cfg.num_minibatches, 2)]
    want = weighted_advantage(mb, lam, cfg.adv_norm)
    rhat = weigh(mb.copy(), lam.copy())
    if _differ(want, rhat) is not None:
        r = mb @ lam
        slips = [("normalise_first", normalise(mb) @ lam), ("not_normalised", r),
                 ("ddof", (r - r.mean()) / (r.std(ddof=1) + 1e-8))]
        hint = next((_slip(s) for s, out in slips
                     if np.shape(rhat) == np.shape(out) and np.allclose(rhat, out, rtol=1e-12,
                                                                        atol=0)), "")
        raise ExerciseError(f"{where}: the weighted advantage Rhat differs "
                            f"({_say(_differ(want, rhat))}){hint}")
    for name, a, b in (("actor", ref.actor, mine.actor), ("critic", ref.critic, mine.critic)):
        for p, (x, y) in enumerate(zip(a.params(), b.params())):
            if not np.array_equal(x, y):
                raise ExerciseError(f"{where}: the {name}'s parameters after the update differ "
                                    f"(array {p} of {name}.params())")
