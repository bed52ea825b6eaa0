"""Exact tabular tools for Chapters 2 and 4: finite MDPs, value functions, policy gradients.

``mdp.py`` (finite MDPs, value functions, shaping), ``gradients.py`` (the Policy Gradient
theorem), ``sampling.py`` (episodes and their returns, Q-learning), ``examples.py`` (the MDPs of
Figs. 3 and 5, the three skills, random ones) and ``dylam_loop.py`` (Theorem 4.2.1's study,
DyLam in the loop); every public name is importable from ``dylam_np.theory``.

Read this package next to Chapter 4. Everything here is *exact*: value functions come from a
linear solve, policy gradients from the Policy Gradient theorem summed over every state and
action, so the theorem checks in ``tests/`` compare numbers that are equal up to round-off,
not up to sampling noise. The exceptions sample on purpose: the Theorem 4.2 study, because
Theorem 4.2 is a statement about sampled returns, and the last section's sampled counterparts
of Chapter 2's exact quantities (tabular Q-learning, the score-function estimate of Eq. 2.8),
whose point is to converge to them.

Shapes (S states, A actions, N reward components)::

    P[s, a, s']        transition probabilities                     (S, A, S)
    R[i, s, a, s']     reward of component i for the transition     (N, S, A, S)
    mu0[s]             start distribution                           (S,)
    pi[s, a]           tabular policy pi(a|s)                       (S, A)
    theta[s, a]        softmax policy parameters                    (S, A)
    V[i, s], Q[i, s, a] per-component value functions               (N, S), (N, S, A)
    lam[i]             reward weights lambda                        (N,)

Two assumptions appear throughout; every docstring says which one it needs:

* **gamma < 1** (discounted): the Bellman linear system ``(I - gamma P_pi) V = r_pi`` is
  always solvable, with or without terminal states.
* **episodic with a terminal state** (gamma = 1): undiscounted returns are finite only if the
  policy reaches a terminal state with probability 1 (a "proper" policy). Terminal states are
  absorbing with zero reward, as ``S_F`` in Fig. 3.
"""
from .dylam_loop import (AscentHistory, GapStudy, dylam_gap_study,  # noqa: F401
                         smoothed_return_noise, weighted_policy_ascent)
from .examples import (GRID_ACTIONS, GRID_WORLD_FIG5, fig3_mdp, grid_cells,  # noqa: F401
                       grid_potentials, grid_return_ranges, grid_world_fig5, random_mdp,
                       skills_mdp)
from .gradients import (J, kl_divergence, policy_gradient, policy_gradient_from_q,  # noqa: F401
                        sample_policy_gradient, softmax_policy, weighted_policy_gradient)
from .mdp import (FiniteMDP, Q_pi, V_pi, check_lam, check_policy, compose_rewards,  # noqa: F401
                  discounted_state_distribution, greedy_path, optimal_actions, policy_matrices,
                  potential_shaping, value_iteration)
from .sampling import (expected_episode_return, inverse_cdf, q_learning,  # noqa: F401
                       sample_episode_returns)
