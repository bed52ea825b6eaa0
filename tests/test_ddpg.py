"""Tests of dylam_np/core/ddpg.py: DDPG with reward weighting (Algorithms 1 and 3).

Self-contained: the environments are defined here (a 1-D point that must reach the origin,
with a two-component vector reward), wrapped in Gymnasium's ``SyncVectorEnv``.
"""
import copy

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.vector import SyncVectorEnv

from dylam_np.core.ddpg import (DDPG, DDPGConfig, actor_loss_and_grad, critic_loss_and_grad,
                           critic_targets, table2_preset)
from dylam_np.core.gradcheck import check_grads, numerical_grad
from dylam_np.core.nn import MLP, ReLU, load_state, save_state
from dylam_np.weighting import DyLam, StaticWeights


# --------------------------------------------------------------------------------------
# A tiny continuous task with a vector reward
# --------------------------------------------------------------------------------------

class PointToOrigin(gym.Env):
    """A point on a line, ``x_0 ~ U(-1, 1)``, moved by ``x <- x + 0.1 a``, ``a in [-1, 1]``.

    Reward components (MO-Gymnasium convention: a float vector): progress ``|x| - |x'|`` and
    energy ``-0.01 a^2``. The episode terminates when ``|x| < 0.05`` (``info["goal"]``) and is
    truncated after ``max_steps`` steps.
    """

    reward_dim = 2

    def __init__(self, max_steps=25, terminate_at_goal=True, low=-1.0, high=1.0):
        self.observation_space = spaces.Box(-2.0, 2.0, (1,), np.float64)
        self.action_space = spaces.Box(low, high, (1,), np.float64)
        self.reward_space = spaces.Box(np.array([-0.2, -0.01]), np.array([0.2, 0.0]),
                                       dtype=np.float64)
        self.max_steps, self.terminate_at_goal = max_steps, terminate_at_goal
        self.low, self.high = low, high

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = self.np_random.uniform(-1.0, 1.0), 0
        return np.array([self.x]), {}

    def step(self, action):
        # the env's own scale [low, high] mapped back to [-1, 1]
        a = float(np.clip(2.0 * (action[0] - self.low) / (self.high - self.low) - 1.0, -1, 1))
        x_new = float(np.clip(self.x + 0.1 * a, -2.0, 2.0))
        reward = np.array([abs(self.x) - abs(x_new), -0.01 * a * a])
        self.x, self.t = x_new, self.t + 1
        goal = abs(self.x) < 0.05
        terminated = bool(goal and self.terminate_at_goal)
        truncated = not terminated and self.t >= self.max_steps
        return np.array([self.x]), reward, terminated, truncated, {"goal": goal}


class ScalarPointToOrigin(PointToOrigin):
    """The same task with the scalar reward ``progress + energy`` (plain DDPG, N = 1)."""

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, float(reward.sum()), terminated, truncated, info


class VectorRewardSyncVectorEnv(SyncVectorEnv):
    """``SyncVectorEnv`` whose reward buffer is ``(K, N)``: Gymnasium's own is ``(K,)`` and
    cannot hold vector rewards (MO-Gymnasium's ``MOSyncVectorEnv`` does the same)."""

    def __init__(self, env_fns, **kwargs):
        super().__init__(env_fns, **kwargs)
        self._rewards = np.zeros((self.num_envs, self.envs[0].unwrapped.reward_dim))


def make_envs(k=2, **env_kwargs):
    return VectorRewardSyncVectorEnv([lambda: PointToOrigin(**env_kwargs) for _ in range(k)])


TINY = dict(actor_hidden=(16, 16), critic_hidden=(16, 16), batch_size=32, buffer_size=5000,
            learning_starts=200, env_steps_per_update=2, vector_steps_per_iteration=50,
            actor_lr=1e-3, critic_lr=1e-3, soft_update_rate=0.01, dtype="float64")


def make_agent(k=2, seed=0, weighting=None, envs=None, success_key=None, **overrides):
    weighting = DyLam([0.0, -0.1], [1.0, 0.0], queue_len=5, tau=0.0, keep_history=False) \
        if weighting is None else weighting
    return DDPG(make_envs(k) if envs is None else envs, weighting,
                DDPGConfig(**dict(TINY, **overrides)), seed=seed, success_key=success_key)


def agent_params(agent):
    nets = (agent.actor, agent.critic, agent.actor_target, agent.critic_target)
    return [p for net in nets for p in net.params()] + agent.actor_opt.m + agent.critic_opt.v


