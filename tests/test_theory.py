"""Tests of dylam_np/theory/: value functions and the Policy Gradient theorem of Chapter 2.

Each exact quantity is checked against an independent computation: explicit loops over the
Bellman equation, iteration to a fixed point, a power series, Monte Carlo, finite differences.
"""
import numpy as np
import pytest

from dylam_np import theory as T


def _mdp(seed, **kw):
    return T.random_mdp(np.random.default_rng(seed), **kw)


def _random_policy(rng, mdp):
    return rng.dirichlet(np.ones(mdp.n_actions), size=mdp.n_states)


# ---- value functions, Eqs. (2.1)-(2.3) -----------------------------------------------------


@pytest.mark.parametrize("n_terminal", [0, 2])
def test_V_pi_satisfies_the_bellman_equation_2_3_written_as_loops(n_terminal):
    mdp = _mdp(0, n_states=5, n_actions=3, n_components=2, n_terminal=n_terminal)
    pi = _random_policy(np.random.default_rng(1), mdp)
    V = T.V_pi(mdp, pi)
    for i in range(mdp.n_components):
        for s in range(mdp.n_states):
            # V(s) = sum_a pi(a|s) sum_s' p(s'|s, a) [r + gamma V(s')]
            rhs = sum(pi[s, a] * mdp.P[s, a, s2] * (mdp.R[i, s, a, s2] + mdp.gamma * V[i, s2])
                      for a in range(mdp.n_actions) for s2 in range(mdp.n_states))
            assert V[i, s] == pytest.approx(rhs, abs=1e-12)


def test_V_pi_matches_iterative_policy_evaluation():
    mdp = _mdp(2)
    pi = _random_policy(np.random.default_rng(3), mdp)
    V = np.zeros((mdp.n_components, mdp.n_states))
    for _ in range(600):  # gamma^600 = 0.9^600 ~ 1e-28: the fixed point to round-off
        V = np.einsum("xa,xaz,ixaz->ix", pi, mdp.P, mdp.R + mdp.gamma * V[:, None, None, :])
    np.testing.assert_allclose(T.V_pi(mdp, pi), V, rtol=0, atol=1e-12)


@pytest.mark.parametrize("n_terminal", [0, 1])
def test_V_pi_matches_monte_carlo_discounted_returns(n_terminal):
    mdp = _mdp(4, n_states=5, n_actions=2, n_components=2, n_terminal=n_terminal)
    pi = _random_policy(np.random.default_rng(5), mdp)
    G = T.sample_episode_returns(mdp, pi, np.random.default_rng(6), 20_000,
                                 discount=mdp.gamma, max_steps=400)  # 0.9^400 ~ 5e-19
    standard_error = G.std(axis=0) / np.sqrt(len(G))
    # 4 standard errors: a correct implementation fails this with probability ~1e-4 per seed.
    assert np.all(np.abs(G.mean(axis=0) - T.V_pi(mdp, pi) @ mdp.mu0) < 4 * standard_error)


def test_Q_pi_averages_to_V_pi():
    mdp = _mdp(7)
    pi = _random_policy(np.random.default_rng(8), mdp)
    np.testing.assert_allclose(np.einsum("xa,ixa->ix", pi, T.Q_pi(mdp, pi)), T.V_pi(mdp, pi),
                               rtol=0, atol=1e-12)


def test_expected_episode_return_matches_monte_carlo_and_the_gamma_to_1_limit():
    mdp = _mdp(9, n_states=6, n_actions=2, n_components=2, n_terminal=1)
    pi = _random_policy(np.random.default_rng(10), mdp)
    expected = T.expected_episode_return(mdp, pi)
    G = T.sample_episode_returns(mdp, pi, np.random.default_rng(11), 20_000)
    assert np.all(np.abs(G.mean(axis=0) - expected) < 4 * G.std(axis=0) / np.sqrt(len(G)))
    # V_gamma -> V_1 as gamma -> 1 on an episodic MDP; the difference is O(1 - gamma).
    nearly_undiscounted = T.FiniteMDP(mdp.P, mdp.R, mdp.mu0, 1 - 1e-9, mdp.terminal)
    np.testing.assert_allclose(T.V_pi(nearly_undiscounted, pi) @ mdp.mu0, expected, atol=1e-6)


