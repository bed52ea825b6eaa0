"""PPO (Algorithms 2 and 4): hand-derived loss gradients against finite differences."""
import gymnasium as gym
import numpy as np
import pytest

import tests.toy_envs  # noqa: F401  (registers ToyVec-v0)
from dylam_np.core.ppo import (PPO, PPOConfig, _mean, _std, clipped_surrogate, clipped_value_loss,
                          weighted_advantage)
from dylam_np.core.distributions import NonFiniteLogits
from dylam_np.weighting import StaticWeights
from envs.vector import make_vector_env
from dylam_np.core.gradcheck import numerical_grad, rel_error


def flat_config(**cfg):
    cfg.setdefault("dtype", "float64")
    return PPOConfig(num_envs=2, num_steps=16, **cfg)


def make_agent(n_components=2, adv_norm="weighted", seed=0, **cfg):
    env_id = "ToyVec-v0" if n_components == 2 else "ToyOne-v0"
    cfg.setdefault("dtype", "float64")  # finite differences need float64 networks
    config = PPOConfig(num_envs=2, num_steps=16, adv_norm=adv_norm, **cfg)
    envs = make_vector_env(lambda: gym.make(env_id), 2, n_components)
    weights = StaticWeights(np.full(n_components, 1.0 / n_components))
    return PPO(envs, weights, config, seed=seed, total_steps=10_000)


def away_from(rng, size, low, high, kinks, margin=0.02):
    """Uniform draws in [low, high] kept ``margin`` away from each kink, so that the
    finite-difference stencil never straddles a corner of the clipped losses."""
    x = rng.uniform(low, high, size)
    while True:
        bad = np.any(np.abs(x[..., None] - np.asarray(kinks)) < margin, axis=-1)
        if not bad.any():
            return x
        x[bad] = rng.uniform(low, high, bad.sum())


def random_minibatch(agent, rng, B=24, ratio_spread=0.1):
    obs_dim = agent.actor.sizes[0]
    n = agent.n_components
    clip = agent.config.clip_coef
    obs = rng.normal(size=(B, obs_dim))
    from dylam_np.core.distributions import Categorical
    dist = Categorical(agent.actor.forward(obs))
    actions = dist.sample(rng)
    # log ratio = new - old: keep it off log(1 +- clip); keep V - V_old off +-clip
    log_ratio = away_from(rng, B, -ratio_spread, ratio_spread, [np.log1p(clip), np.log1p(-clip)])
    old_log_probs = dist.log_prob(actions) - log_ratio
    old_values = agent.critic.forward(obs) - away_from(rng, (B, n), -0.6, 0.6, [-clip, clip])
    return {
        "obs": obs,
        "actions": actions,
        "log_probs": old_log_probs,
        "values": old_values,
        "advantages": rng.normal(size=(B, n)),
        "returns": old_values + rng.normal(size=(B, n)),
    }


def finite_difference(agent, mb, lam, param):
    return numerical_grad(lambda: agent.loss_and_grads(mb, lam)["loss"], param)


@pytest.mark.parametrize("adv_norm", ["weighted", "joint", "none", "component"])
@pytest.mark.parametrize("ratio_spread", [0.1, 0.6])  # mostly unclipped / many clipped
def test_ppo_loss_gradients_match_finite_differences(adv_norm, ratio_spread):
    agent = make_agent(adv_norm=adv_norm, hidden=(16, 16))
    # The policy head starts at gain 0.01, which makes every actor gradient ~100x smaller
    # than the loss and leaves finite differences at the mercy of rounding; gain ~1 here.
    agent.actor.linears[-1].W *= 100.0
    rng = np.random.default_rng(3)
    mb = random_minibatch(agent, rng, ratio_spread=ratio_spread)
    lam = np.array([0.7, 0.3])
    agent.loss_and_grads(mb, lam)
    analytic = [g.copy() for g in agent.actor.grads() + agent.critic.grads()]
    worst = 0.0
    for p, a in zip(agent.actor.params() + agent.critic.params(), analytic):
        n = finite_difference(agent, mb, lam, p)
        worst = max(worst, rel_error(a, n))
    print(f"PPO loss ({adv_norm}, spread {ratio_spread}): worst relative error {worst:.2e}")
    # 1e-6, not the network core's 1e-7: the whole PPO loss sums three terms of different
    # scales, and its smallest gradient entries (~1e-7 of the loss) sit at the stencil's
    # rounding floor. A wrong derivative shows up as an error of order 1, not 1e-6.
    assert worst < 1e-6