# --------------------------------------------------------------------------------------
# Gradients against centred finite differences
# --------------------------------------------------------------------------------------

def relu_masks(nets):
    return [layer._mask.copy() for net in nets for layer in net.layers if isinstance(layer, ReLU)]


def numerical_grads(f, params, nets):
    """``dL/dp`` for every array of ``params`` by ``core.gradcheck.numerical_grad``, checking at
    every evaluation that no ReLU of ``nets`` changed state (a step across a kink would make
    the difference meaningless)."""
    f()
    reference = relu_masks(nets)

    def loss():
        value = f()
        assert all(np.array_equal(a, b) for a, b in zip(reference, relu_masks(nets))), \
            "a finite-difference step crossed a ReLU kink: choose another seed"
        return value
    return [numerical_grad(loss, p) for p in params]


def networks(obs_dim=3, action_dim=2, n=3, seed=0):
    """An actor, an N-head critic and distinct target copies, as the agent builds them."""
    rng = np.random.default_rng(seed)
    actor = MLP([obs_dim, 8, 7, action_dim], "relu", "tanh", output_gain=1.0, rng=rng)
    critic = MLP([obs_dim + action_dim, 9, 8, n], "relu", rng=rng)
    actor_t = MLP(actor.sizes, "relu", "tanh", output_gain=1.0, rng=rng)
    critic_t = MLP(critic.sizes, "relu", rng=rng)
    for net in (actor, critic, actor_t, critic_t):  # non-zero biases, as after training
        for layer in net.linears:
            layer.b[...] = rng.normal(0.0, 0.1, layer.b.shape)
    return actor, critic, actor_t, critic_t


def random_batch(b=16, obs_dim=3, action_dim=2, n=3, seed=1):
    rng = np.random.default_rng(seed)
    return {"obs": rng.standard_normal((b, obs_dim)),
            "action": rng.uniform(-1, 1, (b, action_dim)),
            "reward": rng.standard_normal((b, n)),
            "next_obs": rng.standard_normal((b, obs_dim)),
            "terminated": (rng.random(b) < 0.3).astype(np.float64)}


def direct_critic_loss(critic, critic_t, actor_t, batch, gamma):
    """Eq. (4.10) written out independently, forward passes only."""
    a_next = actor_t.forward(batch["next_obs"])
    q_next = critic_t.forward(np.hstack([batch["next_obs"], a_next]))
    y = batch["reward"] + gamma * (1 - batch["terminated"][:, None]) * q_next
    q = critic.forward(np.hstack([batch["obs"], batch["action"]]))
    return np.mean((y - q) ** 2)


def direct_actor_loss(actor, critic, obs, lam):
    """Eq. (4.11) written out independently: ``-mean_i sum_j lam_j Q_j(s_i, mu(s_i))``."""
    q = critic.forward(np.hstack([obs, actor.forward(obs)]))
    return -np.mean(np.sum(q * lam, axis=1))


def test_critic_gradient_matches_finite_differences():
    actor, critic, actor_t, critic_t = networks()
    batch = random_batch()
    assert batch["terminated"].min() == 0 and batch["terminated"].max() == 1
    loss, _ = critic_loss_and_grad(critic, critic_t, actor_t, batch, gamma=0.95)
    analytic = [g.copy() for g in critic.grads()]
    assert loss == pytest.approx(direct_critic_loss(critic, critic_t, actor_t, batch, 0.95),
                                 rel=1e-14)
    numeric = numerical_grads(lambda: direct_critic_loss(critic, critic_t, actor_t, batch, 0.95),
                              critic.params(), nets=[critic])
    check_grads("critic, Eq. 4.10", [(f"p{i}", a, n) for i, (a, n) in
                                     enumerate(zip(analytic, numeric))])
    # the target networks receive no gradient
    assert all(np.all(g == 0) for g in critic_t.grads() + actor_t.grads())


def test_actor_gradient_matches_finite_differences():
    actor, critic, _, _ = networks()
    obs = random_batch()["obs"]
    lam = np.array([0.5, 0.2, 0.3])
    loss = actor_loss_and_grad(actor, critic, obs, lam)
    analytic = [g.copy() for g in actor.grads()]
    assert loss == pytest.approx(direct_actor_loss(actor, critic, obs, lam), rel=1e-14)
    numeric = numerical_grads(lambda: direct_actor_loss(actor, critic, obs, lam), actor.params(),
                              nets=[actor, critic])
    check_grads("actor, Eq. 4.11", [(f"p{i}", a, n) for i, (a, n) in
                                    enumerate(zip(analytic, numeric))])