# ---- optimal values, Eqs. (2.4)-(2.6) --------------------------------------------------------


def test_value_iteration_dominates_every_policy_and_satisfies_eq_2_6():
    mdp = _mdp(12, n_states=6, n_actions=3, n_components=3)
    rng = np.random.default_rng(13)
    lam = rng.uniform(0, 2, size=3)
    V_star, Q_star = T.value_iteration(mdp, lam)
    composed = T.compose_rewards(mdp, lam)
    for _ in range(50):  # Eq. (2.4): V* >= V_pi for every policy
        assert np.all(V_star >= T.V_pi(composed, _random_policy(rng, mdp))[0] - 1e-10)
    r = np.einsum("i,xaz,ixaz->xa", lam, mdp.P, mdp.R)
    np.testing.assert_allclose(Q_star, r + mdp.gamma * mdp.P @ V_star, atol=1e-10)  # Eq. (2.6)
    np.testing.assert_allclose(V_star, Q_star.max(axis=1), atol=1e-10)
    greedy = np.eye(mdp.n_actions)[Q_star.argmax(axis=1)]  # V* is attained by a greedy policy
    np.testing.assert_allclose(T.V_pi(composed, greedy)[0], V_star, atol=1e-9)


# ---- p_pi and the Policy Gradient theorem, Eq. (2.8) ----------------------------------------


def test_discounted_state_distribution_is_the_power_series():
    mdp = _mdp(14)
    pi = _random_policy(np.random.default_rng(15), mdp)
    P_pi = np.einsum("xa,xaz->xz", pi, mdp.P)
    p, d = np.zeros(mdp.n_states), mdp.mu0.copy()
    for t in range(400):  # sum_t gamma^t mu0^T P_pi^t, truncated where 0.9^t < 1e-18
        p += mdp.gamma**t * d
        d = d @ P_pi
    p_pi = T.discounted_state_distribution(mdp, pi)
    np.testing.assert_allclose(p_pi, p, rtol=0, atol=1e-12)
    assert p_pi.sum() == pytest.approx(1 / (1 - mdp.gamma), rel=1e-12)  # unnormalised


@pytest.mark.parametrize("seed", range(3))
def test_both_integral_forms_of_eq_2_8_agree_and_match_finite_differences(seed):
    mdp = _mdp(seed, n_states=5, n_actions=3, n_components=2, n_terminal=seed % 2)
    theta = np.random.default_rng(100 + seed).normal(size=(mdp.n_states, mdp.n_actions))
    g_integral = T.policy_gradient(mdp, theta, form="integral")
    g_score = T.policy_gradient(mdp, theta, form="score")
    np.testing.assert_allclose(g_integral, g_score, rtol=0, atol=1e-13)
    h, numeric = 1e-5, np.zeros_like(g_integral)
    for s in range(mdp.n_states):
        for a in range(mdp.n_actions):
            e = np.zeros_like(theta)
            e[s, a] = h
            numeric[:, s, a] = (T.J(mdp, theta + e) - T.J(mdp, theta - e)) / (2 * h)
    # Centred differences: truncation O(h^2) ~ 1e-10, round-off ~ 1e-16 / h ~ 1e-11.
    assert np.linalg.norm(g_integral - numeric) / np.linalg.norm(g_integral) < 1e-8


def test_softmax_policy_is_a_distribution_even_for_huge_logits():
    pi = T.softmax_policy([[1000.0, 0.0], [-1000.0, -1000.0]])
    np.testing.assert_allclose(pi, [[1.0, 0.0], [0.5, 0.5]])


# ---- constructors ----------------------------------------------------------------------------


def test_fig3_mdp_has_four_states_two_actions_and_an_absorbing_terminal_state():
    mdp = T.fig3_mdp()
    assert (mdp.n_states, mdp.n_actions, mdp.n_components) == (4, 2, 2)
    assert mdp.state_names[3] == "S_F" and mdp.terminal.tolist() == [False, False, False, True]
    np.testing.assert_array_equal(mdp.P[3], [[0, 0, 0, 1], [0, 0, 0, 1]])
    # Every ending pays exactly one of the two components: the returns sum to 1.
    pi = np.full((4, 2), 0.5)
    assert T.expected_episode_return(mdp, pi).sum() == pytest.approx(1.0, abs=1e-12)


