"""The capstone: one iteration of DyLam-PPO (Algorithm 4) written by the student, checked bit for bit.

The student writes ``fn(agent, sums) -> (sums, episodes, lam, advantages, returns)``, one
iteration of ``ppo.PPO`` with DyLam: the rollout, the per-component episode returns under
vector environments with Gymnasium's next-step autoreset, when lambda moves, per-component GAE,
the N-head value targets and the weighted advantage (passed to ``agent.learn`` as ``weigh``).
``check_dylam_ppo_iteration`` runs it and ``PPO.iterate`` on two agents built from the same
seed, iteration after iteration, and compares every quantity with ``np.array_equal``, naming the
first that differs and, where the answer matches a known slip (``SLIPS``), which slip it is.

Stage 2: the student writes ``fn(agent, mb, lam) -> (policy_loss, value_loss, entropy, loss,
grad_norm)``, the minibatch update ``agent.learn`` takes (the losses of ``PPO.loss_and_grads``,
their gradients through the networks, the global-norm clip, Adam's step); ``check_ppo_update``
runs it and the library's from the same state on the same minibatches and compares the loss
terms, the clipped gradients, the parameters after the step and Adam's state bit for bit, naming
the first that differs and the slip (``UPDATE_SLIPS``).
"""
import copy

import numpy as np

from ...core.blas import one_blas_thread
from ...core.buffers import gae
from ...core.ppo import PPO, PPOConfig, normalise, weighted_advantage
from ...weighting.dylam import DyLam
from .checking import (NORMALISED_BEFORE_WEIGHTING, REFERENCES, SURROGATE_MIN_MAX, ExerciseError,
                       call_checked)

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
    return f"entry {at}: expected {_num(e)}, got {_num(g)}" if at else \
        f"expected {_num(e)}, got {_num(g)}"


def _num(x):
    return repr(x.item()) if isinstance(x, np.generic) else repr(x)