def test_actor_step_leaves_critic_parameter_gradients_untouched():
    actor, critic, actor_t, critic_t = networks()
    batch = random_batch()
    critic_loss_and_grad(critic, critic_t, actor_t, batch, gamma=0.95)
    critic_grads = [g.copy() for g in critic.grads()]
    critic_params = [p.copy() for p in critic.params()]
    actor_loss_and_grad(actor, critic, batch["obs"], np.array([0.2, 0.3, 0.5]))
    for before, after in zip(critic_grads + critic_params, critic.grads() + critic.params()):
        np.testing.assert_array_equal(before, after)
    assert any(np.any(g != 0) for g in actor.grads())


def test_gradients_match_torch_autograd():
    torch = pytest.importorskip("torch")
    actor, critic, actor_t, critic_t = networks()
    batch = random_batch()
    lam = np.array([0.5, 0.2, 0.3])

    def torch_mlp(net):
        params = [torch.tensor(p, requires_grad=True) for p in net.params()]

        def forward(x):
            for i in range(0, len(params), 2):
                x = x @ params[i] + params[i + 1]
                if i + 2 < len(params):
                    x = torch.relu(x)
            return torch.tanh(x) if net is actor or net is actor_t else x
        return params, forward

    t = {k: torch.tensor(v) for k, v in batch.items()}
    c_params, c_fwd = torch_mlp(critic)
    _, ct_fwd = torch_mlp(critic_t)
    a_params, a_fwd = torch_mlp(actor)
    _, at_fwd = torch_mlp(actor_t)
    with torch.no_grad():
        q_next = ct_fwd(torch.cat([t["next_obs"], at_fwd(t["next_obs"])], 1))
        y = t["reward"] + 0.95 * (1 - t["terminated"][:, None]) * q_next
    ((y - c_fwd(torch.cat([t["obs"], t["action"]], 1))) ** 2).mean().backward()
    critic_loss_and_grad(critic, critic_t, actor_t, batch, gamma=0.95)
    for ours, theirs in zip(critic.grads(), c_params):
        np.testing.assert_allclose(ours, theirs.grad.numpy(), rtol=1e-10, atol=1e-13)
    q = c_fwd(torch.cat([t["obs"], a_fwd(t["obs"])], 1))
    (-(q * torch.tensor(lam)).sum(1).mean()).backward()
    actor_loss_and_grad(actor, critic, batch["obs"], lam)
    for ours, theirs in zip(actor.grads(), a_params):
        np.testing.assert_allclose(ours, theirs.grad.numpy(), rtol=1e-10, atol=1e-13)


def test_theorem_4_1_ddpg_weighted_heads_equal_composed_critic():
    """Eq. (4.11) at network level: weighting N heads by lambda in the actor loss is the
    same as training the actor on one critic whose output is ``sum_j lambda_j Q_j``, i.e.
    whose last layer is ``W' = W_last @ lambda``, ``b' = b_last @ lambda``."""
    actor, critic, _, _ = networks(n=4)
    obs = random_batch(b=32, n=4)["obs"]
    lam = np.array([0.1, 0.4, 0.25, 0.25])
    composed = MLP([critic.sizes[0], 9, 8, 1], "relu", rng=np.random.default_rng(5))
    for src, dst in zip(critic.linears[:-1], composed.linears[:-1]):
        dst.W[...], dst.b[...] = src.W, src.b
    composed.linears[-1].W[...] = (critic.linears[-1].W @ lam)[:, None]
    composed.linears[-1].b[...] = [critic.linears[-1].b @ lam]
    actor_composed = copy.deepcopy(actor)

    loss_heads = actor_loss_and_grad(actor, critic, obs, lam)
    loss_composed = actor_loss_and_grad(actor_composed, composed, obs, np.array([1.0]))
    assert loss_heads == pytest.approx(loss_composed, abs=1e-12)
    for g_heads, g_composed in zip(actor.grads(), actor_composed.grads()):
        np.testing.assert_allclose(g_heads, g_composed, rtol=0, atol=1e-12)
    assert max(np.abs(g).max() for g in actor.grads()) > 1e-3  # not trivially zero


# --------------------------------------------------------------------------------------
# Critic targets, Eq. (4.10)
# --------------------------------------------------------------------------------------