def test_grid_world_fig5_rewards_are_potential_differences_with_returns_in_0_1():
    mdp = T.grid_world_fig5()
    cells, start, goal = T.grid_cells()
    phi = T.grid_potentials()
    assert mdp.n_actions == 4 and mdp.n_states == len(cells) == 21
    assert phi.min() == -1 and np.all(phi[goal] == 0) and np.all(phi[start] == -1)
    np.testing.assert_array_equal(T.grid_return_ranges(), [[0, 1], [0, 1]])
    # A shortest path (right x4, up x4) earns return (1, 1), the top of both ranges.
    s, episode_return = start, np.zeros(2)
    for a in [1] * 4 + [0] * 4:
        s_next = int(np.argmax(mdp.P[s, a]))
        assert mdp.P[s, a, s_next] == 1.0  # deterministic (slip = 0)
        episode_return += mdp.R[:, s, a, s_next]
        s = s_next
    assert s == goal
    np.testing.assert_allclose(episode_return, [1.0, 1.0], atol=1e-12)


# ---- validation: errors name the bad value ---------------------------------------------------


def _parts():
    mdp = T.fig3_mdp()
    return dict(P=mdp.P.copy(), R=mdp.R.copy(), mu0=mdp.mu0.copy(), gamma=0.9,
                terminal=mdp.terminal.copy())


@pytest.mark.parametrize("change, message", [
    (lambda d: d["P"].__setitem__((1, 0, 0), 0.5), r"P\[1, 0, :\] sums to 1\.1"),
    (lambda d: d["P"].__setitem__((0, 1, 1), -0.2), r"P\[0, 1, 1\] = -0\.2"),
    (lambda d: d.__setitem__("R", d["R"][:, :3]), r"R must have shape \(N, 4, 2, 4\), got \(2, 3, 2, 4\)"),
    (lambda d: d["R"].__setitem__((1, 2, 0, 3), np.nan), r"R\[1, 2, 0, 3\] = nan"),
    (lambda d: d.__setitem__("mu0", np.array([0.5, 0.6, 0, 0])), r"mu0 must be a probability vector.*sum 1\.1"),
    (lambda d: d.__setitem__("gamma", 1.0), r"gamma=1\.0"),
    (lambda d: d.__setitem__("gamma", -0.1), r"gamma=-0\.1"),
    (lambda d: d["terminal"].__setitem__(0, True), r"terminal state 0 is not absorbing"),
    (lambda d: d["R"].__setitem__((0, 3, 1, 3), 1.0), r"terminal state 3 has non-zero reward"),
])
def test_finite_mdp_validation_names_the_bad_value(change, message):
    parts = _parts()
    change(parts)
    with pytest.raises(ValueError, match=message):
        T.FiniteMDP(**parts)