@pytest.mark.parametrize("shape", [(2,), (7,), (128,), (129,), (512, 10), (128, 4)])
def test_the_unwrapped_mean_and_std_give_numpys_bits(shape):
    rng = np.random.default_rng(shape[0])
    for _ in range(50):
        x = rng.normal(size=shape) * 10.0 ** rng.integers(-3, 4) + rng.normal() * 100
        assert _mean(x) == x.mean() and _std(x) == x.std()
        flags = rng.random(shape) < 0.3
        assert _mean(flags) == flags.mean()


def test_clipped_surrogate_gradient_is_zero_where_the_clip_binds():
    rhat = np.array([1.0, 1.0, -1.0, -1.0])
    old = np.zeros(4)
    new = np.log(np.array([1.5, 0.5, 0.5, 1.5]))  # ratio out of [0.8, 1.2] on both sides
    loss, grad, _ = clipped_surrogate(new, old, rhat, 0.2)
    # A > 0, r = 1.5: clipped term 1.2 binds -> no gradient; r = 0.5: unclipped -0.5 binds.
    # A < 0, r = 0.5: clipped 0.8 binds -> no gradient; r = 1.5: unclipped binds.
    np.testing.assert_allclose(grad, np.array([0.0, -0.5, 0.0, 1.5]) / 4)
    assert loss == pytest.approx(np.mean([-1.2, -0.5, 0.8, 1.5]))


def test_clipped_value_loss_by_hand():
    new = np.array([[1.0, 0.0]])
    old = np.array([[0.0, 0.0]])
    ret = np.array([[2.0, 1.0]])
    loss, grad = clipped_value_loss(new, old, ret, 0.2)
    # head 0: unclipped (1-2)^2 = 1, clipped (0.2-2)^2 = 3.24 -> 3.24, no gradient
    # head 1: both (0-1)^2 = 1 -> gradient (0 - 1) / 2 elements
    assert loss == pytest.approx(0.5 * (3.24 + 1.0) / 2)
    np.testing.assert_allclose(grad, np.array([[0.0, -0.5]]))


def test_weighted_normalisation_is_scalar_normalisation_of_rhat():
    rng = np.random.default_rng(0)
    adv = rng.normal(size=(50, 3))
    lam = np.array([0.2, 0.5, 0.3])
    rhat = adv @ lam
    np.testing.assert_allclose(weighted_advantage(adv, lam, "weighted"),
                               (rhat - rhat.mean()) / (rhat.std() + 1e-8))
    joint = (adv - adv.mean()) / (adv.std() + 1e-8)
    np.testing.assert_allclose(weighted_advantage(adv, lam, "joint"), joint @ lam)
    np.testing.assert_allclose(weighted_advantage(adv, lam, "none"), rhat)


def test_invalid_config_names_the_value():
    with pytest.raises(ValueError, match="'bogus'"):
        PPOConfig(adv_norm="bogus")
    with pytest.raises(ValueError, match="num_steps"):
        PPOConfig(num_steps=0)
    with pytest.raises(ValueError, match="'float16'"):
        PPOConfig(dtype="float16")


def test_rollout_masks_reset_steps_and_counts_only_real_steps():
    agent = make_agent()
    agent.collect()
    buf = agent.buffer
    done = buf.terminated | buf.truncated
    # every step right after a done is Gymnasium's reset step: invalid, reward 0
    assert np.array_equal(buf.valid[1:], ~done[:-1])
    assert np.all(buf.rewards[~buf.valid] == 0)
    assert agent.global_step == int(buf.valid.sum())


def test_a_diverged_actor_stops_the_rollout_with_nothing_of_it_booked():
    agent = make_agent()
    agent.iterate()
    agent.pop_episodes()
    step = agent.global_step
    sums, lengths = agent.tracker.sums.copy(), agent.tracker.lengths.copy()
    queue = [q.copy() for q in getattr(agent.weighting, "queue", [])]
    agent.actor.linears[-1].b[0] = np.nan  # every logit row is NaN from the next step on
    with pytest.raises(NonFiniteLogits, match="rollout step 0"), np.errstate(invalid="ignore"):
        agent.iterate()
    # nothing of the failed rollout is booked: no step, no episode, no partial return
    assert agent.global_step == step and not agent.pop_episodes()
    np.testing.assert_array_equal(agent.tracker.sums, sums)
    np.testing.assert_array_equal(agent.tracker.lengths, lengths)
    assert len(getattr(agent.weighting, "queue", [])) == len(queue)