def test_critic_targets_by_hand():
    reward = np.array([[1.0, 2.0], [3.0, 4.0], [-1.0, 0.5]])
    terminated = np.array([0.0, 1.0, 0.0])
    q_next = np.array([[10.0, 20.0], [30.0, 40.0], [-2.0, 4.0]])
    y = critic_targets(reward, terminated, q_next, gamma=0.5)
    # row 0: 1 + 0.5*10, 2 + 0.5*20; row 1 is terminal: no bootstrap; row 2: -1 - 1, 0.5 + 2
    np.testing.assert_array_equal(y, [[6.0, 12.0], [3.0, 4.0], [-2.0, 2.5]])


def test_terminal_transitions_are_not_bootstrapped_in_the_loss():
    actor, critic, actor_t, critic_t = networks()
    batch = random_batch()
    batch["terminated"][:] = 1.0
    loss, _ = critic_loss_and_grad(critic, critic_t, actor_t, batch, gamma=0.95)
    q = critic.forward(np.hstack([batch["obs"], batch["action"]]))
    assert loss == pytest.approx(np.mean((batch["reward"] - q) ** 2), rel=1e-14)
    # changing the target networks changes nothing when every transition is terminal
    for p in critic_t.params():
        p += 1.0
    assert critic_loss_and_grad(critic, critic_t, actor_t, batch, 0.95)[0] == loss


# --------------------------------------------------------------------------------------
# The agent: order of the update, rollouts, episodes, seeding, checkpoints, learning
# --------------------------------------------------------------------------------------

class SpyWeights(StaticWeights):
    """Static weights that record the agent's networks each time ``update`` is called."""

    def __init__(self, lam):
        super().__init__(lam)
        self.agent, self.calls = None, []

    def update(self):
        self.calls.append(([p.copy() for p in self.agent.critic.params()],
                           [p.copy() for p in self.agent.actor.params()]))
        return self.weights


def test_weights_move_between_the_critic_and_the_actor_update():
    spy = SpyWeights([0.5, 0.5])
    agent = make_agent(weighting=spy)
    spy.agent = agent
    rng = np.random.default_rng(0)
    agent.replay.add(rng.standard_normal((64, 1)), rng.uniform(-1, 1, (64, 1)),
                     rng.standard_normal((64, 2)), rng.standard_normal((64, 1)), np.zeros(64))
    critic0 = [p.copy() for p in agent.critic.params()]
    actor0 = [p.copy() for p in agent.actor.params()]
    agent.update()
    assert len(spy.calls) == 1  # once per gradient step
    critic_at_call, actor_at_call = spy.calls[0]
    assert any(np.any(a != b) for a, b in zip(critic_at_call, critic0))  # critic already stepped
    assert all(np.array_equal(a, b) for a, b in zip(actor_at_call, actor0))  # actor not yet
    assert any(np.any(a != b) for a, b in zip(agent.actor.params(), actor0))
    agent.update()
    assert len(spy.calls) == 2 and agent.n_updates == 2


def collect(agent, iterations):
    episodes = []
    for _ in range(iterations):
        agent.iterate()
        episodes += agent.pop_episodes()
    return episodes


def test_autoreset_steps_are_not_stored_and_truncations_are_bootstrapped():
    agent = make_agent(k=1, learning_starts=10 ** 9)  # collection only
    episodes = collect(agent, 20)  # 1000 vector steps, episodes of at most 25
    n = len(agent.replay)
    obs, next_obs = agent.replay.obs[:n, 0], agent.replay.next_obs[:n, 0]
    term, reward = agent.replay.terminated[:n], agent.replay.reward[:n]
    # every stored row is a real transition: the finished episodes plus the one in progress
    assert n == sum(e["length"] for e in episodes) + agent.tracker.lengths[0]
    assert 1000 == n + len(episodes)  # one reset step per episode, not stored
    assert agent.global_step == n  # global_step counts transitions
    # with one env, consecutive rows chain (s' = next s) except across episode boundaries
    breaks = np.flatnonzero(next_obs[:-1] != obs[1:])
    ends = np.cumsum([e["length"] for e in episodes]) - 1
    np.testing.assert_array_equal(breaks, ends[ends < n - 1])
    # terminated only where the goal was reached; truncated episodes end with terminated False
    reached = np.array([e["info"]["goal"] for e in episodes])
    assert 0 < reached.sum() < len(episodes)
    np.testing.assert_array_equal(term[ends], reached)
    assert term.sum() == reached.sum()
    assert all(e["length"] == 25 for e, r in zip(episodes, reached) if not r)
    # episode returns are the undiscounted sums of the stored rewards (no reset-step zeros)
    starts = np.concatenate([[0], ends[:-1] + 1])
    for e, s, t in zip(episodes, starts, ends):
        np.testing.assert_allclose(e["returns"], reward[s:t + 1].sum(0), rtol=1e-5, atol=1e-6)