def test_other_validation_errors_name_the_bad_value():
    mdp = T.fig3_mdp()
    with pytest.raises(ValueError, match=r"pi\[2, :\] = \[0\.3 0\.3\]"):
        T.V_pi(mdp, [[0.5, 0.5], [0.5, 0.5], [0.3, 0.3], [0.5, 0.5]])
    with pytest.raises(ValueError, match=r"lam must be 2 finite numbers"):
        T.weighted_policy_gradient(mdp, np.zeros((4, 2)), [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"form='sum'"):
        T.policy_gradient(mdp, np.zeros((4, 2)), form="sum")
    with pytest.raises(ValueError, match=r"slip=1\.5"):
        T.grid_world_fig5(slip=1.5)
    with pytest.raises(ValueError, match="terminal state"):
        T.sample_episode_returns(_mdp(0), np.full((6, 3), 1 / 3), np.random.default_rng(0), 5)
    stay = np.array([[0.0, 1.0]] * 4)  # a1 shuttles S1 <-> S2 and never finishes
    with pytest.raises(ValueError, match="does not reach a terminal state"):
        T.expected_episode_return(mdp, stay)


# ---- sampled counterparts: Q-learning (Section 2.3), REINFORCE (Eq. 2.8), KL (Eq. 2.13) ------


@pytest.mark.parametrize("target_every", [1, 25])
def test_q_learning_converges_to_the_q_star_of_value_iteration(target_every):
    # Independent computation: value iteration uses the model P, R; Q-learning only samples it.
    # Rewards depend on (s, a) only (the same for every s'), so the sampled targets are noisy
    # through the transitions alone and 60k steps bring Q within a few per cent of Q*.
    m = _mdp(20, n_states=5, n_actions=2, n_components=2, n_terminal=1)
    R = np.broadcast_to(m.R[..., :1], m.R.shape).copy()
    R[:, m.terminal] = 0.0
    mdp = T.FiniteMDP(m.P, R, m.mu0, m.gamma, m.terminal)
    lam = np.array([1.0, -0.5])
    _, Q_star = T.value_iteration(mdp, lam)
    Q, history = T.q_learning(mdp, np.random.default_rng(21), 60_000, epsilon=0.5, lam=lam,
                              target_every=target_every, record_every=10_000)
    live = ~mdp.terminal
    assert history.shape == (6, mdp.n_states, mdp.n_actions)
    np.testing.assert_array_equal(history[-1], Q)
    assert np.all(Q[~live] == 0)  # terminal states are never updated
    errors = np.abs(history - Q_star)[:, live].max(axis=(1, 2))
    assert errors[-1] < 0.05 * np.abs(Q_star).max(), errors
    assert errors[-1] < errors[0]
    greedy = np.eye(mdp.n_actions)[Q.argmax(axis=1)]  # the learned greedy policy is optimal
    np.testing.assert_allclose(T.V_pi(T.compose_rewards(mdp, lam), greedy)[0][live],
                               Q_star.max(axis=1)[live], atol=1e-9)


def test_sample_policy_gradient_averages_to_the_exact_gradient_of_eq_2_8():
    mdp = _mdp(22, n_states=4, n_actions=3, n_components=2, n_terminal=1)
    theta = np.random.default_rng(23).normal(size=(mdp.n_states, mdp.n_actions))
    g = T.sample_policy_gradient(mdp, theta, np.random.default_rng(24), 40_000, max_steps=400)
    assert g.shape == (40_000, 2, mdp.n_states, mdp.n_actions)
    exact = T.policy_gradient(mdp, theta)  # from a linear solve, no sampling
    standard_error = g.std(axis=0) / np.sqrt(len(g))
    # 4.5 standard errors on each of 16 non-trivial entries: a correct estimator fails ~1e-4.
    assert np.all(np.abs(g.mean(axis=0) - exact) <= 4.5 * standard_error + 1e-12)
    # Each estimate sums to zero over the actions of a state: sum_b grad log pi(a|s)_b = 0.
    np.testing.assert_allclose(g.sum(axis=-1), 0, atol=1e-9)


def test_sample_policy_gradient_of_one_episode_is_the_reinforce_sum_written_backwards():
    # A deterministic chain s0 -> s1 -> s2 (terminal) with one action: no randomness, so the
    # estimate is a fixed number; with two actions of equal effect it is sum_t gamma^t e_t G_t.
    P = np.zeros((3, 2, 3))
    P[0, :, 1] = P[1, :, 2] = P[2, :, 2] = 1.0
    R = np.zeros((1, 3, 2, 3))
    R[0, 0, :, 1], R[0, 1, :, 2] = 2.0, 3.0
    mdp = T.FiniteMDP(P, R, np.eye(3)[0], 0.5, np.array([False, False, True]))
    theta = np.array([[0.3, -0.2], [1.0, 0.0], [0.0, 0.0]])
    pi = T.softmax_policy(theta)
    rng = np.random.default_rng(25)
    g = T.sample_policy_gradient(mdp, theta, rng, 200)[:, 0]
    # Rebuild each episode's actions from its own estimate: row s of g is c_s (e_a - pi(s)).
    G = [2.0 + 0.5 * 3.0, 3.0]  # G_0 = r_1 + gamma r_2, G_1 = r_2
    for est in g:
        expected = np.zeros((3, 2))
        for t, s in enumerate((0, 1)):
            a = 0 if est[s, 0] > 0 else 1  # the sign of the a0 entry tells which action
            expected[s] = 0.5**t * G[t] * (np.eye(2)[a] - pi[s])
        np.testing.assert_allclose(est, expected, rtol=1e-12, atol=1e-12)


def test_kl_divergence_matches_explicit_sums_and_the_ppo_estimator_identity():
    import math
    rng = np.random.default_rng(26)
    p, q = rng.dirichlet(np.ones(4), size=5), rng.dirichlet(np.ones(4), size=5)
    loops = [sum(pa * math.log(pa / qa) for pa, qa in zip(pr, qr)) for pr, qr in zip(p, q)]
    np.testing.assert_allclose(T.kl_divergence(p, q), loops, rtol=1e-12)
    # E_{a~p}[(r - 1) - log r] with r = q/p (PPO's approx_kl) is exactly KL[p || q].
    r = q / p
    np.testing.assert_allclose((p * ((r - 1) - np.log(r))).sum(axis=1), loops, rtol=1e-10)
    assert np.all(T.kl_divergence(p, p) == 0)
    assert T.kl_divergence([0.5, 0.5, 0.0], [0.25, 0.25, 0.5]) == pytest.approx(math.log(2))
    assert T.kl_divergence([0.5, 0.5], [1.0, 0.0]) == np.inf
    with pytest.raises(ValueError, match="same shape"):
        T.kl_divergence(p, q[:, :3])


# ---- DyLam in the loop: skills_mdp and weighted_policy_ascent --------------------------------


def test_skills_mdp_success_is_the_product_of_right_choices_along_each_chain():
    lengths, gamma = (1, 2, 4), 0.9
    mdp = T.skills_mdp(lengths, n_actions=3, gamma=gamma)
    assert mdp.n_components == 3 and mdp.n_states == 1 + 3 + 7 + 1
    theta = np.random.default_rng(30).normal(size=(mdp.n_states, mdp.n_actions))
    pi = T.softmax_policy(theta)
    on = {name: s for s, name in enumerate(mdp.state_names) if not name.endswith("off")}
    success = [np.prod([pi[on[f"skill{i}[{j}]"], 0] for j in range(L)])
               for i, L in enumerate(lengths)]  # right at every decision of the chain
    np.testing.assert_allclose(T.expected_episode_return(mdp, pi), success, rtol=1e-12)
    t = np.cumsum(lengths) - 1  # the one step at which skill i can pay
    np.testing.assert_allclose(T.J(mdp, theta), gamma**t * np.array(success), rtol=1e-12)
    G = T.sample_episode_returns(mdp, pi, np.random.default_rng(31), 20_000)
    assert set(np.unique(G)) <= {0.0, 1.0}  # each component's return is 0 or 1
    assert np.all(np.abs(G.mean(axis=0) - success) < 4 * G.std(axis=0) / np.sqrt(len(G)) + 1e-12)


def test_weighted_policy_ascent_with_static_weights_is_ascent_on_the_composed_reward():
    from dylam_np.weighting import StaticWeights
    mdp = T.skills_mdp((1, 3))
    lam = np.array([0.3, 0.7])
    hist = T.weighted_policy_ascent(mdp, StaticWeights(lam), 25, 2.0, 4, seed=0)
    composed = T.compose_rewards(mdp, lam)  # one reward 0.3 r_1 + 0.7 r_2: Eq. 2.8 alone
    theta = np.zeros((mdp.n_states, mdp.n_actions))
    for k in range(25):
        np.testing.assert_allclose(hist.theta[k], theta, rtol=0, atol=1e-12)
        theta = theta + 2.0 * T.policy_gradient(composed, theta)[0]
    np.testing.assert_allclose(hist.theta[-1], theta, rtol=0, atol=1e-12)
    assert np.all(hist.lam == lam) and hist.sampled_returns.shape == (25, 4, 2)


def test_weighted_policy_ascent_moves_lambda_with_dylam_on_the_sampled_returns():
    from dylam_np.core.gradcheck import numerical_grad, rel_error
    from dylam_np.weighting import DyLam
    mdp = T.skills_mdp((1, 4))
    hist = T.weighted_policy_ascent(mdp, DyLam([0, 0], [1, 1], queue_len=6, tau=0.5), 30, 3.0,
                                    3, seed=1)
    # A fresh DyLam fed the recorded episodes, in the same order, gives the same weights.
    fresh, lams = DyLam([0, 0], [1, 1], queue_len=6, tau=0.5), []
    for episodes in hist.sampled_returns:
        for g in episodes:
            fresh.add_episode(g)
        lams.append(fresh.update())
    np.testing.assert_array_equal(hist.lam, lams)
    assert np.allclose(hist.lam[0], 0.5) and not np.allclose(hist.lam[-1], 0.5)
    # Each step is step_size times the finite-difference gradient of sum_i lam_k,i J_i.
    for k in (0, 10, 29):
        theta, lam = hist.theta[k].copy(), hist.lam[k]
        numeric = numerical_grad(lambda: T.J(mdp, theta, lam), theta)
        assert rel_error((hist.theta[k + 1] - hist.theta[k]) / 3.0, numeric) < 1e-7
    for k in (0, 30):  # the recorded J_i and E[G_i] are the exact ones at theta_k
        np.testing.assert_allclose(hist.J[k], T.J(mdp, hist.theta[k]), rtol=1e-12)
        np.testing.assert_allclose(hist.expected_returns[k],
                                   T.expected_episode_return(mdp, T.softmax_policy(hist.theta[k])),
                                   rtol=1e-12)


# ---- potential-based shaping and greedy paths (Section 2.7, Chapter 3) ---------------------


@pytest.mark.parametrize("gamma, slip", [(0.95, 0.0), (0.5, 0.2)])
def test_potential_shaping_keeps_the_optimal_actions_ng_et_al(gamma, slip):
    """Ng et al.'s theorem, checked on the grid world: Q* of R + F is Q* of R minus Phi(s)."""
    mdp = T.grid_world_fig5(gamma=gamma, slip=slip)
    _, _, goal = T.grid_cells()
    potential = np.random.default_rng(0).normal(size=mdp.n_states)
    potential[goal] = 0.0
    F = T.potential_shaping(mdp, potential)
    for s, a, s2 in [(0, 1, 3), (5, 0, 5), (goal, 2, 0)]:  # against the formula, entry by entry
        assert F[s, a, s2] == (0.0 if s == goal else gamma * potential[s2] - potential[s])
    shaped = T.FiniteMDP(mdp.P, np.stack([*mdp.R, F]), mdp.mu0, gamma, mdp.terminal)
    _, Q = T.value_iteration(mdp)
    _, Q_shaped = T.value_iteration(shaped)
    np.testing.assert_allclose(Q_shaped, Q - potential[:, None], atol=1e-9)
    live = ~mdp.terminal
    assert np.array_equal(T.optimal_actions(Q_shaped)[live], T.optimal_actions(Q)[live])


def test_potential_shaping_refuses_a_potential_of_the_wrong_length():
    with pytest.raises(ValueError, match=r"potential must have shape \(21,\), got \(20,\)"):
        T.potential_shaping(T.grid_world_fig5(), np.zeros(20))


def test_optimal_actions_keeps_ties():
    Q = np.array([[1.0, 1.0, 0.5], [0.0, 2.0, 2.0 - 1e-12]])
    assert T.optimal_actions(Q).tolist() == [[True, True, False], [False, True, True]]


def test_greedy_path_walks_the_shortest_path_and_stops_at_the_goal_or_max_len():
    mdp = T.grid_world_fig5()
    cells, start, goal = T.grid_cells()
    _, Q = T.value_iteration(mdp)
    path = T.greedy_path(mdp, Q)
    assert path[0] == start and path[-1] == goal and len(path) == 9  # 8 moves, as in ch3
    for s1, s2 in zip(path, path[1:]):  # each move is one cell up or right
        (x1, y1), (x2, y2) = cells[s1], cells[s2]
        assert (x2 - x1, y2 - y1) in [(0, 1), (1, 0)]
    # Q = 0: every tie goes to "up"; at the top the agent bumps into the border, which counts
    stuck = T.greedy_path(mdp, np.zeros_like(Q), max_len=6)
    assert [cells[s] for s in stuck] == [(0, y) for y in range(5)] + [(0, 4)] * 2
    assert T.greedy_path(mdp, Q, start=goal) == [goal] and T.greedy_path(mdp, Q, max_len=0) == [start]
