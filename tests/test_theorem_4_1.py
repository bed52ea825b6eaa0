"""Theorem 4.1.1 (Extended Policy Gradient theorem, Eq. 4.1) and its premise, Russell-Zimdars.

Theorem 4.1.1 says: plugging the weighted sum of per-component action values
sum_i lambda_i Q_i(s, a) into the Policy Gradient theorem gives the gradient of the composed
objective, the J of the reward sum_i lambda_i r_i.
"""
import numpy as np
import pytest

from dylam_np import theory as T
from dylam_np.core.gradcheck import numerical_grad

# =============================================================================================
# Theorem 4.1.1, tabular and exact (dylam_np.theory): no sampling, no networks
#
# Tolerances. The weighted gradient (Eq. 4.1, right side) and the composed gradient (left
# side) are two exact computations that differ only in the order of floating-point sums, so
# they agree to ~1e-15 relative; we allow 1e-12. Against the package's finite difference of
# J (dylam_np.gradcheck: policy evaluation alone, no gradient formula; fourth-order stencil,
# h = 1e-4, truncation ~ h^4 and round-off ~ 1e-12 |J|) we ask for a relative error (in the
# Euclidean norm over all of theta) below 1e-8: far below what a wrong formula gives (a
# missing p_pi, a missing baseline term or a wrong lambda are all O(1) relative errors).
# =============================================================================================

RTOL_EXACT = 1e-12
RTOL_FINITE_DIFFERENCE = 1e-8


def _rel(a, b):
    return np.linalg.norm(a - b) / max(1e-300, np.linalg.norm(b))


def _finite_difference_gradient(mdp, theta, lam):
    """``core.gradcheck.numerical_grad`` of J(theta) = sum_i lam_i mu0 @ V_i (policy evaluation only)."""
    theta = np.array(theta, dtype=np.float64)
    return numerical_grad(lambda: T.J(mdp, theta, lam), theta)


def _cases():
    """(name, mdp, theta, lam): random MDPs, Fig. 3 and Fig. 5, random policies and weights."""
    rng = np.random.default_rng(41)
    cases = []
    for k in range(4):
        mdp = T.random_mdp(rng, n_states=5 + k, n_actions=2 + k % 2, n_components=2 + k,
                           gamma=(0.5, 0.9, 0.95, 0.99)[k], n_terminal=k % 2)
        cases.append((f"random{k}", mdp))
    cases.append(("fig3", T.fig3_mdp()))
    cases.append(("fig5", T.grid_world_fig5(gamma=0.9)))
    cases.append(("fig5_slip", T.grid_world_fig5(gamma=0.9, slip=0.2)))
    out = []
    for name, mdp in cases:
        theta = rng.normal(size=(mdp.n_states, mdp.n_actions))
        lam = rng.uniform(-1, 2, size=mdp.n_components)  # any real weights, not only the simplex
        out.append(pytest.param(mdp, theta, lam, id=name))
    return out


@pytest.mark.parametrize("mdp, theta, lam", _cases())
def test_theorem_4_1_tabular_weighted_gradient_equals_composed_gradient(mdp, theta, lam):
    weighted = T.weighted_policy_gradient(mdp, theta, lam)  # Eq. (4.1): sum_i lam_i Q_i inside
    composed = T.policy_gradient(T.compose_rewards(mdp, lam), theta)[0]  # Eq. (2.8) on sum_i lam_i r_i
    assert _rel(weighted, composed) < RTOL_EXACT
    # ... and it is the same lambda-combination of the per-component gradients grad J_i.
    assert _rel(weighted, np.tensordot(lam, T.policy_gradient(mdp, theta), axes=1)) < RTOL_EXACT


@pytest.mark.parametrize("mdp, theta, lam", _cases())
def test_theorem_4_1_tabular_gradient_equals_finite_difference_of_J(mdp, theta, lam):
    numeric = _finite_difference_gradient(mdp, theta, lam)
    for form in ("integral", "score"):  # both lines of Eq. (2.8) / (4.4)
        weighted = T.weighted_policy_gradient(mdp, theta, lam, form=form)
        assert _rel(weighted, numeric) < RTOL_FINITE_DIFFERENCE
        composed = T.policy_gradient(T.compose_rewards(mdp, lam), theta, form=form)[0]
        assert _rel(composed, numeric) < RTOL_FINITE_DIFFERENCE


@pytest.mark.parametrize("mdp, theta, lam", _cases())
def test_theorem_4_1_tabular_russell_zimdars_decomposition(mdp, theta, lam):
    """Q_pi of the composed reward sum_i lam_i r_i is sum_i lam_i Q_i_pi (the proof's Eq. 4.3 step)."""
    pi = T.softmax_policy(theta)
    composed = T.compose_rewards(mdp, lam)
    np.testing.assert_allclose(T.Q_pi(composed, pi)[0], np.tensordot(lam, T.Q_pi(mdp, pi), axes=1),
                               rtol=RTOL_EXACT, atol=RTOL_EXACT)
    np.testing.assert_allclose(T.V_pi(composed, pi)[0], np.tensordot(lam, T.V_pi(mdp, pi), axes=1),
                               rtol=RTOL_EXACT, atol=RTOL_EXACT)


def test_theorem_4_1_tabular_check_can_fail():
    """The finite-difference check notices a wrong weighting (lambda applied to the wrong Q_i)."""
    mdp = T.random_mdp(np.random.default_rng(3), n_components=2)
    theta = np.random.default_rng(4).normal(size=(mdp.n_states, mdp.n_actions))
    lam = np.array([0.3, 1.2])
    wrong = T.weighted_policy_gradient(mdp, theta, lam[::-1])
    assert _rel(wrong, _finite_difference_gradient(mdp, theta, lam)) > 1e-2