def test_episodes_feed_the_reward_queue_and_report_format():
    dylam = DyLam([0.0, -0.1], [1.0, 0.0], queue_len=5, tau=0.0, keep_history=False)
    agent = make_agent(k=3, weighting=dylam, success_key="goal")
    episodes = collect(agent, 6)
    assert len(episodes) >= 5
    e = episodes[-1]
    assert {"step", "returns", "train_returns", "original_return", "length", "success",
            "info"} <= set(e)
    assert e["returns"].shape == (2,) and isinstance(e["length"], int)
    assert isinstance(e["info"]["goal"], bool)
    assert all(ep["success"] == float(ep["info"]["goal"]) for ep in episodes)
    assert all(0 < e["step"] <= agent.global_step for e in episodes)
    np.testing.assert_array_equal(np.diff([e["step"] for e in episodes]) >= 0, True)
    np.testing.assert_array_equal(np.array(dylam.queue), [e["returns"] for e in episodes[-5:]])
    weights = agent.pop_weights()
    assert weights and all(w.shape == (2,) for _, w in weights) and agent.pop_weights() == []
    # DyLam's weights moved away from uniform once its queue was full
    assert not np.allclose(weights[-1][1], 0.5)


def test_same_seed_same_parameters_and_different_seed_differs():
    a, b, c = make_agent(seed=3), make_agent(seed=3), make_agent(seed=4)
    for agent in (a, b, c):
        collect(agent, 6)
    assert a.n_updates > 100
    for pa, pb, pc in zip(agent_params(a), agent_params(b), agent_params(c)):
        np.testing.assert_array_equal(pa, pb)
    assert any(not np.array_equal(pa, pc) for pa, pc in zip(agent_params(a), agent_params(c)))


def test_state_dict_round_trip_restores_everything_and_resumes_reproducibly(tmp_path):
    run = make_agent(seed=11)
    collect(run, 10)  # 1000 env steps
    save_state(tmp_path / "ckpt.npz", run.state_dict())
    resumed = []
    for _ in range(2):  # two fresh processes would do the same: fresh agents, same file
        dylam = DyLam([0.0, -0.1], [1.0, 0.0], queue_len=5, tau=0.0, keep_history=False)
        agent = make_agent(seed=11, weighting=dylam)
        agent.load_state_dict(load_state(tmp_path / "ckpt.npz"))
        for pa, pr in zip(agent_params(run), agent_params(agent)):
            np.testing.assert_array_equal(pa, pr)
        np.testing.assert_array_equal(agent.noise.x, run.noise.x)
        np.testing.assert_array_equal(agent.weighting.weights, run.weighting.weights)
        np.testing.assert_array_equal(agent.replay.obs, run.replay.obs)
        assert (agent.global_step, agent.n_updates) == (run.global_step, run.n_updates)
        collect(agent, 10)
        resumed.append(agent)
    a, b = resumed
    assert a.global_step == b.global_step > 1500
    for pa, pb in zip(agent_params(a), agent_params(b)):
        np.testing.assert_array_equal(pa, pb)
    np.testing.assert_array_equal(a.weighting.weights, b.weighting.weights)


def test_resume_without_replay():
    agent = make_agent(seed=1)
    collect(agent, 4)
    state = agent.state_dict(include_replay=False)
    assert "replay" not in state
    fresh = make_agent(seed=1)
    fresh.load_state_dict(state)
    assert len(fresh.replay) == 0 and fresh.global_step == agent.global_step
    losses = fresh.iterate()  # envs reset; learning waits for learning_starts transitions
    assert np.isnan(losses["critic_loss"])
    assert len(fresh.replay) == 100 - len(fresh.pop_episodes())  # minus the reset steps
    for pa, pf in zip(agent.actor.params(), fresh.actor.params()):
        np.testing.assert_array_equal(pa, pf)