def _same(a, b):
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
            hint = _slip("no_reset") if _same(g[2], no_reset[i]) else ""
            what = d if isinstance(d, str) else (f"component {d[0][0]} is {_num(d[2])}, "
                                                 f"expected {_num(d[1])}")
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
    hint = next((_slip(s) for s, out in slips if _same(got, out)), "") or _rounding(expected, got)
    if isinstance(d, str):
        raise ExerciseError(f"{where}: {name} {d}{hint}")
    (t, k, i), e, g = d
    at = deltas() if deltas is not None else ""
    raise ExerciseError(f"{where}: {name} of component {i} differ at step {t} (env {k}): "
                        f"expected {_num(e)}, got {_num(g)}{at}{hint}")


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
    if not (_same(mine.next_obs, ref.next_obs) and _same(mine.next_done, ref.next_done)):
        raise ExerciseError(f"{where}: agent.next_obs or agent.next_done after the rollout "
                            "differ (the next rollout starts from them)")
    queue, my_queue = list(ref.weighting.queue), list(getattr(mine.weighting, "queue", []))
    if len(my_queue) != len(queue) or not all(map(_same, queue, my_queue)):
        raise ExerciseError(f"{where}: DyLam's reward queue holds {len(my_queue)} episodes or "
                            f"other returns, expected {len(queue)} (push each finished episode's "
                            "returns with agent.weighting.add_episode, in the order they ended)")
    d = _differ(lam, got[2])
    if d is not None:
        hint = next((_slip(k) for k, v in slipped if _same(got[2], v)), "")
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
    if not _same(my_lam, lam):
        raise ExerciseError(f"{where}: the lambda passed to agent.learn is not the updated one")
    if weigh is None or not callable(weigh):
        raise ExerciseError(f"{where}: pass your weighted advantage to agent.learn(data, lam, "
                            "weigh=...)")
    mb = flat["advantages"][: max(len(flat["advantages"]) // cfg.num_minibatches, 2)]
    want = weighted_advantage(mb, lam, cfg.adv_norm)
    rhat = weigh(mb.copy(), lam.copy())
    if _differ(want, rhat) is not None:
        slips = [("normalise_first", normalise(mb) @ lam), ("not_normalised", mb @ lam)]
        hint = next((_slip(s) for s, out in slips if _same(rhat, out)), "")
        raise ExerciseError(f"{where}: the weighted advantage Rhat differs "
                            f"({_say(_differ(want, rhat))}){hint}")
    for name, a, b in (("actor", ref.actor, mine.actor), ("critic", ref.critic, mine.critic)):
        for p, (x, y) in enumerate(zip(a.params(), b.params())):
            if not np.array_equal(x, y):
                raise ExerciseError(f"{where}: the {name}'s parameters after the update differ "
                                    f"(array {p} of {name}.params())")


# ---------------------------------------------------------------- stage 2: the PPO update
# The student writes one minibatch update of PPO.learn: the losses of PPO.loss_and_grads, their
# gradients through the hand-written networks, the global-norm clip and Adam's step.

#: Each classic slip of stage 2 -> what the checker says about it.
UPDATE_SLIPS = {
    "surrogate_max": SURROGATE_MIN_MAX,
    "surrogate_unclipped": "the surrogate is not clipped: the loss is built from both "
                           "r Rhat and clip(r, 1 - eps, 1 + eps) Rhat (Eq. 4.13)",
    "clip_mask": "the gradient flows through the clipped term where the clip binds: there "
                 "clip(r) is a constant, so that sample gives the actor no gradient",
    "value_unclipped": "the value loss is not clipped though config.clip_vloss is on: each "
                       "head's error is the larger of (V - G)^2 and (V_clip - G)^2, with "
                       "V_clip = V_old + clip(V - V_old, -eps, eps)",
    "value_clipped_off": "the value loss is clipped though config.clip_vloss is off: then it "
                         "is plain 0.5 mean (V - G)^2",
    "value_min": "the value loss is clipped the wrong way: PPO keeps the larger of the two "
                 "squared errors (the pessimistic one), not the smaller",
    "entropy_sign": "the entropy bonus has the wrong sign: the loss subtracts ent_coef times "
                    "the mean entropy, so that minimising it keeps the policy spread",
    "no_vf_coef": "the value loss coefficient is missing: the value loss enters the total "
                  "loss, and the critic's gradient, times config.vf_coef",
    "value_grad_per_row": "the value loss's gradient is not divided by the N heads: value_loss "
                          "is a mean over the minibatch and the N heads, so d value_loss / d V "
                          "carries 1 / (B N), one over V.size, not 1 / B",
    "entropy_grad_per_row": "the entropy bonus's gradient is not divided by B: entropy is a "
                            "mean over the minibatch, so each row's logits get ent_coef / B "
                            "times d H / d logits, not ent_coef times it",
    "norm_after_clip": "grad_norm is the global norm before the clip, the one the clip tests",
    "not_clipped": "the gradients are not clipped: when their global norm exceeds "
                   "config.max_grad_norm, every gradient is scaled by max_grad_norm / norm",
    "per_tensor_clip": "each gradient array is clipped on its own norm: the clip is on the "
                       "global norm of all arrays taken together, one scale for all of them",
    "no_zero_grad": "the gradients were not zeroed before the backward pass: backward adds to "
                    "what the arrays hold, the last minibatch's gradients",
    "no_bias_correction": "Adam's bias correction is missing: divide m by 1 - beta1^t and v by "
                          "1 - beta2^t before the step",
    "ascent": "the step goes up the gradient: Adam subtracts lr m_hat / (sqrt(v_hat) + eps)",
}

UPDATE_NAMES = ("policy_loss", "value_loss", "entropy", "loss", "grad_norm")


def reference_update(agent, mb, lam):
    """The library's minibatch update in the student's signature, as ``PPO.learn`` runs it:
    ``loss_and_grads``, the global-norm clip, Adam's step; returns the five numbers."""
    from ...core.optim import clip_grad_norm
    terms = agent.loss_and_grads(mb, lam)
    norm = clip_grad_norm([agent.flat_grads], agent.config.max_grad_norm)
    agent.optimizer.step()
    return tuple(float(terms[k]) for k in UPDATE_NAMES[:4]) + (norm,)


REFERENCES["check_ppo_update"] = reference_update


def _variant_grads(agent, mb, lam, slip):
    """The flat gradient of one planted slip (before the clip), from ``agent``'s state (its
    gradient arrays are overwritten; parameters untouched)."""
    from ...core.distributions import Categorical
    from ...core.ppo import clipped_surrogate, clipped_value_loss
    cfg = agent.config
    rhat = weighted_advantage(mb["advantages"], lam, cfg.adv_norm)
    agent.flat_grads.fill(0.0)
    obs = np.asarray(mb["obs"], dtype=agent.dtype)
    dist = Categorical(agent.actor.forward(obs))
    new_log_prob = dist.log_prob(mb["actions"])
    _, d_logp, ratio = clipped_surrogate(new_log_prob, mb["log_probs"], rhat, cfg.clip_coef)
    if slip == "clip_mask":
        d_logp = -rhat * ratio / len(rhat)
    ent = -cfg.ent_coef if slip == "entropy_sign" else cfg.ent_coef
    d_ent = ent * dist.grad_entropy() if slip == "entropy_grad_per_row" \
        else ent / len(rhat) * dist.grad_entropy()
    d_logits = d_logp[:, None] * dist.grad_log_prob(mb["actions"]) - d_ent
    agent.actor.backward(d_logits, input_grad=False)
    v = agent.critic.forward(obs)
    clip = cfg.clip_vloss != (slip in ("value_unclipped", "value_clipped_off"))
    _, d_v = clipped_value_loss(v, mb["values"], mb["returns"], cfg.clip_coef, clip)
    if slip == "value_min" and cfg.clip_vloss:
        err = v - mb["returns"]
        v_clip = mb["values"] + np.clip(v - mb["values"], -cfg.clip_coef, cfg.clip_coef)
        inside = np.abs(v - mb["values"]) < cfg.clip_coef
        d_v = np.where(err * err <= (v_clip - mb["returns"]) ** 2, err,
                       (v_clip - mb["returns"]) * inside) / v.size
    if slip == "value_grad_per_row":
        d_v = d_v * v.shape[1]  # divided by B alone, not by B N
    agent.critic.backward(d_v if slip == "no_vf_coef" else cfg.vf_coef * d_v, input_grad=False)
    return agent.flat_grads.copy()


def _clip_global(g, max_norm):
    norm = np.sqrt(np.vdot(g, g))
    return g * (max_norm / norm) if norm > max_norm else g.copy()


def _parameter_arrays(agent):
    """``(name, start, stop, shape)`` of each parameter array in ``agent.flat_params``."""
    out, start = [], 0
    for net in ("actor", "critic"):
        for i, layer in enumerate(getattr(agent, net).linears):
            for name, p in (("W", layer.W), ("b", layer.b)):
                out.append((f"{net} layer {i}'s {name}", start, start + p.size, p.shape))
                start += p.size
    return out


def _where_in(agent, flat_index):
    for name, start, stop, shape in _parameter_arrays(agent):
        if start <= flat_index < stop:
            idx = np.unravel_index(flat_index - start, shape)
            return f"{name} [{', '.join(str(int(i)) for i in idx)}]"
    return f"entry {flat_index}"


def _near(expected, got):
    exp, got = np.asarray(expected, dtype=float), np.asarray(got, dtype=float)
    scale = max(float(np.max(np.abs(exp))) if exp.size else 0.0, 1e-300)
    return exp.shape == got.shape and bool(np.all(np.abs(got - exp) <= 1e-10 * scale))


_UPDATE_ROUNDING = (" (within rounding of the expected values everywhere: your formula is right, "
                    "but the check is bit for bit, so compute in the library's order: the scale "
                    "factors first, (ent_coef / B) and vf_coef times the value loss's gradient, "
                    "the clip's one scale max_grad_norm / norm, and Adam's step in the order the "
                    "docstring of dylam_np.core.optim.Adam writes it, e.g. (g * g) * (1 - beta2), "
                    "not (1 - beta2) * g * g)")


def _float_or(x, default):
    try:
        return float(x)
    except (TypeError, ValueError):
        return float(default)


def _flat_difference(where, what, agent, expected, got, slips, scaled=None):
    """ExerciseError naming the first parameter array entry where ``got`` differs from
    ``expected``, with the slip ``got`` matches, or the rounding note."""
    if _same(expected, got):
        return
    if not isinstance(got, np.ndarray) or got.shape != expected.shape:
        raise ExerciseError(f"{where}: {what} is not an array like agent.flat_params")
    hint = next((_slip_of(name) for name, out in slips
                 if not _near(out, expected) and _near(out, got)), "")
    if not hint and _near(expected, got):
        hint = _UPDATE_ROUNDING
    i = int(np.argmax(~(got == expected)))
    if scaled is not None:
        # the clip scales every array alike, so a wrong critic gradient changes the actor's
        # too: undo each side's clip (from the norms before it) and name the first array wrong
        raw, norm, max_norm = scaled
        mine = got * (norm / max_norm) if norm > max_norm else got
        wrong = [a for _, a, b, _ in _parameter_arrays(agent) if not _near(raw[a:b], mine[a:b])]
        if wrong:
            a = wrong[0]
            i = a + int(np.argmax(~(got[a:] == expected[a:])))
    raise ExerciseError(f"{where}: {what} differ first at "
                        f"{_where_in(agent, i)}: expected {_num(expected[i])}, got {_num(got[i])}"
                        f"{hint}")


def _slip_of(name):
    return f" ({UPDATE_SLIPS[name]})"


def _update_case(agent, clip_vloss, max_grad_norm, ent_coef, clip_coef):
    agent.config.clip_vloss, agent.config.max_grad_norm = clip_vloss, max_grad_norm
    agent.config.ent_coef, agent.config.clip_coef = ent_coef, clip_coef
    return agent


def _minibatches(seed, K, T, steps):
    """A rollout of the capstone's agent, its GAE, and ``steps`` minibatches of it whose old
    log-probabilities and values are moved off the current ones, so that both clips bind."""
    agent = make_capstone_agent(seed, K, T)
    agent.collect()
    buf, cfg = agent.buffer, agent.config
    adv, ret = gae(buf.rewards, buf.values, buf.terminated, buf.truncated, buf.valid, cfg.gamma,
                   cfg.gae_lambda)
    data = buf.flat_valid(adv, ret)
    rng = np.random.default_rng([seed, 99])
    m = len(data["actions"])
    out = []
    for _ in range(steps):
        rows = rng.permutation(m)[: m // 2]
        mb = {k: v[rows].copy() for k, v in data.items()}
        mb["log_probs"] = mb["log_probs"] + rng.normal(0.0, 0.25, len(rows))
        mb["values"] = mb["values"] + rng.normal(0.0, 0.3, mb["values"].shape)
        out.append(mb)
    return out, np.array([0.5, 0.3, 0.2])


#: What the student's update may not call: the library's own update.
UPDATE_IT_YOURSELF = ("loss_and_grads", "learn", "iterate")


def check_ppo_update(fn, seed=0, steps=4):
    """``fn(agent, mb, lam) -> (policy_loss, value_loss, entropy, loss, grad_norm)``: one
    minibatch update of ``ppo.PPO``, as ``PPO.learn`` makes it, bit for bit.

    ``mb``: a minibatch dict as ``RolloutBuffer.flat_valid`` lays it out (``obs``, ``actions``,
    ``log_probs`` and ``values`` of the rollout, ``advantages[B, N]``, ``returns[B, N]``);
    ``lam[N]``: the weights. ``fn`` computes the weighted, normalised advantage (Eq. 4.12),
    the clipped surrogate (Eq. 4.13), the N-head value loss (clipped if
    ``config.clip_vloss``), the entropy bonus and ``loss = policy_loss - ent_coef * entropy +
    vf_coef * value_loss``; fills ``agent.flat_grads`` (the networks' gradient arrays are views
    of it) by backward passes of ``agent.actor`` and ``agent.critic``; clips them on their
    global norm at ``config.max_grad_norm``; and takes Adam's step on ``agent.flat_params``
    with the state of ``agent.optimizer`` (``m[0]``, ``v[0]``, ``t``, ``lr``, ``betas``,
    ``eps``). ``grad_norm`` is the norm before the clip. The checker runs it and the library's
    update from the same state on the same minibatches, ``steps`` in a row.
    """
    check = "check_ppo_update"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    cases = [("clipped value loss, the gradient clip binding", seed, True, 0.5, 0.01, 0.2),
             ("value loss not clipped, a loose gradient clip, more entropy", seed + 1, False,
              50.0, 0.05, 0.1)]
    for c, (label, s, clip_vloss, max_norm, ent, clip) in enumerate(cases, 1):
        minibatches, lam = _minibatches(s, 3, 20, steps)
        ref, mine, probe = (_update_case(make_capstone_agent(s, 3, 20), clip_vloss, max_norm,
                                         ent, clip) for _ in range(3))
        for step, mb in enumerate(minibatches, 1):
            where = f"{check} failed on case {c} of {len(cases)} ({label}), minibatch {step}"
            before = ref.flat_grads.copy()
            probe.flat_params[:] = ref.flat_params
            m0, v0, t0 = ref.optimizer.m[0].copy(), ref.optimizer.v[0].copy(), ref.optimizer.t
            probe.loss_and_grads(mb, lam)
            raw = probe.flat_grads.copy()
            slips = {k: _variant_grads(probe, mb, lam, k) for k in
                     ("clip_mask", "entropy_sign", "no_vf_coef", "value_min",
                      "value_grad_per_row", "entropy_grad_per_row",
                      "value_unclipped" if clip_vloss else "value_clipped_off")}
            expected = REFERENCES[check](ref, {k: v.copy() for k, v in mb.items()}, lam.copy())
            kept = {k: v.copy() for k, v in mb.items()}
            blocked = []
            if fn is not REFERENCES[check]:
                for name in UPDATE_IT_YOURSELF:
                    setattr(mine, name, _refuse(f"PPO.{name}"))
                    blocked.append((mine, name))
                mine.optimizer.step = _refuse("Adam.step")
                blocked.append((mine.optimizer, "step"))
            try:
                got = call_checked(where, one_blas_thread(fn),
                                   {"agent": mine, "mb": mb, "lam": lam.copy()})
            finally:
                for owner, name in blocked:
                    delattr(owner, name)
            for k, v in kept.items():
                if not _same(v, mb[k]):
                    raise ExerciseError(f"{where}: your code changed its input mb[{k!r}]; work "
                                        "on a copy (x = x.copy()) or build new arrays")
            _compare_update(where, ref, mine, probe, expected, got, mb, lam, raw, before, slips,
                            (m0, v0, t0))
    return f"{check}: passed on {len(cases)} random cases"


def _refuse(name):
    def refused(*args, **kwargs):
        raise ExerciseError(f"stage 2 asks you to write what {name} does yourself; call the "
                            "networks' forward and backward and Categorical's methods instead")
    return refused


def _loss_variants(agent, mb, lam, expected):
    """``name -> (policy_loss, value_loss, loss)`` of the slips that show in the loss terms."""
    from ...core.distributions import Categorical
    cfg = agent.config
    rhat = weighted_advantage(mb["advantages"], lam, cfg.adv_norm)
    obs = np.asarray(mb["obs"], dtype=agent.dtype)
    new_log_prob = Categorical(agent.actor.forward(obs)).log_prob(mb["actions"])
    ratio = np.exp(new_log_prob - mb["log_probs"])
    l1, l2 = -rhat * ratio, -rhat * np.clip(ratio, 1.0 - cfg.clip_coef, 1.0 + cfg.clip_coef)
    v = agent.critic.forward(obs)
    sq = (v - mb["returns"]) ** 2
    sq_clip = (mb["values"] + np.clip(v - mb["values"], -cfg.clip_coef, cfg.clip_coef)
               - mb["returns"]) ** 2
    pg, vl, ent = expected[0], expected[1], expected[2]
    return {"surrogate_max": np.mean(np.minimum(l1, l2)),
            "surrogate_unclipped": np.mean(l1),
            "value_unclipped" if cfg.clip_vloss else "value_clipped_off":
                0.5 * np.mean(np.maximum(sq, sq_clip) if not cfg.clip_vloss else sq),
            "value_min": 0.5 * np.mean(np.minimum(sq, sq_clip)) if cfg.clip_vloss else None,
            "entropy_sign": pg + cfg.ent_coef * ent + cfg.vf_coef * vl,
            "no_vf_coef": pg - cfg.ent_coef * ent + vl}


def _compare_update(where, ref, mine, probe, expected, got, mb, lam, raw, before, slips, adam0):
    from .checking import _mismatch
    if not isinstance(got, (tuple, list)) or len(got) != len(UPDATE_NAMES):
        what = f"{len(got)} values" if isinstance(got, (tuple, list)) else f"a {type(got).__name__}"
        raise ExerciseError(f"{where}: your function returned {what}, expected a tuple "
                            f"({', '.join(UPDATE_NAMES)})")
    # the loss terms at the state before the step: the probe agent holds it
    variants = None
    # the loss terms, then the gradients, then grad_norm (a wrong gradient has a wrong norm too,
    # and the gradient's message says more), then the step
    for name, e, g in zip(UPDATE_NAMES[:4], expected, got):
        problem = _mismatch(name, e, g, 0.0, 0.0)
        if not problem:
            continue
        hint = ""
        if name in ("policy_loss", "value_loss", "loss"):
            if variants is None:
                variants = _loss_variants(probe, mb, lam, expected)
            for slip, out in variants.items():
                if out is not None and _target(slip) == name and _close(out, g) \
                        and not _close(out, e):
                    hint = _slip_of(slip)
                    break
        if not hint and _close(e, g):
            hint = _UPDATE_ROUNDING
        raise ExerciseError(f"{where}: {problem}{hint}")
    cfg = ref.config
    clipped = ref.flat_grads
    grad_slips = [("not_clipped", raw),
                  ("per_tensor_clip", np.concatenate([
                      _clip_global(raw[a:b], cfg.max_grad_norm)
                      for _, a, b, _ in _parameter_arrays(ref)])),
                  ("no_zero_grad", _clip_global(before + raw, cfg.max_grad_norm))]
    grad_slips += [(k, _clip_global(g, cfg.max_grad_norm)) for k, g in slips.items()]
    _flat_difference(where, "the clipped gradients in agent.flat_grads", ref, clipped,
                     mine.flat_grads, grad_slips,
                     scaled=(raw, _float_or(got[4], expected[4]), cfg.max_grad_norm))
    problem = _mismatch("grad_norm", expected[4], got[4], 0.0, 0.0)
    if problem:
        e, g = expected[4], got[4]
        hint = (_slip_of("norm_after_clip") if _close(g, min(e, ref.config.max_grad_norm))
                and not _close(g, e) else _UPDATE_ROUNDING if _close(e, g) else "")
        raise ExerciseError(f"{where}: {problem}{hint}")
    m0, v0, t0 = adam0
    opt = ref.optimizer
    b1, b2 = opt.betas
    m1, v1 = b1 * m0 + (1 - b1) * clipped, b2 * v0 + (1 - b2) * (clipped * clipped)
    p0 = probe.flat_params
    step = opt.lr * m1 / (np.sqrt(v1) + opt.eps)
    t = t0 + 1
    full = opt.lr * (m1 / (1 - b1 ** t)) / (np.sqrt(v1 / (1 - b2 ** t)) + opt.eps)
    _flat_difference(where, "the parameters after the step", ref, ref.flat_params,
                     mine.flat_params, [("no_bias_correction", p0 - step), ("ascent", p0 + full)])
    if mine.optimizer.t != opt.t:
        raise ExerciseError(f"{where}: agent.optimizer.t is {mine.optimizer.t}, expected {opt.t} "
                            "(Adam counts its steps, one per minibatch; the bias correction "
                            "reads the count)")
    for name, a, b in (("m[0]", opt.m[0], mine.optimizer.m[0]), ("v[0]", opt.v[0], mine.optimizer.v[0])):
        _flat_difference(where, f"Adam's moment agent.optimizer.{name}", ref, a, b, [])


def _close(a, b):
    """Two numbers equal to within rounding."""
    try:
        a, b = float(a), float(b)
    except (TypeError, ValueError):
        return False
    return abs(a - b) <= 1e-10 * max(abs(a), abs(b), 1e-300)


def _target(slip):
    return {"surrogate_max": "policy_loss", "surrogate_unclipped": "policy_loss",
            "value_unclipped": "value_loss", "value_clipped_off": "value_loss",
            "value_min": "value_loss", "entropy_sign": "loss", "no_vf_coef": "loss"}[slip]