def test_observations_of_any_shape_are_flattened_per_env():
    # a (3,) observation reshaped to (1, 3): the agent reads [K, 3] rows all the same
    make = lambda: gym.wrappers.ReshapeObservation(gym.make("ToyVec-v0"), (1, 3))  # noqa: E731
    flat, shaped = make_agent(), PPO(make_vector_env(make, 2, 2), StaticWeights([0.5, 0.5]),
                                     flat_config(), seed=0, total_steps=10_000)
    flat.iterate()
    shaped.iterate()
    np.testing.assert_array_equal(flat.buffer.obs, shaped.buffer.obs)
    np.testing.assert_array_equal(flat.actor.params()[0], shaped.actor.params()[0])


def test_same_seed_same_parameters():
    a, b = make_agent(seed=5), make_agent(seed=5)
    for _ in range(3):
        a.iterate()
        b.iterate()
    for p, q in zip(a.actor.params() + a.critic.params(), b.actor.params() + b.critic.params()):
        assert np.array_equal(p, q)
    c = make_agent(seed=6)
    c.iterate()
    assert not np.array_equal(c.actor.params()[0], a.actor.params()[0])




def test_float32_networks_give_the_float64_loss_to_single_precision():
    """The default float32 networks compute the same loss as float64 ones with the same
    weights, to float32 rounding (the gradient checks above run in float64)."""
    a, b = make_agent(dtype="float64"), make_agent(dtype="float32")
    b.actor.load_state_dict(a.actor.state_dict())
    b.critic.load_state_dict(a.critic.state_dict())
    assert b.flat_params.dtype == np.float32
    mb = random_minibatch(a, np.random.default_rng(0))
    lam = np.array([0.5, 0.5])
    la, lb = a.loss_and_grads(mb, lam), b.loss_and_grads(mb, lam)
    assert lb["loss"] == pytest.approx(la["loss"], rel=1e-5)
    np.testing.assert_allclose(b.flat_grads, a.flat_grads, rtol=1e-3, atol=1e-6)


def test_component_normalisation_standardises_each_advantage_before_weighting():
    """adv_norm="component": Rhat = normalise(sum_i lam_i (A_i - mean A_i) / std A_i), so a
    component's share of Rhat does not depend on the scale of its advantage."""
    from dylam_np.core.ppo import weighted_advantage
    rng = np.random.default_rng(0)
    a = rng.normal(size=(256, 3))
    lam = np.array([0.2, 0.3, 0.5])
    scaled = a * np.array([1.0, 100.0, 0.01]) + 5.0
    by_hand = sum(lam[i] * (scaled[:, i] - scaled[:, i].mean()) / (scaled[:, i].std() + 1e-8)
                  for i in range(3))  # PPO's normalisation adds 1e-8 to each std
    by_hand = (by_hand - by_hand.mean()) / (by_hand.std() + 1e-8)
    np.testing.assert_allclose(weighted_advantage(scaled, lam, "component"), by_hand, rtol=1e-10)
    np.testing.assert_allclose(weighted_advantage(a, lam, "component"),
                               weighted_advantage(scaled, lam, "component"), atol=1e-5)
    # "weighted" is not scale-free: the x100 component dominates it
    w = weighted_advantage(scaled, lam, "weighted")
    assert np.corrcoef(w, scaled[:, 1])[0, 1] > 0.99


def test_log_heads_adds_each_heads_diagnostics_computed_from_the_rollout():
    from dylam_np.core.ppo import head_diagnostics
    rng = np.random.default_rng(3)
    data = {"values": rng.normal(size=(200, 3)), "returns": rng.normal(size=(200, 3)),
            "advantages": rng.normal(size=(200, 3)) * [1.0, 2.0, 3.0]}
    d = head_diagnostics(data)
    for i in range(3):
        v, g = data["values"][:, i], data["returns"][:, i]
        assert d[f"ev_{i}"] == pytest.approx(1 - np.var(g - v) / np.var(g), rel=1e-12)
        assert d[f"vmse_{i}"] == pytest.approx(0.5 * np.mean((v - g) ** 2), rel=1e-12)
        assert d[f"astd_{i}"] == pytest.approx(np.std(data["advantages"][:, i]), rel=1e-12)
    agent = make_agent(log_heads=True)  # two components
    losses = agent.iterate()
    assert agent.loss_names[-6:] == ("ev_0", "ev_1", "vmse_0", "vmse_1", "astd_0", "astd_1")
    assert set(agent.loss_names) <= set(losses)
    assert make_agent().loss_names == PPO.loss_names  # off by default: losses.csv unchanged