def test_greedy_act_is_the_policy_in_the_env_scale():
    envs = VectorRewardSyncVectorEnv([lambda: PointToOrigin(low=0.0, high=4.0)] * 2)
    agent = make_agent(envs=envs, actor_output_gain=3.0)
    obs = np.linspace(-1, 1, 7)[:, None]
    mu = agent.actor.forward(obs)
    np.testing.assert_allclose(agent.act(obs), 2.0 * (mu + 1.0), rtol=1e-14)
    np.testing.assert_allclose(agent.act(obs[3]), 2.0 * (mu[3] + 1.0), rtol=1e-14)
    np.testing.assert_array_equal(agent.act(obs), agent.act(obs))  # deterministic
    collect(agent, 2)  # stored actions stay in the actor's [-1, 1] scale
    stored = agent.replay.action[:len(agent.replay)]
    assert stored.min() >= -1.0 and stored.max() <= 1.0 and stored.min() < -0.5


def test_scalar_ddpg_is_the_case_n_equals_one():
    envs = SyncVectorEnv([ScalarPointToOrigin for _ in range(2)])  # rewards of shape (K,)
    agent = DDPG(envs, StaticWeights([1.0]), DDPGConfig(**dict(TINY, dtype="float32")), seed=0)
    episodes = collect(agent, 5)
    assert agent.replay.reward.shape[1] == 1 and agent.n_updates > 0
    assert all(p.dtype == np.float32 for p in agent.actor.params() + agent.critic_opt.m)
    assert np.all(np.isfinite(agent.iterate()["critic_loss"]))
    assert episodes[0]["returns"].shape == (1,)
    with pytest.raises(ValueError, match="components"):
        DDPG(make_envs(2), StaticWeights([1.0]), DDPGConfig(**TINY), seed=0).iterate()


def test_table2_preset_sizes():
    cfg = table2_preset()
    assert cfg.actor_hidden == (256, 256, 512, 512, 256)
    assert cfg.critic_hidden == (512, 512, 1024, 512, 512)
    assert (cfg.buffer_size, cfg.learning_starts, cfg.num_envs) == (5_000_000, 100_000, 4)
    assert (cfg.env_steps_per_update, cfg.batch_size, cfg.gamma) == (20, 256, 0.95)
    assert 1 - cfg.soft_update_rate == pytest.approx(0.995) and cfg.actor_lr == cfg.critic_lr == 1e-4
    assert (cfg.sigma_init, cfg.sigma_decay, cfg.sigma_decay_every, cfg.sigma_min,
            cfg.noise_theta) == (0.8, 0.99, 3000, 0.15, 0.15)
    agent = DDPG(make_envs(4), StaticWeights([0.5, 0.5]), table2_preset(buffer_size=256), seed=0)
    assert agent.actor.sizes == [1, 256, 256, 512, 512, 256, 1]
    assert agent.critic.sizes == [2, 512, 512, 1024, 512, 512, 2]
    assert len(agent.actor.linears) == len(agent.critic.linears) == 6


# --------------------------------------------------------------------------------------
# Learning smoke test
# --------------------------------------------------------------------------------------

def evaluate(agent, episodes=20):
    """Mean greedy return per component over fixed start states."""
    env, returns = PointToOrigin(), []
    for k in range(episodes):
        obs, _ = env.reset(seed=10_000 + k)
        total, done = np.zeros(2), False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(agent.act(obs))
            total += reward
            done = terminated or truncated
        returns.append(total)
    return np.mean(returns, axis=0)


def test_ddpg_dylam_learns_to_reach_the_origin():
    dylam = DyLam([0.0, -0.1], [1.0, 0.0], queue_len=10, tau=0.0, keep_history=False)
    agent = make_agent(seed=0, weighting=dylam, actor_hidden=(32, 32), critic_hidden=(32, 32),
                       batch_size=64, learning_starts=500, env_steps_per_update=1,
                       sigma_init=0.5, sigma_decay=0.9, sigma_decay_every=200, sigma_min=0.1)
    env = PointToOrigin()
    reachable = np.mean([abs(env.reset(seed=10_000 + k)[0][0]) for k in range(20)])  # 0.39
    before = evaluate(agent)
    assert abs(before[0]) < 0.05 * reachable  # the initial policy barely moves
    collect(agent, 25)  # 2500 env steps, ~2000 gradient steps
    after = evaluate(agent)
    # progress can reach |x_0| - 0.05 at best; the energy cost stays small
    assert after[0] > 0.7 * reachable, (reachable, after)
    assert after.sum() > before.sum() + 0.5 * reachable, (reachable, before, after)
    assert not np.allclose(dylam.weights, 0.5)  # DyLam has been moving the weights