# =============================================================================================
# Theorem 4.1.1 in the algorithms: PPO (Eqs. 4.12-4.13) with the project's real networks.
# (DDPG's network-level check, Eq. 4.11, is test_theorem_4_1_ddpg_* in tests/test_ddpg.py.)
#
# With static weights, PPO on N components must be scalar PPO on the composed reward
# r = sum_i lambda_i r_i with the critic V = sum_i lambda_i V_i: GAE is linear in (r, V), so
# sum_i lambda_i A_i is the composed advantage, and with the default normalisation (of Rhat
# itself) the actor sees the same numbers. Both sides are the same arithmetic in a different
# order, so they agree to rounding (1e-12 relative).
# =============================================================================================

import tests.toy_envs  # noqa: E402,F401  (registers ToyVec-v0)
from dylam_np.core.buffers import gae  # noqa: E402
from dylam_np.core.ppo import PPO, PPOConfig  # noqa: E402
from dylam_np.weighting import StaticWeights  # noqa: E402
from envs.vector import make_vector_env  # noqa: E402


def _ppo(n_components, lam, adv_norm, seed=0):
    import gymnasium as gym
    env_id = "ToyVec-v0" if n_components == 2 else "ToyOne-v0"
    cfg = PPOConfig(num_envs=3, num_steps=32, adv_norm=adv_norm, hidden=(16, 16), dtype="float64")
    envs = make_vector_env(lambda: gym.make(env_id), 3, n_components)
    return PPO(envs, StaticWeights(lam), cfg, seed=seed, total_steps=10_000)


def _composed_twin(agent, lam):
    """A scalar PPO whose actor is ``agent``'s and whose one-head critic is
    ``sum_i lambda_i V_i``: the last layer's weights and bias combined by lambda."""
    twin = _ppo(1, [1.0], agent.config.adv_norm)
    twin.actor.load_state_dict(agent.actor.state_dict())
    state = agent.critic.state_dict()
    last = len(agent.critic.linears) - 1
    state[f"{last}.W"] = state[f"{last}.W"] @ lam[:, None]
    state[f"{last}.b"] = np.array([state[f"{last}.b"] @ lam])
    twin.critic.load_state_dict(state)
    return twin


def _rollout_data(agent, lam):
    agent.collect()
    buf, cfg = agent.buffer, agent.config
    adv, ret = gae(buf.rewards, buf.values, buf.terminated, buf.truncated, buf.valid,
                   cfg.gamma, cfg.gae_lambda)
    return buf, adv, ret


@pytest.mark.parametrize("seed", [0, 1])
def test_theorem_4_1_ppo_weighted_gae_equals_composed_gae(seed):
    lam = np.array([0.8, 0.35])
    agent = _ppo(2, lam, "weighted", seed)
    twin = _composed_twin(agent, lam)
    buf, adv, _ = _rollout_data(agent, lam)
    assert (buf.terminated | buf.truncated).any() and not buf.valid.all()
    composed_values = np.stack([twin.critic.forward(o) for o in
                                np.concatenate([buf.obs, agent.next_obs[None]])])
    np.testing.assert_allclose(composed_values[..., 0], buf.values @ lam, rtol=1e-12, atol=1e-13)
    adv_c, _ = gae((buf.rewards @ lam)[..., None], composed_values, buf.terminated,
                   buf.truncated, buf.valid, agent.config.gamma, agent.config.gae_lambda)
    np.testing.assert_allclose(adv @ lam, adv_c[..., 0], rtol=1e-12, atol=1e-12)


def _actor_grads(agent, mb, lam):
    agent.loss_and_grads(mb, lam)
    return [g.copy() for g in agent.actor.grads()]


def _weighted_and_composed_actor_grads(adv_norm):
    """Actor gradients of PPO on N = 2 weighted components and of scalar PPO on the
    composed problem (rewards, values and returns combined by lambda), same rollout."""
    lam = np.array([0.8, 0.35])
    agent = _ppo(2, lam, adv_norm)
    twin = _composed_twin(agent, lam)
    buf, adv, ret = _rollout_data(agent, lam)
    data = buf.flat_valid(adv, ret)
    composed = dict(data, advantages=(data["advantages"] @ lam)[:, None],
                    returns=(data["returns"] @ lam)[:, None],
                    values=(data["values"] @ lam)[:, None])
    return _actor_grads(agent, data, lam), _actor_grads(twin, composed, np.array([1.0]))


@pytest.mark.parametrize("adv_norm", ["weighted", "none"])
def test_theorem_4_1_ppo_weighted_actor_gradient_equals_composed_actor_gradient(adv_norm):
    g_weighted, g_composed = _weighted_and_composed_actor_grads(adv_norm)
    for a, b in zip(g_weighted, g_composed):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-14)
    assert max(np.abs(a).max() for a in g_weighted) > 1e-4  # a real, non-zero gradient


def test_theorem_4_1_ppo_joint_normalisation_breaks_the_equivalence():
    """Joint normalisation (one mean/std over [B, N], another reading) is not scalar PPO
    on the composed reward: the reason this project normalises Rhat by default."""
    g_joint, g_composed = _weighted_and_composed_actor_grads("joint")
    diff = max(np.abs(a - b).max() / np.abs(b).max() for a, b in zip(g_joint, g_composed))
    assert diff > 1e-3
