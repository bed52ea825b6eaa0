"""Tests of dylam_np/course/exercises/ (the chapters' modules and checking.py), the checkers of the notebooks' build-it-yourself exercises.

Each checker must pass the library's reference and the written-out solution of
dylam_np/course/solutions/, and fail the bugs a student plausibly writes (a transposed
weight gradient, GAE without the done mask, the clip on the wrong side, Eq. 4.7 with
``- eps``, Eq. 4.5 with ``1 - tau``, ...) with one line that names the case and what is wrong;
and, for the classic slips (the literal Eq. 4.5, the printed - eps, a sign flip, the clip mask,
ddof, the missing copy, the missing clip), which slip it is and where it is explained.
"""
import ast
import inspect
import re

import numpy as np
import pytest

from dylam_np.course import solutions as sol, exercises as ex
from dylam_np.course.exercises import ExerciseError
from dylam_np.course.exercises.checking import NORMALISED_BEFORE_WEIGHTING, SURROGATE_MIN_MAX

NAMES = list(ex.CHECKS)


def failure(check, fn):
    """The one-line message ``check`` raises on ``fn``."""
    with np.errstate(all="ignore"), pytest.raises(ExerciseError) as info:
        ex.CHECKS[check](fn)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{check} failed on case ")
    return message


def test_every_exercise_has_a_checker_a_reference_and_a_solution():
    assert len(NAMES) >= 8
    assert set(ex.REFERENCES) == set(sol.SOLUTIONS) == set(NAMES)
    assert issubclass(ExerciseError, AssertionError)


@pytest.mark.parametrize("name", NAMES)
def test_the_reference_passes(name):
    message = ex.CHECKS[name](ex.REFERENCES[name])
    assert message.startswith(f"{name}: passed on ") and message.endswith(" random cases")


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("name", NAMES)
def test_the_written_out_solution_passes(name, seed):
    assert ex.CHECKS[name](sol.SOLUTIONS[name], seed=seed).startswith(f"{name}: passed on ")


def off_by_1e3(reference):
    """``reference`` with 0.001 added to every output (to ``update()``'s, for DyLam)."""
    def shifted(*args):
        out = reference(*args)
        if hasattr(out, "update"):
            update = out.update
            out.update = lambda: update() + 1e-3
            return out
        return tuple(o + 1e-3 for o in out) if isinstance(out, tuple) else out + 1e-3
    return shifted


@pytest.mark.parametrize("name", [n for n in NAMES if n not in (
    "check_dylam_ppo_iteration", "check_ppo_learn", "check_lr_annealing")])
def test_each_checker_compares_with_its_reference(name, monkeypatch):
    """(The capstone's iteration, epochs and schedule produce episodes, arrays, a dict of means
    and a learning rate set on the agent, compared bit for bit, not outputs shifted by 0.001:
    ``tests/test_capstone.py`` plants its own reference bugs.)"""
    monkeypatch.setitem(ex.REFERENCES, name, off_by_1e3(ex.REFERENCES[name]))
    assert "abs error 0.001" in failure(name, sol.SOLUTIONS[name])


def test_the_solutions_are_written_out_not_calls_to_the_library():
    """Each chapter's solutions import numpy and nothing of the library (one solution may build
    on another chapter's, ``from .ch4 import MyDyLam``)."""
    for chapter in (sol.ch1, sol.ch2, sol.ch3, sol.ch4, sol.ch5, sol.ch6, sol.ch7):
        tree = ast.parse(inspect.getsource(chapter))
        imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
                    for alias in node.names}
        assert imported == {"numpy"}, chapter.__name__
        assert all(node.level == 1 and node.module.startswith("ch") for node in ast.walk(tree)
                   if isinstance(node, ast.ImportFrom)), chapter.__name__
    assert "def gae(" in sol.source("check_gae")
    assert "class MyDyLam" in sol.source("check_dylam_update")


# ---- planted bugs ---------------------------------------------------------------------------

def linear_dw_transposed(x, W, g):
    return g @ W.T, g.T @ x, g.sum(axis=0)


def linear_db_mean(x, W, g):
    return g @ W.T, x.T @ g, g.mean(axis=0)


def linear_dx_without_transpose(x, W, g):
    return g @ W, x.T @ g, g.sum(axis=0)


def linear_two_outputs(x, W, g):
    return g @ W.T, x.T @ g


def tanh_at_x(x, g):
    return g * (1.0 - x ** 2)


def tanh_in_place(x, g):
    y = np.tanh(x, out=x)
    return g * (1.0 - y ** 2)


def categorical_sign(logits, actions):
    log_p, grad = sol.ch2.categorical_log_prob_grad(logits, actions)
    return log_p, -grad


def categorical_naive_softmax(logits, actions):
    p = np.exp(logits) / np.exp(logits).sum(axis=1, keepdims=True)
    rows = np.arange(len(actions))
    grad = -p
    grad[rows, actions] += 1.0
    return np.log(p[rows, actions]), grad


def gae_without_done_mask(rewards, values, terminated, truncated, gamma, lam):
    return _gae_recursion(rewards, values, terminated, truncated, gamma, lam, done_mask=False)


def _gae_recursion(rewards, values, terminated, truncated, gamma, lam, done_mask=True,
                   bootstrap_truncated=True):
    advantages, last = np.zeros_like(rewards), np.zeros_like(rewards[0])
    stop = terminated if bootstrap_truncated else terminated | truncated
    for t in reversed(range(len(rewards))):
        delta = rewards[t] + gamma * values[t + 1] * (1.0 - stop[t][:, None]) - values[t]
        goes_on = 1.0 - (terminated[t] | truncated[t])[:, None] if done_mask else 1.0
        last = advantages[t] = delta + gamma * lam * goes_on * last
    return advantages


def gae_through_a_terminal(rewards, values, terminated, truncated, gamma, lam):
    never = np.zeros_like(terminated)
    return _gae_recursion(rewards, values, never, terminated | truncated, gamma, lam)


def gae_only_terminated_stops(rewards, values, terminated, truncated, gamma, lam):
    advantages, last = np.zeros_like(rewards), np.zeros_like(rewards[0])
    for t in reversed(range(len(rewards))):
        delta = rewards[t] + gamma * values[t + 1] * (1.0 - terminated[t][:, None]) - values[t]
        last = advantages[t] = delta + gamma * lam * (1.0 - terminated[t][:, None]) * last
    return advantages


def gae_without_lambda(rewards, values, terminated, truncated, gamma, lam):
    return _gae_recursion(rewards, values, terminated, truncated, gamma, 1.0)


def gae_truncation_not_bootstrapped(rewards, values, terminated, truncated, gamma, lam):
    return _gae_recursion(rewards, values, terminated, truncated, gamma, lam,
                          bootstrap_truncated=False)


def gae_reuses_rewards(rewards, values, terminated, truncated, gamma, lam):
    """Right values, but the deltas are computed in the rewards' own memory."""
    delta = rewards  # not a copy
    delta += gamma * values[1:] * (1.0 - terminated[..., None]) - values[:-1]
    goes_on = 1.0 - (terminated | truncated)[..., None]
    for t in reversed(range(len(delta) - 1)):
        delta[t] += gamma * lam * goes_on[t] * delta[t + 1]
    return delta


def gae_merges_the_done_flags_in_place(rewards, values, terminated, truncated, gamma, lam):
    done = truncated
    done |= terminated  # truncated now says "ended", whichever way
    return sol.ch2.gae(rewards, values, terminated, done & ~terminated, gamma, lam)


def surrogate_wrong_side(new, old, rhat, c):
    ratio = np.exp(new - old)
    a, b = -rhat * ratio, -rhat * np.clip(ratio, 1 - c, 1 + c)
    return np.minimum(a, b).mean(), np.where(a <= b, a, 0.0) / len(rhat)


def surrogate_grad_never_zero(new, old, rhat, c):
    loss, _ = sol.ch2.clipped_surrogate(new, old, rhat, c)
    return loss, -rhat * np.exp(new - old) / len(rhat)


def surrogate_grad_not_averaged(new, old, rhat, c):
    loss, grad = sol.ch2.clipped_surrogate(new, old, rhat, c)
    return loss, grad * len(rhat)


def smooth_one_minus_tau(r_bar_prev, r_t, tau):
    return r_t + (1.0 - tau) * (r_bar_prev - r_t)


def smooth_as_list(r_bar_prev, r_t, tau):
    return list(r_t + tau * (r_bar_prev - r_t))


def inverse_score_unclipped(r_bar, r_min, r_max):
    return (r_max - r_bar) / (r_max - r_min)


def score_not_inverse(r_bar, r_min, r_max):
    return np.clip((r_bar - r_min) / (r_max - r_min), 0.0, 1.0)


def weights_minus_eps(zeta, eps):
    g = np.exp(zeta) - 1.0
    return g / (g.sum() - eps)


def weights_softmax(zeta, eps):
    return np.exp(zeta) / np.exp(zeta).sum()


def weights_fixed_eps(zeta, eps):
    return sol.ch4.dynamic_weights(zeta, 1e-4)


def rhat_normalised_before_weighting(advantages, lam):
    return (advantages - advantages.mean()) / (advantages.std() + 1e-8) @ lam


def rhat_without_1e8(advantages, lam):
    rhat = advantages @ lam
    return (rhat - rhat.mean()) / rhat.std()


def _q(P, R, gamma, pi, gamma_in_q=True, transpose=False):
    return _q_from_r(P, (P[None] * R).sum(axis=3), gamma, pi, gamma_in_q, transpose)


def _q_from_r(P, r, gamma, pi, gamma_in_q=True, transpose=False):
    P_pi = (pi[:, :, None] * P).sum(axis=1)
    A = np.eye(len(P)) - gamma * (P_pi.T if transpose else P_pi)
    V = np.linalg.solve(A, (pi[None] * r).sum(axis=2).T).T
    return r + (gamma if gamma_in_q else 1.0) * np.einsum("sat,it->isa", P, V)


def q_without_gamma(P, R, gamma, pi):
    return _q(P, R, gamma, pi, gamma_in_q=False)


def q_transposed_p_pi(P, R, gamma, pi):
    return _q(P, R, gamma, pi, transpose=True)


def q_squeezed(P, R, gamma, pi):
    return np.squeeze(sol.ch2.q_values(P, R, gamma, pi))


def q_reward_in_place(P, R, gamma, pi):
    R *= P[None]  # right values, but the expected reward is computed in R's own memory
    return _q_from_r(P, R.sum(axis=3), gamma, pi)


class DyLamBarFromZero(sol.ch4.MyDyLam):
    def update(self):
        if self.r_bar is None:
            self.r_bar = np.zeros_like(self.r_min)
        return super().update()


class DyLamOneMinusTau(sol.ch4.MyDyLam):
    def __init__(self, r_min, r_max, queue_len, tau, eps):
        super().__init__(r_min, r_max, queue_len, 1.0 - tau, eps)


class DyLamPartialQueue(sol.ch4.MyDyLam):
    def update(self):
        if self.queue:
            r_t = np.mean(self.queue, axis=0)
            self.r_bar = r_t if self.r_bar is None else r_t + self.tau * (self.r_bar - r_t)
            zeta = sol.ch4.inverse_score(self.r_bar, self.r_min, self.r_max)
            self.weights = sol.ch4.dynamic_weights(zeta, self.eps)
        return self.weights.copy()


class DyLamKeepsTheCallersArray(sol.ch4.MyDyLam):
    def add_episode(self, returns):
        self.queue.append(returns)
        if len(self.queue) > self.queue_len:
            self.queue.pop(0)


class DyLamShiftsReturnsInPlace(sol.ch4.MyDyLam):
    def add_episode(self, returns):
        returns -= self.r_min  # measured from R_min, in the caller's array
        super().add_episode(returns + self.r_min)


class DyLamWithoutUpdate:
    def __init__(self, *args):
        pass

    def add_episode(self, returns):
        pass


BUGS = [  # (checker, bug, substrings its message must hold)
    ("check_linear_backward", linear_dw_transposed,
     ["case 1 of 6 (B=4, n_in=3, n_out=2)", "dW has shape (2, 3), expected (3, 2)"]),
    ("check_linear_backward", linear_db_mean, ["case 1 of 6", "db[0] is wrong", "rel error 0.75"]),
    ("check_linear_backward", linear_dx_without_transpose, ["your code raised ValueError"]),
    ("check_linear_backward", linear_two_outputs,
     ["returned 2 values, expected a tuple (dx, dW, db)"]),
    ("check_tanh_backward", tanh_at_x, ["case 1 of 6 (shape (4, 3))", "grad_in[0, 0] is wrong"]),
    ("check_categorical_log_prob_grad", categorical_sign, ["case 1 of 6", "grad[0, 0] is wrong"]),
    ("check_categorical_log_prob_grad", categorical_naive_softmax,
     ["case 4 of 6 (large logits, ~1000)", "is nan, expected"]),
    ("check_gae", gae_without_done_mask,
     ["case 1 of 7 (T=5, K=3, N=2, episodes end mid-rollout)", "advantages[0, 0, 0] is wrong"]),
    ("check_gae", gae_truncation_not_bootstrapped, ["case 1 of 7", "advantages[0, 1, 0] is wrong"]),
    ("check_clipped_surrogate", surrogate_wrong_side, ["case 1 of 4", "loss is wrong"]),
    ("check_clipped_surrogate", surrogate_grad_never_zero,
     ["case 1 of 4", "grad[2] is wrong: expected 0, got"]),
    ("check_clipped_surrogate", surrogate_grad_not_averaged, ["grad[0] is wrong", "rel error 11"]),
    ("check_smooth_returns", smooth_one_minus_tau, ["case 1 of 5 (N=3, tau=0.995)", "r_bar[0]"]),
    ("check_smooth_returns", smooth_as_list,
     ["r_bar is a list, expected a NumPy array of shape (3,)"]),
    ("check_inverse_score", inverse_score_unclipped,
     ["case 3 of 5 (N=4, some below R_min, some above R_max)", "zeta[0] is wrong: expected 1,",
      "2 of 4 entries differ"]),
    ("check_inverse_score", score_not_inverse, ["case 1 of 5", "zeta[0] is wrong"]),
    ("check_dynamic_weights", weights_minus_eps, ["case 1 of 6 (N=3)", "lam[0] is wrong",
                                                  "rel error 0.000161"]),
    ("check_dynamic_weights", weights_softmax, ["case 1 of 6", "lam[0] is wrong"]),
    ("check_dynamic_weights", weights_fixed_eps, ["case 6 of 6 (N=4, eps=0.1)", "lam[0]"]),
    ("check_weighted_advantage", rhat_normalised_before_weighting,
     ["case 1 of 6 (B=8, N=3)", "rhat[0] is wrong"]),
    ("check_weighted_advantage", rhat_without_1e8,  # off by 1e-8 relative: still caught
     ["case 1 of 6 (B=8, N=3)", "rhat[0] is wrong", "rel error 1.1"]),
    ("check_q_decomposition", q_without_gamma, ["case 1 of 5", "Q[0, 0, 0] is wrong"]),
    ("check_q_decomposition", q_transposed_p_pi, ["case 1 of 5", "Q[0, 0, 0] is wrong"]),
    ("check_q_decomposition", q_squeezed,
     ["case 1 of 5", "the composed reward sum_i lam_i r_i: Q has shape (6, 3), "
      "expected (1, 6, 3)"]),
    ("check_dylam_update", DyLamBarFromZero,
     ["case 1 of 5 (N=3, E=10, tau=0.995 as for Lunar Lander), update ", "weights[0] is wrong"]),
    ("check_dylam_update", DyLamOneMinusTau, ["case 1 of 5", "weights[0] is wrong"]),
    ("check_dylam_update", DyLamPartialQueue,
     ["case 1 of 5", "update 2 after ", "weights[0] is wrong: expected 0.3333333333"]),
    ("check_dylam_update", DyLamKeepsTheCallersArray,
     ["case 5 of 5 (N=3, E=4, tau=0.8, the caller reuses its returns array)", "weights["]),
    ("check_dylam_update", DyLamWithoutUpdate, ["your class has no method update()"]),
]


@pytest.mark.parametrize("check, bug, parts", BUGS, ids=[b.__name__ for _, b, _ in BUGS])
def test_a_planted_bug_fails_with_a_message_that_names_it(check, bug, parts):
    message = failure(check, bug)
    for part in parts:
        assert part in message, message


def test_every_checker_catches_at_least_one_planted_bug():
    assert {check for check, _, _ in BUGS} == set(NAMES)


MUTATIONS = [
    ("check_tanh_backward", tanh_in_place, "changed its input x (x[0, 0] was "),
    ("check_gae", gae_reuses_rewards, "changed its input rewards (rewards[0, 0, 0] was "),
    ("check_gae", gae_merges_the_done_flags_in_place,
     "changed its input truncated (truncated[1, 0] was False, is now True)"),
    ("check_q_decomposition", q_reward_in_place, "changed its input R (R[0, 0, 0, 0] was "),
    ("check_dylam_update", DyLamShiftsReturnsInPlace, ", episode 1: your code changed its input "
                                                      "returns (returns[0] was "),
]


@pytest.mark.parametrize("check, bug, part", MUTATIONS, ids=[b.__name__ for _, b, _ in MUTATIONS])
def test_a_function_that_changes_its_input_is_caught(check, bug, part):
    message = failure(check, bug)
    assert part in message and "work on a copy" in message, message
    assert "case 1 of " in message


def test_a_mismatch_reports_expected_got_and_both_errors():
    message = failure("check_smooth_returns", smooth_one_minus_tau)
    assert "expected " in message and ", got " in message
    assert "abs error " in message and "rel error " in message


def test_not_a_function():
    with pytest.raises(ExerciseError, match="check_gae needs your function, got a int"):
        ex.check_gae(3)
    with pytest.raises(ExerciseError, match="needs your class, got a NoneType"):
        ex.check_dylam_update(None)


def test_attempt_says_not_written_wrong_or_passed_in_one_line(capsys):
    from dylam_np.course.exercises import attempt, check_smooth_returns

    def stub(r_bar_prev, r_t, tau):
        raise NotImplementedError

    def wrong(r_bar_prev, r_t, tau):
        return r_t + (1 - tau) * (r_bar_prev - r_t)

    from dylam_np.course.solutions.ch4 import smooth_returns
    assert attempt(check_smooth_returns, stub) is False
    assert attempt(check_smooth_returns, wrong) is False
    assert attempt(check_smooth_returns, smooth_returns) is True
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("check_smooth_returns: not written yet")
    assert lines[1].startswith("check_smooth_returns: check_smooth_returns failed on case 1")
    assert lines[2].startswith("check_smooth_returns: passed on")


# ---- ch1 exercises, ch3 exercises
# Chapter 1: the skills' gradient norms at the uniform policy, the grid of weight vectors;
# Chapter 3: Ng et al.'s shaping term, the greedy path.

def norms_without_discount(lengths, n_actions, gamma):
    return sol.ch1.skill_gradient_norms(lengths, n_actions, 1.0)

def norms_one_state(lengths, n_actions, gamma):  # forgets that L_i states carry the gradient
    return sol.ch1.skill_gradient_norms(lengths, n_actions, gamma) / np.sqrt(lengths)

def norms_are_success_probabilities(lengths, n_actions, gamma):
    return (1.0 / n_actions) ** np.array(lengths, dtype=float)

def norms_reward_one_step_late(lengths, n_actions, gamma):
    lengths = np.array(lengths)
    J = gamma ** np.cumsum(lengths) * (1.0 / n_actions) ** lengths
    return J * np.sqrt(lengths * (n_actions - 1) / n_actions)

def grid_without_zeros(n, N):
    full = sol.ch1.simplex_grid(n, N)
    return full[np.all(full > 0, axis=1)]

def grid_without_corners(n, N):
    full = sol.ch1.simplex_grid(n, N)
    return full[np.all(full < 1, axis=1)] if N > 1 else full

def grid_last_weight_unchecked(n, N):
    free = np.indices((n + 1,) * (N - 1)).reshape(N - 1, -1).T / n
    return np.column_stack([free, 1.0 - free.sum(axis=1)])

def grid_as_list(n, N):
    return [tuple(row) for row in sol.ch1.simplex_grid(n, N)]

def grid_duplicated_corner(n, N):
    full = sol.ch1.simplex_grid(n, N)
    return np.concatenate([full[:-1], full[:1]])

def shaping_without_gamma(mdp, potential):
    F = potential[None, None, :] - potential[:, None, None]
    F = np.broadcast_to(F, mdp.P.shape).copy()
    if mdp.terminal is not None:
        F[mdp.terminal] = 0.0
    return F

def shaping_gamma_on_the_wrong_state(mdp, potential):
    F = potential[None, None, :] - mdp.gamma * potential[:, None, None]
    F = np.broadcast_to(F, mdp.P.shape).copy()
    if mdp.terminal is not None:
        F[mdp.terminal] = 0.0
    return F

def shaping_terminal_not_zeroed(mdp, potential):
    return np.broadcast_to(mdp.gamma * potential[None, None, :] - potential[:, None, None],
                           mdp.P.shape).copy()

def shaping_zeroed_into_the_terminal(mdp, potential):
    F = shaping_terminal_not_zeroed(mdp, potential)
    if mdp.terminal is not None:
        F[:, :, mdp.terminal] = 0.0
    return F

def shaping_without_the_action_axis(mdp, potential):
    return sol.ch3.potential_shaping(mdp, potential)[:, 0]

def shaping_in_place(mdp, potential):
    potential *= mdp.gamma  # gamma Phi, in the caller's array
    F = potential[None, None, :] - potential[:, None, None] / mdp.gamma
    F = np.broadcast_to(F, mdp.P.shape).copy()
    if mdp.terminal is not None:
        F[mdp.terminal] = 0.0
    return F

def path_ignores_terminal(mdp, Q, start, max_len):
    path, s = [start], start
    for _ in range(max_len):
        s = int(np.argmax(mdp.P[s, np.argmax(Q[s])]))
        path.append(s)
    return path

def path_without_start(mdp, Q, start, max_len):
    return sol.ch3.greedy_path(mdp, Q, start, max_len)[1:]

def path_stops_when_a_state_repeats(mdp, Q, start, max_len):
    path = []
    for s in sol.ch3.greedy_path(mdp, Q, start, max_len):
        if s in path:
            break
        path.append(s)
    return path

def path_action_as_state(mdp, Q, start, max_len):
    path, s = [start], start
    while len(path) <= max_len and not (mdp.terminal is not None and mdp.terminal[s]):
        s = int(np.argmax(Q[s]))
        path.append(s)
    return path

def path_one_move_short(mdp, Q, start, max_len):
    return sol.ch3.greedy_path(mdp, Q, start, max(max_len - 1, 0))

def path_greedy_on_the_wrong_axis(mdp, Q, start, max_len):
    path, s = [start], start
    for _ in range(max_len):
        if mdp.terminal is not None and mdp.terminal[s]:
            break
        s = int(np.argmax(mdp.P[s, np.argmax(Q[:, s])]))
        path.append(s)
    return path


CH1_CH3_BUGS = [  # (checker, bug, substrings its message must hold)
    ("check_skill_gradient_norms", norms_without_discount,
     ["case 1 of 7 (lengths (1, 5), 3 actions, gamma=0.99: the chapter's problem)",
      "norms[1] is wrong", "1 of 2 entries differ"]),
    ("check_skill_gradient_norms", norms_one_state, ["case 1 of 7", "norms[1] is wrong"]),
    ("check_skill_gradient_norms", norms_are_success_probabilities,
     ["case 1 of 7", "norms[0] is wrong: expected 0.272165527, got 0.3333333333"]),
    ("check_skill_gradient_norms", norms_reward_one_step_late, ["case 1 of 7", "rel error 0.01"]),
    ("check_simplex_grid", grid_without_zeros,
     ["case 1 of 6 (n=20, N=3: exercise 2's triangle)",
      "your grid has 171 points, expected 231; (0, 0, 1) is missing"]),
    ("check_simplex_grid", grid_without_corners, ["has 228 points, expected 231"]),
    ("check_simplex_grid", grid_last_weight_unchecked,
     ["has 441 points, expected 231; (0.05, 1, -0.05) is not a weight vector of step 1/20"]),
    ("check_simplex_grid", grid_as_list,
     ["weights is a list, expected a NumPy array of shape (231, 3)"]),
    ("check_simplex_grid", grid_duplicated_corner,
     ["(1, 0, 0) is missing and (0, 0, 1) appears 2 times"]),
    ("check_potential_shaping", shaping_without_gamma,
     ["case 1 of 6 (the grid world of Fig. 5, Phi = phi_X)",
      "F[0, 0, 0] is wrong: expected 0.05, got 0"]),
    ("check_potential_shaping", shaping_gamma_on_the_wrong_state,
     ["F[0, 0, 0] is wrong: expected 0.05, got -0.05"]),
    ("check_potential_shaping", shaping_terminal_not_zeroed,  # state 4 is the goal
     ["F[4, 0, 0] is wrong: expected 0, got -0.95"]),
    ("check_potential_shaping", shaping_zeroed_into_the_terminal,
     ["F[0, 0, 4] is wrong: expected 1, got 0"]),
    ("check_potential_shaping", shaping_without_the_action_axis,
     ["F has shape (21, 21), expected (21, 4, 21)"]),
    ("check_greedy_path", path_ignores_terminal,
     ["case 1 of 7 (the grid world, Q* of r_X + r_Y: to the goal in 8 moves)",
      "your path has 13 states, expected 9: it should stop at state 4 after 8 moves "
      "(a terminal state)"]),
    ("check_greedy_path", path_without_start, ["path[0] is wrong: expected 16, got 12"]),
    ("check_greedy_path", path_stops_when_a_state_repeats,
     ["case 2 of 7 (the grid world, a random Q)", "your path stops after 0 moves, at state 16; "
      "expected 12 moves, to state 16 (max_len = 12)"]),
    ("check_greedy_path", path_action_as_state, ["path[1] is wrong: expected 12, got 0"]),
    ("check_greedy_path", path_one_move_short, ["stops after 11 moves", "expected 12 moves"]),
    ("check_greedy_path", path_greedy_on_the_wrong_axis, ["your code raised IndexError"]),
]
BUGS = BUGS + CH1_CH3_BUGS  # a new list: the parametrize above keeps the old one


@pytest.mark.parametrize("check, bug, parts", CH1_CH3_BUGS,
                         ids=[b.__name__ for _, b, _ in CH1_CH3_BUGS])
def test_a_planted_bug_of_ch1_or_ch3_fails_with_a_message_that_names_it(check, bug, parts):
    message = failure(check, bug)
    for part in parts:
        assert part in message, message


# ---- ch4 exercises ---------------------------------------------------------------------------
# DyLam steering the tiny training loop (check_dylam_in_the_loop) and Eqs. 4.10-4.11 on an
# N-head critic (check_critic_loss_and_grad, check_actor_loss_and_grad): planted bugs, each
# named by its message. BUGS is rebound (not changed in place), so the coverage test above
# sees these checkers too while its parametrised neighbour keeps its own list.

def _ddpg_input(obs, action):
    return np.concatenate([obs, action], axis=1)


class DyLamPrintedEps(sol.ch4.MyDyLam):
    """Eq. 4.7 with the thesis's printed - eps."""

    def update(self):
        if len(self.queue) == self.queue_len:
            r_t = np.mean(self.queue, axis=0)
            self.r_bar = r_t if self.r_bar is None else sol.ch4.smooth_returns(self.r_bar, r_t,
                                                                           self.tau)
            g = np.exp(sol.ch4.inverse_score(self.r_bar, self.r_min, self.r_max)) - 1.0
            self.weights = g / (g.sum() - self.eps)
        return self.weights.copy()


class DyLamQueueOneShort(sol.ch4.MyDyLam):
    def add_episode(self, returns):
        if len(self.queue) >= self.queue_len - 1:
            self.queue.pop(0)
        self.queue.append(np.array(returns, dtype=float))


class DyLamQueueOneLong(sol.ch4.MyDyLam):
    """A reward queue of E + 1 episodes: the off-by-one of Eq. 4.5's window."""

    def add_episode(self, returns):
        self.queue.append(np.array(returns, dtype=float))
        if len(self.queue) > self.queue_len + 1:
            self.queue.pop(0)

    def update(self):
        if len(self.queue) == self.queue_len + 1:
            r_t = np.mean(self.queue, axis=0)
            self.r_bar = r_t if self.r_bar is None else sol.ch4.smooth_returns(self.r_bar, r_t,
                                                                           self.tau)
            zeta = sol.ch4.inverse_score(self.r_bar, self.r_min, self.r_max)
            self.weights = sol.ch4.dynamic_weights(zeta, self.eps)
        return self.weights.copy()


class DyLamPopsBeforeAppending(sol.ch4.MyDyLam):
    """The oldest episode dropped before the new one is added: E + 1 episodes once full."""

    def add_episode(self, returns):
        if len(self.queue) > self.queue_len:
            self.queue.pop(0)
        self.queue.append(np.array(returns, dtype=float))

    def update(self):
        if len(self.queue) >= self.queue_len:
            r_t = np.mean(self.queue, axis=0)
            self.r_bar = r_t if self.r_bar is None else sol.ch4.smooth_returns(self.r_bar, r_t,
                                                                           self.tau)
            zeta = sol.ch4.inverse_score(self.r_bar, self.r_min, self.r_max)
            self.weights = sol.ch4.dynamic_weights(zeta, self.eps)
        return self.weights.copy()


class DyLamSoftmax(sol.ch4.MyDyLam):
    """A softmax of zeta where Eq. 4.7 normalises e^zeta - 1."""

    def update(self):
        if len(self.queue) == self.queue_len:
            r_t = np.mean(self.queue, axis=0)
            self.r_bar = r_t if self.r_bar is None else sol.ch4.smooth_returns(self.r_bar, r_t,
                                                                           self.tau)
            zeta = sol.ch4.inverse_score(self.r_bar, self.r_min, self.r_max)
            self.weights = np.exp(zeta) / np.exp(zeta).sum()
        return self.weights.copy()


class DyLamReturnsAList(sol.ch4.MyDyLam):
    def update(self):
        return list(super().update())


def critic_bootstraps_terminal(critic, critic_target, actor_target, batch, gamma):
    return _critic(critic, critic_target, actor_target, batch, gamma, mask=False)


def _critic(critic, critic_target, actor_target, batch, gamma, mask=True, target=None,
            per="BN", zero=True):
    target = critic_target if target is None else target
    nxt = batch["next_obs"]
    q_next = target.forward(_ddpg_input(nxt, actor_target.forward(nxt)))
    d = batch["terminated"][:, None] if mask else 0.0
    y = batch["reward"] + gamma * (1.0 - d) * q_next
    diff = critic.forward(_ddpg_input(batch["obs"], batch["action"])) - y
    if zero:
        critic.zero_grad()
    critic.backward(2.0 * diff / (diff.size if per == "BN" else len(diff)))
    return float(np.mean(diff ** 2) if per == "BN" else np.mean(np.sum(diff ** 2, axis=1)))


def critic_online_target(critic, critic_target, actor_target, batch, gamma):
    return _critic(critic, critic_target, actor_target, batch, gamma, target=critic)


def critic_sums_the_heads(critic, critic_target, actor_target, batch, gamma):
    return _critic(critic, critic_target, actor_target, batch, gamma, per="B")


def critic_grad_over_batch_only(critic, critic_target, actor_target, batch, gamma):
    loss = _critic(critic, critic_target, actor_target, batch, gamma, per="B")
    return loss / batch["reward"].shape[1]      # the loss is right, its gradient N times too big


def critic_forgets_zero_grad(critic, critic_target, actor_target, batch, gamma):
    return _critic(critic, critic_target, actor_target, batch, gamma, zero=False)


def critic_trains_the_target(critic, critic_target, actor_target, batch, gamma):
    loss = sol.ch4.ddpg_critic_loss_and_grad(critic, critic_target, actor_target, batch, gamma)
    critic_target.backward(np.ones((len(batch["obs"]), batch["reward"].shape[1])))
    return loss


def critic_new_gradient_arrays(critic, critic_target, actor_target, batch, gamma):
    for layer in critic.linears:                # in place of critic.zero_grad()
        layer.dW, layer.db = np.zeros_like(layer.dW), np.zeros_like(layer.db)
    return _critic(critic, critic_target, actor_target, batch, gamma, zero=False)


def critic_mask_in_place(critic, critic_target, actor_target, batch, gamma):
    keep = batch["terminated"]                  # not a copy
    keep -= 1.0
    keep *= -1.0                                # 1 - terminated, in the batch's own memory
    batch = dict(batch, terminated=1.0 - keep)
    return sol.ch4.ddpg_critic_loss_and_grad(critic, critic_target, actor_target, batch, gamma)


def _actor(actor, critic, obs, lam, weights=True, per_b=True, sign=-1.0, param_grads=False,
           zero=True):
    action = actor.forward(obs)
    q = critic.forward(_ddpg_input(obs, action))
    w = lam if weights else np.ones_like(lam)
    grad_q = np.tile(sign * w / (len(obs) if per_b else 1.0), (len(obs), 1))
    grad_input = critic.backward(grad_q, param_grads=param_grads)
    if zero:
        actor.zero_grad()
    actor.backward(grad_input[:, obs.shape[1]:])
    return float(-np.mean(q @ w))


def actor_ignores_lam(actor, critic, obs, lam):
    return _actor(actor, critic, obs, lam, weights=False)


def actor_without_one_over_b(actor, critic, obs, lam):
    return _actor(actor, critic, obs, lam, per_b=False)


def actor_gradient_of_plus_q(actor, critic, obs, lam):
    return _actor(actor, critic, obs, lam, sign=1.0)


def actor_trains_the_critic(actor, critic, obs, lam):
    return _actor(actor, critic, obs, lam, param_grads=True)


def actor_forgets_zero_grad(actor, critic, obs, lam):
    return _actor(actor, critic, obs, lam, zero=False)


def actor_takes_the_step(actor, critic, obs, lam):
    loss = sol.ch4.ddpg_actor_loss_and_grad(actor, critic, obs, lam)
    for p, g in zip(actor.params(), actor.grads()):
        p -= 1e-3 * g
    return loss


def capstone_summed_targets(agent, sums):
    """The capstone's solution with every head's value target the sum over components."""
    out = list(sol.SOLUTIONS["check_dylam_ppo_iteration"](agent, sums))
    out[4] = np.repeat(out[4].sum(axis=2, keepdims=True), out[4].shape[2], axis=2)
    return tuple(out)


def capstone_update_without_bias_correction(agent, mb, lam):
    """The capstone's stage 2 with Adam's step undone and retaken without bias correction."""
    p0 = agent.flat_params.copy()
    out = sol.SOLUTIONS["check_ppo_update"](agent, mb, lam)
    opt = agent.optimizer
    agent.flat_params[:] = p0 - opt.lr * opt.m[0] / (np.sqrt(opt.v[0]) + opt.eps)
    return out


def capstone_learn_without_reshuffle(agent, data, lam, update):
    """The capstone's stage 3 with one permutation, drawn once, for all epochs."""
    cfg, m = agent.config, len(data["actions"])
    order = agent.batch_rng.permutation(m)
    outs = []
    for _ in range(cfg.update_epochs):
        for rows in np.array_split(order, cfg.num_minibatches):
            if len(rows) >= 2:
                outs.append(update(agent, {k: v[rows] for k, v in data.items()}, lam))
    names = ("policy_loss", "value_loss", "entropy", "loss", "grad_norm")
    return {n: sum(float(o[i]) for o in outs) / len(outs) for i, n in enumerate(names)}


def capstone_anneal_without_floor(agent):
    """The capstone's stage 3 schedule without its floor at 0."""
    cfg = agent.config
    if cfg.anneal_lr:
        agent.optimizer.lr = cfg.learning_rate * (1.0 - agent.global_step / agent.total_steps)


CH4_BUGS = [  # (checker, bug, substrings its message must hold)
    ("check_dylam_in_the_loop", DyLamOneMinusTau,
     ["case 1 of 3 (the notebook's loop: skills (1, 3, 6), E=10, tau=0.9), iteration 1: "
      "weights[0] is wrong"]),
    ("check_dylam_in_the_loop", DyLamPartialQueue,
     ["case 3 of 3 (skills (1, 2), E=25", "iteration 0: weights[0] is wrong: expected 0.5,"]),
    ("check_dylam_in_the_loop", DyLamPrintedEps, ["case 1 of 3", "iteration 0: weights[0]",
                                                  "rel error 4.7e-05"]),
    ("check_dylam_in_the_loop", DyLamQueueOneShort,
     ["case 1 of 3", "iteration 0: weights[0] is wrong", "got 0.3333333333"]),
    ("check_dylam_in_the_loop", DyLamReturnsAList,
     ["iteration 0: weights is a list, expected a NumPy array of shape (3,)"]),
    ("check_dylam_in_the_loop", DyLamWithoutUpdate, ["your class has no method update()"]),
    ("check_critic_loss_and_grad", critic_bootstraps_terminal,
     ["case 1 of 5 (B=8, N=3, some transitions terminal): loss is wrong"]),
    ("check_critic_loss_and_grad", critic_online_target, ["case 1 of 5", "loss is wrong"]),
    ("check_critic_loss_and_grad", critic_sums_the_heads, ["loss is wrong", "rel error 2)"]),
    ("check_critic_loss_and_grad", critic_grad_over_batch_only,
     ["case 1 of 5", "critic dW1[0, 0] is wrong", "rel error 2)"]),
    ("check_critic_loss_and_grad", critic_forgets_zero_grad, ["critic dW1[0, 0] is wrong"]),
    ("check_critic_loss_and_grad", critic_trains_the_target,
     ["your code changed critic_target dW1", "the target networks get no gradient"]),
    ("check_critic_loss_and_grad", critic_new_gradient_arrays,
     ["replaced the array of critic dW1 with a new one, and an optimiser holds the old one"]),
    ("check_actor_loss_and_grad", actor_ignores_lam,
     ["case 1 of 6 (B=8, N=3): loss is wrong"]),
    ("check_actor_loss_and_grad", actor_without_one_over_b,
     ["actor dW1[0, 0] is wrong", "rel error 7)"]),             # B = 8: 8 times the gradient
    ("check_actor_loss_and_grad", actor_gradient_of_plus_q,
     ["actor dW1[0, 0] is wrong", "rel error 2)"]),             # the sign: climbs -Q
    ("check_actor_loss_and_grad", actor_trains_the_critic,
     ["your code changed critic dW1, the critic's gradient; Eq. 4.11 trains the actor only",
      "param_grads=False"]),
    ("check_actor_loss_and_grad", actor_forgets_zero_grad, ["actor dW1[0, 0] is wrong"]),
    ("check_actor_loss_and_grad", actor_takes_the_step,
     ["your code changed the actor's parameters (W1)"]),
    ("check_dylam_ppo_iteration", capstone_summed_targets,  # more in tests/test_capstone.py
     ["case 1 of 2", "iteration 1: the value targets of component 0 differ at step 0",
      "a single-head (summed) value target"]),
    ("check_ppo_update", capstone_update_without_bias_correction,  # more in tests/test_capstone.py
     ["case 1 of 2", "minibatch 1: the parameters after the step differ", "bias correction"]),
    ("check_ppo_learn", capstone_learn_without_reshuffle,  # more in tests/test_capstone.py
     ["case 1 of 3", "one permutation for all epochs"]),
    ("check_lr_annealing", capstone_anneal_without_floor,  # more in tests/test_capstone.py
     ["case 6 of 7", "past total_steps it stays at 0"]),
]
BUGS = BUGS + CH4_BUGS  # a new list: the parametrised test above keeps the one it was given


@pytest.mark.parametrize("check, bug, parts", CH4_BUGS, ids=[b.__name__ for _, b, _ in CH4_BUGS])
def test_a_ch4_planted_bug_fails_with_a_message_that_names_it(check, bug, parts):
    message = failure(check, bug)
    for part in parts:
        assert part in message, message


# ---- ch7 exercises
# The statistics of Chapter 7: the interquartile mean, its stratified bootstrap interval and the
# probability of improvement, with the bugs a student plausibly writes.

def iqm_middle_half_by_slicing(scores):
    s = np.sort(scores)
    return s[len(s) // 4:3 * len(s) // 4].mean()  # for 10 runs 5 of them, not the middle 6


def iqm_unsorted(scores):
    cut = int(0.25 * len(scores))
    return scores[cut:len(scores) - cut].mean()


def iqm_rounds_the_cut(scores):
    s = np.sort(scores)
    cut = round(0.25 * len(s))  # 1 of 3 runs at each end: the median
    return s[cut:len(s) - cut].mean()


def iqm_between_the_quartiles(scores):
    q1, q3 = np.percentile(scores, [25, 75])
    return scores[(scores >= q1) & (scores <= q3)].mean()


def iqm_sorts_in_place(scores):
    scores.sort()
    return sol.ch7.interquartile_mean(scores)


def _replicates(resampled, reps, statistic=sol.ch7.interquartile_mean):
    return [statistic(np.concatenate([task[r] for task in resampled])) for r in range(reps)]


def bootstrap_not_stratified(scores, reps, confidence, seed):
    runs = np.concatenate(list(scores.values()))
    idx = np.random.default_rng(seed).integers(0, len(runs), size=(reps, len(runs)))
    a = (1 - confidence) / 2
    return (sol.ch7.interquartile_mean(runs),
            *np.quantile([sol.ch7.interquartile_mean(runs[row]) for row in idx], [a, 1 - a]))


def bootstrap_iqm_per_task_averaged(scores, reps, confidence, seed):
    rng = np.random.default_rng(seed)
    tasks = list(scores.values())
    resampled = [t[rng.integers(0, len(t), size=(reps, len(t)))] for t in tasks]
    replicates = [np.mean([sol.ch7.interquartile_mean(t[r]) for t in resampled]) for r in range(reps)]
    a = (1 - confidence) / 2
    return (np.mean([sol.ch7.interquartile_mean(t) for t in tasks]),
            *np.quantile(replicates, [a, 1 - a]))


def bootstrap_alpha_not_halved(scores, reps, confidence, seed):
    rng = np.random.default_rng(seed)
    resampled = [t[rng.integers(0, len(t), size=(reps, len(t)))] for t in scores.values()]
    point = sol.ch7.interquartile_mean(np.concatenate(list(scores.values())))
    return (point, *np.quantile(_replicates(resampled, reps), [1 - confidence, confidence]))


def bootstrap_draws_replicate_by_replicate(scores, reps, confidence, seed):
    """A fair bootstrap, drawn in another order than the exercise asks: not the same numbers."""
    rng = np.random.default_rng(seed)
    resampled = [[] for _ in scores]
    for _ in range(reps):
        for k, t in enumerate(scores.values()):
            resampled[k].append(t[rng.integers(0, len(t), len(t))])
    a = (1 - confidence) / 2
    return (sol.ch7.interquartile_mean(np.concatenate(list(scores.values()))),
            *np.quantile(_replicates(resampled, reps), [a, 1 - a]))


def bootstrap_sorts_in_place(scores, reps, confidence, seed):
    for runs in scores.values():
        runs.sort()
    return sol.ch7.iqm_bootstrap_ci(scores, reps, confidence, seed)


def poi_ties_count_zero(x, y):
    return (x[:, None] > y[None, :]).mean()


def poi_ties_count_one(x, y):
    return (x[:, None] >= y[None, :]).mean()


def poi_paired(x, y):
    return np.mean(x > y)  # run k of X against run k of Y only


def poi_compares_the_means(x, y):
    return x.mean() > y.mean()


CH7_BUGS = [  # (checker, bug, substrings its message must hold)
    ("check_iqm", iqm_middle_half_by_slicing,
     ["case 1 of 12 (10 runs, one failed seed)", "iqm is wrong"]),
    ("check_iqm", iqm_unsorted, ["case 1 of 12", "iqm is wrong", "abs error 24"]),
    ("check_iqm", iqm_rounds_the_cut, ["case 4 of 12 (3 runs, cut 0 at each end)", "iqm is wrong"]),
    ("check_iqm", iqm_between_the_quartiles, ["case 1 of 12", "iqm is wrong"]),
    ("check_iqm", iqm_sorts_in_place,
     ["case 1 of 12", "your code changed its input scores (scores[0] was ", "work on a copy"]),
    ("check_iqm_bootstrap_ci", bootstrap_not_stratified,
     ["case 2 of 7 (two tasks of 10 and 5 runs on different scales)", "low is wrong",
      "resample all tasks' runs pooled", "within the task, stratified"]),
    ("check_iqm_bootstrap_ci", bootstrap_iqm_per_task_averaged, ["case 2 of 7", "iqm is wrong"]),
    ("check_iqm_bootstrap_ci", bootstrap_alpha_not_halved,
     ["case 1 of 7 (one task, Chapter 7's arm A)", "low is wrong: expected 196.5,",
      "quantiles at a = (1 - confidence) / 2"]),
    ("check_iqm_bootstrap_ci", bootstrap_draws_replicate_by_replicate,
     ["case 2 of 7", "low is wrong", "for each task in order one rng.integers(0, n_task, "]),
    ("check_iqm_bootstrap_ci", bootstrap_sorts_in_place,
     ["case 1 of 7", "your code changed its input scores['lunar']", "work on a copy"]),
    ("check_probability_of_improvement", poi_ties_count_zero,
     ["case 2 of 7 (goal scores in steps of 0.25: ties)", "p is wrong"]),
    ("check_probability_of_improvement", poi_ties_count_one, ["case 2 of 7", "p is wrong"]),
    ("check_probability_of_improvement", poi_paired,
     ["case 1 of 7 (10 runs each, no ties)", "p is wrong: expected 0.82, got 0.8 "]),
    ("check_probability_of_improvement", poi_compares_the_means,
     ["case 1 of 7", "p is a bool, expected a number"]),
]
# A new list under the old name: the planted-bug test above keeps the list it was parametrised
# with, and the test that every checker has a planted bug reads this one.
BUGS = BUGS + CH7_BUGS


@pytest.mark.parametrize("check, bug, parts", CH7_BUGS, ids=[b.__name__ for _, b, _ in CH7_BUGS])
def test_a_planted_statistics_bug_fails_with_a_message_that_names_it(check, bug, parts):
    message = failure(check, bug)
    for part in parts:
        assert part in message, message


def test_shaping_that_changes_its_potential_is_caught():
    message = failure("check_potential_shaping", shaping_in_place)
    assert "changed its input potential (potential[0] was -1, is now -0.95)" in message
    assert "case 1 of " in message and "work on a copy" in message


def test_the_simplex_grid_counts_the_runs_of_a_hand_search():
    """Chapter 1's exercise 2: C(n + N - 1, N - 1) points, 231 for three skills at step 0.05."""
    from math import comb
    for n, N in [(20, 3), (4, 2), (5, 4), (1, 1)]:
        assert len(sol.ch1.simplex_grid(n, N)) == len(ex.REFERENCES["check_simplex_grid"](n, N)) \
            == comb(n + N - 1, N - 1)
    assert comb(22, 2) == 231


def test_a_greedy_path_given_as_an_array_passes_too():
    def as_array(mdp, Q, start, max_len):
        return np.array(sol.ch3.greedy_path(mdp, Q, start, max_len))
    assert ex.check_greedy_path(as_array).startswith("check_greedy_path: passed on ")


def test_the_bootstrap_checker_is_exact_against_stats_on_chapter_7s_arm():
    """The student's interval on Chapter 7's made-up arm A is the one the notebook prints from
    stats.stratified_bootstrap_ci (the checker's case 1), to the last digit."""
    from dylam_np.experiments import stats
    arm_a = np.array([230, 225, 240, 218, 235, 228, 221, 60, 233, 226.0])
    mine = sol.ch7.iqm_bootstrap_ci({"a": arm_a}, 2000, 0.95, 0)
    assert np.allclose(mine, stats.stratified_bootstrap_ci(arm_a[:, None], stats.iqm, 2000, seed=0),
                       rtol=1e-12, atol=0)
    assert sol.ch7.probability_of_improvement(np.array([1.0, 2.0]), np.array([1.0, 0.0])) == 0.875


def test_a_batch_changed_in_place_is_caught():
    message = failure("check_critic_loss_and_grad", critic_mask_in_place)
    assert ('changed its input batch["terminated"] (batch["terminated"][0] was 1, is now -0)'
            in message and "work on a copy" in message), message


def test_the_loop_checker_compares_where_the_skills_are_mastered(monkeypatch):
    """Wrong weights that slipped past the per-update comparison are still caught at the end:
    the iterations at which the skills reach 0.9 differ from the reference loop's, which on
    seed 0 are the notebook's 26, 71 and 135."""
    monkeypatch.setattr(ex.ch4._InTheLoop, "update", lambda self: self._update())
    message = failure("check_dylam_in_the_loop", DyLamOneMinusTau)
    assert "case 1 of 3 (the notebook's loop" in message
    assert "the skills first reach a success probability of 0.9 at iterations [" in message
    assert message.endswith("expected [26, 71, 135] (-1: never)"), message


def test_the_ch4_network_checkers_compare_with_dylam_np_ddpg():
    from dylam_np.core import ddpg
    assert ex.REFERENCES["check_actor_loss_and_grad"] is ddpg.actor_loss_and_grad
    assert "_lib_critic_loss" in inspect.getsource(ex.REFERENCES["check_critic_loss_and_grad"])
    assert ex.ch4_ddpg._lib_critic_loss is ddpg.critic_loss_and_grad


def test_solution_source_names_a_solution_after_its_stub():
    assert ex.solution_source("check_gae") == sol.source("check_gae")
    text = ex.solution_source("check_gae", {"gae": "my_gae"})
    assert text.startswith("def my_gae(") and "GAE per component" in text
    mine = {name: f"my_{name}" for name in ("smooth_returns", "inverse_score", "dynamic_weights")}
    text = ex.solution_source("check_dylam_update", mine)
    assert "else my_smooth_returns(self.r_bar, r_t, self.tau)" in text
    assert "zeta = my_inverse_score(" in text and "my_dynamic_weights(zeta, self.eps)" in text
    assert "class MyDyLam" in text and " smooth_returns(" not in text


# ---- ch7 exercises (round 2)
# Chapter 7's two rivals: Dynamic Weight Average and one step of the Lagrange multipliers,
# with the bugs a student plausibly writes. BUGS is rebound, as above.

def _dwa(returns, r_min, r_max, temperature, delta, inverted=False, times_n=False,
         stable=True, floor=True, divide=True, clip=True, losses=True, mean=True):
    E = len(returns) // 2
    windows = (returns[:E].mean(axis=0), returns[E:].mean(axis=0)) if mean else \
        (returns[E - 1], returns[-1])
    loss = []
    for r in windows:
        zeta = (r_max - r) / (r_max - r_min) if losses else r
        zeta = np.clip(zeta, 0.0, 1.0) if clip and losses else zeta
        loss.append(np.maximum(zeta, delta) if floor else zeta)
    w = loss[0] / loss[1] if inverted else loss[1] / loss[0]
    z = w / temperature if divide else w * temperature
    e = np.exp(z - z.max()) if stable else np.exp(z)
    return e / e.sum() * (len(w) if times_n else 1)


def dwa_ratio_inverted(returns, r_min, r_max, temperature, delta):
    return _dwa(returns, r_min, r_max, temperature, delta, inverted=True)


def dwa_times_the_number_of_tasks(returns, r_min, r_max, temperature, delta):
    return _dwa(returns, r_min, r_max, temperature, delta, times_n=True)  # the paper's K softmax


def dwa_softmax_without_the_max(returns, r_min, r_max, temperature, delta):
    return _dwa(returns, r_min, r_max, temperature, delta, stable=False)


def dwa_losses_not_floored(returns, r_min, r_max, temperature, delta):
    return _dwa(returns, r_min, r_max, temperature, delta, floor=False)


def dwa_times_the_temperature(returns, r_min, r_max, temperature, delta):
    return _dwa(returns, r_min, r_max, temperature, delta, divide=False)


def dwa_score_not_clipped(returns, r_min, r_max, temperature, delta):
    return _dwa(returns, r_min, r_max, temperature, delta, clip=False)


def dwa_returns_as_losses(returns, r_min, r_max, temperature, delta):
    return _dwa(returns, r_min, r_max, temperature, delta, losses=False)


def dwa_last_episode_of_each_window(returns, r_min, r_max, temperature, delta):
    return _dwa(returns, r_min, r_max, temperature, delta, mean=False)


def dwa_clips_the_returns_in_place(returns, r_min, r_max, temperature, delta):
    np.clip(returns, r_min, r_max, out=returns)
    return sol.ch7.dwa_weights(returns, r_min, r_max, temperature, delta)


def _lagrangian(mu, mean_return, r_min, r_max, lr, project=True, sign=1.0, width=True,
                weights="share", project_first=False):
    shortfall = sign * (r_max - mean_return) / ((r_max - r_min) if width else 1.0)
    mu = np.maximum(0.0, mu) + lr * shortfall if project_first else mu + lr * shortfall
    mu = np.maximum(0.0, mu) if project and not project_first else mu
    if weights == "softmax":
        return mu, np.exp(mu) / np.exp(mu).sum()
    if weights == "no fallback":
        return mu, mu / mu.sum()
    total = mu.sum()
    return mu, mu / total if total > 0 else np.full(len(mu), 1.0 / len(mu))


def lagrangian_not_projected(mu, mean_return, r_min, r_max, lr):
    return _lagrangian(mu, mean_return, r_min, r_max, lr, project=False)


def lagrangian_sign_flipped(mu, mean_return, r_min, r_max, lr):
    return _lagrangian(mu, mean_return, r_min, r_max, lr, sign=-1.0)


def lagrangian_not_in_units_of_the_range(mu, mean_return, r_min, r_max, lr):
    return _lagrangian(mu, mean_return, r_min, r_max, lr, width=False)


def lagrangian_softmax_of_mu(mu, mean_return, r_min, r_max, lr):
    return _lagrangian(mu, mean_return, r_min, r_max, lr, weights="softmax")


def lagrangian_no_uniform_fallback(mu, mean_return, r_min, r_max, lr):
    return _lagrangian(mu, mean_return, r_min, r_max, lr, weights="no fallback")


def lagrangian_projects_before_the_step(mu, mean_return, r_min, r_max, lr):
    return _lagrangian(mu, mean_return, r_min, r_max, lr, project_first=True)


def lagrangian_steps_in_place(mu, mean_return, r_min, r_max, lr):
    mu += lr * (r_max - mean_return) / (r_max - r_min)
    np.maximum(mu, 0.0, out=mu)
    return mu, mu / mu.sum() if mu.sum() > 0 else np.full(len(mu), 1.0 / len(mu))


CH7_R2_BUGS = [  # (checker, bug, substrings its message must hold)
    ("check_dwa_weights", dwa_ratio_inverted,
     ["case 1 of 8 (N=3, E=5, T=2, three components learned at three speeds)",
      "weights[0] is wrong"]),
    ("check_dwa_weights", dwa_times_the_number_of_tasks,
     ["case 1 of 8", "weights[0] is wrong", "rel error 2)"]),
    ("check_dwa_weights", dwa_softmax_without_the_max,
     ["case 6 of 8 (N=3, E=1, T=0.5, component 0 falls from R_max to R_min: a ratio of 1 / delta)",
      "weights[0] is nan, expected 1"]),
    ("check_dwa_weights", dwa_losses_not_floored,
     ["case 4 of 8 (N=3, E=2, component 1 at R_max in both windows: its losses floored at delta)",
      "is nan"]),
    ("check_dwa_weights", dwa_times_the_temperature, ["case 1 of 8", "weights[0] is wrong"]),
    ("check_dwa_weights", dwa_score_not_clipped,
     ["case 3 of 8 (N=4, E=3, returns below R_min and above R_max)", "weights[0] is wrong"]),
    ("check_dwa_weights", dwa_returns_as_losses, ["case 1 of 8", "weights[0] is wrong"]),
    ("check_dwa_weights", dwa_last_episode_of_each_window, ["case 1 of 8", "weights[0] is wrong"]),
    ("check_dwa_weights", dwa_clips_the_returns_in_place,
     ["case 1 of 8", "your code changed its input returns (returns[0, 2] was ", "work on a copy"]),
    ("check_lagrangian_update", lagrangian_not_projected,
     ["case 3 of 8 (N=3, a step below 0 for component 2: projected to 0)",
      "mu[2] is wrong: expected 0, got -0.23"]),
    ("check_lagrangian_update", lagrangian_sign_flipped,
     ["case 1 of 8 (N=3, mu = 1: the first step, every component short of R_max)",
      "mu[0] is wrong"]),
    ("check_lagrangian_update", lagrangian_not_in_units_of_the_range,
     ["case 1 of 8", "mu[0] is wrong"]),
    ("check_lagrangian_update", lagrangian_softmax_of_mu, ["case 1 of 8", "weights[0] is wrong"]),
    ("check_lagrangian_update", lagrangian_no_uniform_fallback,
     ["case 4 of 8 (N=2, every mu 0 and every return past R_max: uniform weights)",
      "weights[0] is nan, expected 0.5"]),
    ("check_lagrangian_update", lagrangian_projects_before_the_step,
     ["case 3 of 8", "mu[2] is wrong: expected 0"]),
    ("check_lagrangian_update", lagrangian_steps_in_place,
     ["case 1 of 8", "your code changed its input mu (mu[0] was 1, is now ", "work on a copy"]),
]
BUGS = BUGS + CH7_R2_BUGS  # a new list: the parametrised tests above keep the ones they were given


@pytest.mark.parametrize("check, bug, parts", CH7_R2_BUGS,
                         ids=[b.__name__ for _, b, _ in CH7_R2_BUGS])
def test_a_planted_rival_bug_fails_with_a_message_that_names_it(check, bug, parts):
    message = failure(check, bug)
    for part in parts:
        assert part in message, message


# ---- ch5 exercises (round 2)
# Lunar Lander's ten components per step (their potential differences telescope), the first
# step at which the 100-episode mean reaches 200, and Fig. 18's rescaled tau; each with the
# bugs a student plausibly writes, named by the checker's message.

def lunar_engines_on_at_reset(obs, actions, terminated, landed):
    """The thesis-era off-by-one: phi(s_0) counts the first action's engines as fired, so
    the first step's Power components are 0 whatever it fires."""
    rewards = sol.ch5.lunar_rewards(obs, actions, terminated, landed)
    rewards[0, 5:7] = 0.0
    return rewards


def lunar_potential_sign(obs, actions, terminated, landed):
    rewards = sol.ch5.lunar_rewards(obs, actions, terminated, landed)
    rewards[:, :5] *= -1.0  # +|x| for -|x|: a potential that rewards going away
    return rewards


def lunar_crash_on_timeout(obs, actions, terminated, landed):
    rewards = sol.ch5.lunar_rewards(obs, actions, True, landed)  # the time limit as a crash
    return rewards


def lunar_land_every_step(obs, actions, terminated, landed):
    rewards = sol.ch5.lunar_rewards(obs, actions, terminated, landed)
    rewards[:, 9] = rewards[-1, 9]
    return rewards


def lunar_left_engine_only(obs, actions, terminated, landed):
    """Power_X counting the left engine (action 1) and not the right one (3)."""
    return sol.ch5.lunar_rewards(obs, [0 if a == 3 else a for a in actions], terminated, landed)


def lunar_potentials_not_differences(obs, actions, terminated, landed):
    rewards = sol.ch5.lunar_rewards(obs, actions, terminated, landed)
    rewards[:, :9] = np.cumsum(rewards[:, :9], axis=0)  # phi(s_t) - phi(s_0), not a step's
    return rewards


def lunar_episode_return_only(obs, actions, terminated, landed):
    return sol.ch5.lunar_rewards(obs, actions, terminated, landed).sum(axis=0)


def reach_partial_windows(steps, returns, target, window):
    for k in range(len(returns)):  # the first episodes' means hold fewer than `window`
        if np.mean(returns[max(0, k - window + 1):k + 1]) >= target:
            return steps[k]
    return None


def reach_strictly_above(steps, returns, target, window):
    for k in range(window - 1, len(returns)):
        if np.mean(returns[k - window + 1:k + 1]) > target:
            return steps[k]
    return None


def reach_returns_the_index(steps, returns, target, window):
    for k in range(window - 1, len(returns)):
        if np.mean(returns[k - window + 1:k + 1]) >= target:
            return k
    return None


def reach_window_one_too_long(steps, returns, target, window):
    for k in range(window, len(returns)):
        if np.mean(returns[k - window:k + 1]) >= target:
            return steps[k]
    return None


def reach_minus_one_for_never(steps, returns, target, window):
    found = sol.ch5.first_reach(steps, returns, target, window)
    return -1 if found is None else found


def reach_mean_of_all_so_far(steps, returns, target, window):
    for k in range(window - 1, len(returns)):
        if np.mean(returns[:k + 1]) >= target:
            return steps[k]
    return None


def _run_gradient_steps(r):
    return (r["total_steps"] - r["learning_starts"]) // r["env_steps_per_update"]


def tau_without_warm_up(tau, thesis_run, run):
    a = thesis_run["total_steps"] // thesis_run["env_steps_per_update"]
    b = run["total_steps"] // run["env_steps_per_update"]
    return a, b, 1.0 - (1.0 - tau) * a / b


def tau_true_division(tau, thesis_run, run):
    a, b = ((r["total_steps"] - r["learning_starts"]) / r["env_steps_per_update"]
            for r in (thesis_run, run))
    return a, b, 1.0 - (1.0 - tau) * a / b


def tau_ratio_inverted(tau, thesis_run, run):
    a, b = _run_gradient_steps(thesis_run), _run_gradient_steps(run)
    return a, b, 1.0 - (1.0 - tau) * b / a


def tau_scaled_not_one_minus_tau(tau, thesis_run, run):
    a, b = _run_gradient_steps(thesis_run), _run_gradient_steps(run)
    return a, b, tau * b / a  # scales tau itself


def tau_left_as_printed(tau, thesis_run, run):
    return _run_gradient_steps(thesis_run), _run_gradient_steps(run), tau


def tau_counts_environment_steps(tau, thesis_run, run):
    a, b = (r["total_steps"] - r["learning_starts"] for r in (thesis_run, run))
    return a, b, 1.0 - (1.0 - tau) * a / b


def weight_shift_last_row_minus_first(lam):
    return lam[-1] - lam[0]


def weight_shift_rounded(lam):
    n = len(lam)
    return lam[round(0.8 * n):].mean(axis=0) - lam[:max(1, round(0.2 * n))].mean(axis=0)


def weight_shift_by_halves(lam):
    n = len(lam)
    return lam[n // 2:].mean(axis=0) - lam[:n // 2].mean(axis=0)


def weight_shift_early_minus_late(lam):
    n = len(lam)
    return lam[:int(0.2 * n)].mean(axis=0) - lam[int(0.8 * n):].mean(axis=0)


def weight_shift_fifths_rounded(lam):
    n = len(lam)
    k = round(0.2 * n)
    return lam[n - k:].mean(axis=0) - lam[:k].mean(axis=0)


CH5_BUGS = [  # (checker, bug, substrings its message must hold)
    ("check_lunar_rewards", lunar_engines_on_at_reset,
     ["case 1 of 6 (T=30, a crash)", "rewards[0, 5] is wrong: expected -1, got 0",
      "1 of 300 entries differ"]),
    ("check_lunar_rewards", lunar_potential_sign, ["case 1 of 6", "rewards[0, 0] is wrong"]),
    ("check_lunar_rewards", lunar_crash_on_timeout,
     ["case 3 of 6 (T=40, cut by the time limit: Land stays 0)", "rewards[39, 9] is wrong",
      "expected 0, got -1"]),
    ("check_lunar_rewards", lunar_land_every_step, ["case 1 of 6", "rewards[0, 9] is wrong"]),
    ("check_lunar_rewards", lunar_left_engine_only,
     ["case 1 of 6", "rewards[0, 5] is wrong: expected -1, got 0", "10 of 300 entries differ"]),
    ("check_lunar_rewards", lunar_potentials_not_differences, ["case 1 of 6", "rewards[1, "]),
    ("check_lunar_rewards", lunar_episode_return_only,
     ["case 1 of 6", "rewards has shape (10,), expected (30, 10)"]),
    ("check_first_reach", reach_partial_windows,
     ["case 3 of 7 (three lucky first episodes above 200: partial windows do not count)",
      "first is wrong"]),
    ("check_first_reach", reach_strictly_above,
     ["case 4 of 7 (the mean reaches exactly 200: >= counts)",
      "first is None, expected step 100,000"]),
    ("check_first_reach", reach_returns_the_index,
     ["case 1 of 7", "first is wrong", "that is the episode's index"]),
    ("check_first_reach", reach_window_one_too_long, ["case 1 of 7", "first is wrong"]),
    ("check_first_reach", reach_minus_one_for_never,
     ["case 2 of 7 (never reaches the target)", "first is -1, expected None",
      "return None when the mean never reaches it"]),
    ("check_first_reach", reach_mean_of_all_so_far,
     ["case 1 of 7", "first is None, expected step 123,066"]),
    ("check_rescaled_tau", tau_without_warm_up,
     ["case 1 of 7 (Table 2's tau, the thesis's ~8M-step runs to the ablation's 300k)",
      "updates is wrong: expected 395000, got 400000"]),
    ("check_rescaled_tau", tau_true_division,
     ["case 5 of 7 (300,001 steps: whole gradient steps only)",
      "run_updates is wrong: expected 72500, got 72500.25"]),
    ("check_rescaled_tau", tau_ratio_inverted, ["case 1 of 7", "tau_run is wrong"]),
    ("check_rescaled_tau", tau_scaled_not_one_minus_tau, ["case 1 of 7", "tau_run is wrong"]),
    ("check_rescaled_tau", tau_left_as_printed,
     ["case 1 of 7", "tau_run is wrong: expected 0.9999455172, got 0.99999"]),
    ("check_rescaled_tau", tau_counts_environment_steps,
     ["case 1 of 7", "updates is wrong: expected 395000, got 7900000"]),
    ("check_weight_shift", weight_shift_early_minus_late,
     ["case 1 of 5 (T=200, N=10, as weights.csv)", "change[0] is wrong", "a sign flip"]),
    ("check_weight_shift", weight_shift_fifths_rounded,
     ["case 3 of 5 (T=7, N=4: fifths of one row and of two)", "is wrong"]),
]
BUGS = BUGS + CH5_BUGS  # a new list: the parametrised tests above keep the ones they were given


@pytest.mark.parametrize("check, bug, parts", CH5_BUGS, ids=[b.__name__ for _, b, _ in CH5_BUGS])
def test_a_ch5_planted_bug_fails_with_a_message_that_names_it(check, bug, parts):
    message = failure(check, bug)
    for part in parts:
        assert part in message, message


# ---- ch1 exercises (round 2)
# Chapter 1's exercises 3 and 4: the first iteration at which every skill is mastered, and the
# inverse scores zeta behind DyLam's weights. BUGS is rebound, as above.

def mastered_strictly_above(successes, level=0.9):
    ok = np.all(np.asarray(successes) > level, axis=1)
    return int(ok.argmax()) if ok.any() else None

def mastered_zero_when_never(successes, level=0.9):
    return int(np.all(np.asarray(successes) >= level, axis=1).argmax())

def mastered_any_skill(successes, level=0.9):
    ok = np.any(np.asarray(successes) >= level, axis=1)
    return int(ok.argmax()) if ok.any() else None

def mastered_last_skill_first_reached(successes, level=0.9):
    hit = np.asarray(successes) >= level
    if not hit.any(axis=0).all():
        return None
    return int(hit.argmax(axis=0).max())

def mastered_as_a_flag_array(successes, level=0.9):
    return np.all(np.asarray(successes) >= level, axis=1)

def mastered_counting_from_one(successes, level=0.9):
    k = sol.ch1.first_both_mastered(successes, level)
    return None if k is None else k + 1

def zeta_unclipped(sampled_returns, r_min, r_max, tau):
    means, r_bar, out = sampled_returns.mean(axis=1), None, []
    for r_t in means:
        r_bar = r_t if r_bar is None else r_t + tau * (r_bar - r_t)
        out.append((r_max - r_bar) / (r_max - r_min))
    return np.array(out)

def zeta_tau_on_the_new_mean(sampled_returns, r_min, r_max, tau):
    means, r_bar, out = sampled_returns.mean(axis=1), None, []
    for r_t in means:
        r_bar = r_t if r_bar is None else tau * r_t + (1 - tau) * r_bar
        out.append(np.clip((r_max - r_bar) / (r_max - r_min), 0, 1))
    return np.array(out)

def zeta_smoothed_from_zero(sampled_returns, r_min, r_max, tau):
    r_bar, out = np.zeros(sampled_returns.shape[2]), []
    for r_t in sampled_returns.mean(axis=1):
        r_bar = r_t + tau * (r_bar - r_t)
        out.append(np.clip((r_max - r_bar) / (r_max - r_min), 0, 1))
    return np.array(out)

def zeta_is_the_score(sampled_returns, r_min, r_max, tau):
    return 1.0 - sol.ch1.zeta_history(sampled_returns, r_min, r_max, tau)

def zeta_of_every_episode_so_far(sampled_returns, r_min, r_max, tau):
    K = len(sampled_returns)
    means = np.array([sampled_returns[: k + 1].mean(axis=(0, 1)) for k in range(K)])
    return sol.ch1.zeta_history(means[:, None, :], r_min, r_max, tau)

def zeta_one_row_per_episode(sampled_returns, r_min, r_max, tau):
    K, E, N = sampled_returns.shape
    return sol.ch1.zeta_history(sampled_returns.reshape(K * E, 1, N), r_min, r_max, tau)


CH1_ROUND2_BUGS = [  # (checker, bug, substrings its message must hold)
    ("check_first_both_mastered", mastered_strictly_above,
     ["case 4 of 9 (a success of exactly 0.9 counts)", "k is wrong: expected"]),
    ("check_first_both_mastered", mastered_zero_when_never,
     ["case 2 of 9 (the hard skill never reaches 0.9)",
      "expected None (no iteration has every skill at the level), got 0"]),
    ("check_first_both_mastered", mastered_any_skill,
     ["case 1 of 9 (two skills, both mastered: the hard one decides)", "k is wrong"]),
    ("check_first_both_mastered", mastered_last_skill_first_reached,
     ["case 3 of 9 (the easy skill slips back below 0.9 while the hard one is learned)",
      "that is when the last skill first reached the level"]),
    ("check_first_both_mastered", mastered_as_a_flag_array,
     ["case 1 of 9", "k is a ndarray, expected an int (or None)"]),
    ("check_first_both_mastered", mastered_counting_from_one,
     ["case 1 of 9", "abs error 1"]),
    ("check_zeta_history", zeta_unclipped,
     ["case 2 of 7 (the easy skill's range cut to [0, 0.5]: exercise 4)",
      "zeta must stay in [0, 1]"]),
    ("check_zeta_history", zeta_tau_on_the_new_mean,
     ["case 1 of 7 (two skills, ranges [0, 1], tau=0.9: the chapter's setting)",
      "zeta[1, 0] is wrong", "Eq. 4.5 puts tau on the old value"]),
    ("check_zeta_history", zeta_smoothed_from_zero,
     ["case 1 of 7", "zeta[0, 0] is wrong", "the first smoothed return is the first "
      "iteration's mean itself"]),
    ("check_zeta_history", zeta_is_the_score,
     ["case 1 of 7", "zeta[0, 0] is wrong", "that is the score"]),
    ("check_zeta_history", zeta_of_every_episode_so_far,
     ["case 1 of 7", "every episode so far"]),
    ("check_zeta_history", zeta_one_row_per_episode,
     ["case 1 of 7", "zeta has shape (600, 2), expected (60, 2)"]),
]
BUGS = BUGS + CH1_ROUND2_BUGS  # a new list: the parametrised tests above keep their own


@pytest.mark.parametrize("check, bug, parts", CH1_ROUND2_BUGS,
                         ids=[b.__name__ for _, b, _ in CH1_ROUND2_BUGS])
def test_a_planted_bug_of_ch1_round_2_fails_with_a_message_that_names_it(check, bug, parts):
    message = failure(check, bug)
    for part in parts:
        assert part in message, message


def test_the_ch5_checkers_compare_with_the_library():
    """Each reference is the library's home of the computation, and the chapter's numbers come
    out: Fig. 18's rescaled tau is arms.SMOOTH_TAU_SCALED (rounded to 7 digits)."""
    from dylam_np.experiments import arms, measures
    source = inspect.getsource(ex.ch5._ref_lunar_rewards)
    assert "LunarLanderStrat.potential" in source and "LunarLanderStrat.reward_vector" in source
    assert ex.ch5._measures is measures and ex.ch5.arms is arms
    thesis = arms.THESIS_SOCCER_RUN
    ablation = {"total_steps": arms.ABLATION_STEPS, "learning_starts": 10_000,
                "env_steps_per_update": 4}
    updates, run_updates, tau = sol.ch5.rescaled_tau(arms.SMOOTH_TAU, thesis, ablation)
    assert (updates, run_updates) == (395_000, 72_500)
    assert round(tau, 7) == arms.SMOOTH_TAU_SCALED == 0.9999455


def test_the_lunar_rewards_solution_is_the_environment_on_a_real_episode():
    """On an episode the environment plays, the solution's rewards are the ones ``step``
    returned, and the nine potential differences sum to phi(s_T) - phi(s_0)."""
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import gymnasium as gym
        import envs  # noqa: F401
        from envs.lunar_lander_strat import LunarLanderStrat
        env = gym.make("dylam/LunarLanderStrat-v0")
    obs, _ = env.reset(seed=3)
    env.action_space.seed(3)
    observations, actions, rewards, done = [obs], [], [], False
    while not done:
        actions.append(int(env.action_space.sample()))
        obs, r, terminated, truncated, info = env.step(actions[-1])
        observations.append(obs)
        rewards.append(r)
        done = terminated or truncated
    env.close()
    mine = sol.ch5.lunar_rewards(np.array(observations, dtype=np.float64), actions, terminated,
                             info["landed"])
    assert np.allclose(mine, np.array(rewards), atol=1e-12)
    phi = [LunarLanderStrat.potential(o, float(a in (1, 3)), float(a == 2))
           for o, a in zip(observations[1:], actions)]
    phi_0 = LunarLanderStrat.potential(observations[0], 0.0, 0.0)
    assert np.allclose(mine[:, :9].sum(axis=0), np.subtract(phi[-1], phi_0), atol=1e-9)


# ---- ch6 exercises (round 2)
# DyLam with ranges from the data (Chapter 6, exercise 1): the bugs a student plausibly
# writes, each named by the property the checker finds broken.

class RangesWithoutMinWidth(sol.ch6.MyRangesFromData):
    def update(self):
        if len(self.queue) == self.queue_len:
            r_t = np.mean(self.queue, axis=0)
            self.r_min, self.r_max = np.minimum(self.r_min, r_t), np.maximum(self.r_max, r_t)
        return sol.ch4.MyDyLam.update(self)


class RangesWidenedAfterTheUpdate(sol.ch6.MyRangesFromData):
    def update(self):
        weights = sol.ch4.MyDyLam.update(self)  # the weights come from last update's range
        if len(self.queue) == self.queue_len:
            r_t = np.mean(self.queue, axis=0)
            self.r_min = np.minimum(self.r_min, r_t)
            self.r_max = np.maximum(np.maximum(self.r_max, r_t), self.r_min + self.min_width)
        return weights


class RangesFromEpisodes(sol.ch6.MyRangesFromData):
    """Widens with every episode's own return, not with the queue's mean."""

    def add_episode(self, returns):
        super().add_episode(returns)
        r = np.array(returns, dtype=float)
        self.r_min = np.minimum(self.r_min, r)
        self.r_max = np.maximum(np.maximum(self.r_max, r), self.r_min + self.min_width)


class RangesMinFixedAtTheFirstQueue(sol.ch6.MyRangesFromData):
    def update(self):
        if len(self.queue) == self.queue_len:
            r_t = np.mean(self.queue, axis=0)
            if np.all(np.isinf(self.r_min)):
                self.r_min = r_t  # set once, never widened
            self.r_max = np.maximum(np.maximum(self.r_max, r_t), self.r_min + self.min_width)
        return sol.ch4.MyDyLam.update(self)


class RangesIgnoreTheDesigner(sol.ch6.MyRangesFromData):
    def __init__(self, n, r_min, r_max, min_width, queue_len, tau, eps):
        super().__init__(n, None, None, min_width, queue_len, tau, eps)


class RangesNeverWiden(sol.ch4.MyDyLam):
    """Plain DyLam on [0, 1] when no range is given: the data never enter."""

    def __init__(self, n, r_min, r_max, min_width, queue_len, tau, eps):
        super().__init__(np.zeros(n) if r_min is None else r_min,
                         np.ones(n) if r_max is None else r_max, queue_len, tau, eps)


CH6_BUGS = [  # (checker, bug, substrings its message must hold)
    ("check_ranges_from_data", RangesWithoutMinWidth,
     ["case 2 of 5 (Chapter 4's loop, the ranges from the data)", "update 1",
      "narrower than min_width = 0.001", "keep R_max >= R_min + min_width"]),
    ("check_ranges_from_data", RangesWidenedAfterTheUpdate,
     ["case 2 of 5", "update 1", "your weights must be Eqs. 4.6-4.7 of your range"]),
    ("check_ranges_from_data", RangesFromEpisodes, ["case 2 of 5", "weights[0] is wrong"]),
    ("check_ranges_from_data", RangesMinFixedAtTheFirstQueue,
     ["does not hold every queue mean seen so far",
      "widen it with each full queue's mean before DyLam's update uses it"]),
    ("check_ranges_from_data", RangesIgnoreTheDesigner,
     ["case 1 of 5 (Chapter 4's loop with the designer's range [0, 1]: DyLam's run)",
      "update 1 (the designer's range [0, 1] never widens on returns of 0 and 1, so your "
      "weights must be DyLam's)"]),
    ("check_ranges_from_data", RangesNeverWiden, ["case 2 of 5", "is wrong"]),
]
BUGS = BUGS + CH6_BUGS  # a new list: the parametrised tests above keep the ones they were given


@pytest.mark.parametrize("check, bug, parts", CH6_BUGS, ids=[b.__name__ for _, b, _ in CH6_BUGS])
def test_a_ch6_planted_bug_fails_with_a_message_that_names_it(check, bug, parts):
    message = failure(check, bug)
    for part in parts:
        assert part in message, message


# ---- ch4 exercises (round 2) ---------------------------------------------------------------
# Eq. 4.12 as the lunar preset trains on it (check_component_advantage) and DyLam with a floor
# under its weights (check_dylam_floor): planted bugs, each named by its message. BUGS is
# rebound again, so the coverage test sees these two checkers.

def component_rows_not_columns(advantages, lam):
    z = advantages - advantages.mean(axis=1, keepdims=True)  # each transition, not each component
    return sol.ch4.weighted_advantage(z / (advantages.std(axis=1, keepdims=True) + 1e-8), lam)


def component_without_the_final_normalisation(advantages, lam):
    return (advantages - advantages.mean(axis=0)) / (advantages.std(axis=0) + 1e-8) @ lam


def component_without_1e8(advantages, lam):
    z = (advantages - advantages.mean(axis=0)) / advantages.std(axis=0)  # 0 / 0 where std is 0
    return sol.ch4.weighted_advantage(z, lam)


def component_normalises_the_sum_only(advantages, lam):
    return sol.ch4.weighted_advantage(advantages, lam)  # adv_norm="weighted": the thesis's Rhat


def component_centres_in_place(advantages, lam):
    advantages -= advantages.mean(axis=0)  # the right values, in the caller's array
    return sol.ch4.component_advantage(advantages, lam)


class FloorAddedWithoutRescaling(sol.ch4.MyFlooredDyLam):
    def update(self):
        lam = sol.ch4.MyDyLam.update(self)
        return lam if len(self.queue) < self.queue_len else lam + self.floor


class FloorAsAMinimum(sol.ch4.MyFlooredDyLam):
    def update(self):
        lam = sol.ch4.MyDyLam.update(self)
        return lam if len(self.queue) < self.queue_len else np.maximum(lam, self.floor)


class FloorRescaledByOneMinusFloor(sol.ch4.MyFlooredDyLam):
    def update(self):
        lam = sol.ch4.MyDyLam.update(self)
        return lam if len(self.queue) < self.queue_len else (1.0 - self.floor) * lam + self.floor


class FloorThenRenormalised(sol.ch4.MyFlooredDyLam):
    def update(self):
        w = super().update()
        return w / w.sum()


class FloorOnlyWhileSomethingIsLeft(sol.ch4.MyFlooredDyLam):
    def update(self):
        w = super().update()
        return w if np.any(w > self.floor + 1e-12) else np.zeros_like(w)  # all mastered: nothing


class FloorIgnored(sol.ch4.MyDyLam):
    def __init__(self, r_min, r_max, queue_len, tau, eps, floor):
        super().__init__(r_min, r_max, queue_len, tau, eps)


CH4_ROUND2_BUGS = [  # (checker, bug, substrings its message must hold)
    ("check_component_advantage", component_rows_not_columns,
     ["case 1 of 6 (B=8, N=3)", "rhat[0] is wrong", "8 of 8 entries differ"]),
    ("check_component_advantage", component_without_the_final_normalisation,
     ["case 1 of 6 (B=8, N=3)", "rhat[0] is wrong"]),
    ("check_component_advantage", component_without_1e8,
     ["case 2 of 6 (B=1, N=1: one row)", "rhat[0] is nan, expected 0"]),
    ("check_component_advantage", component_normalises_the_sum_only,
     ["case 1 of 6 (B=8, N=3)", "rhat[0] is wrong: expected 0.4387706406, got 0.3341531596"]),
    ("check_component_advantage", component_centres_in_place,
     ["case 1 of 6", "changed its input advantages (advantages[0, 0] was ", "work on a copy"]),
    ("check_dylam_floor", FloorAddedWithoutRescaling,
     ["case 1 of 5 (N=10, E=10, tau=0, floor=0.02: the lunar preset), update 10 after 11 "
      "episodes", "weights[0] is wrong: expected 0.1535649418, got 0.1869561772"]),
    ("check_dylam_floor", FloorAsAMinimum, ["case 1 of 5", "update 10 after 11 episodes",
                                            "weights[0] is wrong"]),
    ("check_dylam_floor", FloorRescaledByOneMinusFloor, ["case 1 of 5", "weights[0] is wrong",
                                                         "rel error 0.196"]),
    ("check_dylam_floor", FloorThenRenormalised, ["case 1 of 5", "weights[0] is wrong",
                                                  "abs error 1.19e-06"]),
    ("check_dylam_floor", FloorOnlyWhileSomethingIsLeft,
     ["case 1 of 5", "weights[0] is wrong: expected 0.02, got 0"]),
    ("check_dylam_floor", FloorIgnored, ["case 1 of 5", "weights[0] is wrong: expected "
                                         "0.1535649418, got 0.1669561772"]),
    ("check_dylam_floor", sol.ch4.MyDyLam,  # exercise 5's class, without the floor argument
     ["case 1 of 5", "your code raised TypeError", "takes 6 positional arguments but 7 were given"]),
]
BUGS = BUGS + CH4_ROUND2_BUGS  # a new list: the parametrised tests above keep the ones they were given


@pytest.mark.parametrize("check, bug, parts", CH4_ROUND2_BUGS,
                         ids=[b.__name__ for _, b, _ in CH4_ROUND2_BUGS])
def test_a_ch4_round2_planted_bug_fails_with_a_message_that_names_it(check, bug, parts):
    message = failure(check, bug)
    for part in parts:
        assert part in message, message


def test_the_rivals_checkers_compare_with_the_classes_of_rivals_py():
    """The references are dylam_np/weighting/lagrangian.py's classes, driven as the notebooks'
    runs drive them; multipliers that restart from 1 at every step fail on the first case
    whose mu has grown."""
    from dylam_np.weighting import DynamicWeightAverage, LagrangianWeights
    src = inspect.getsource(ex.ch7._ref_dwa_weights) + inspect.getsource(ex.ch7._ref_lagrangian_update)
    assert ex.ch7._DWA is DynamicWeightAverage and ex.ch7._Lagrangian is LagrangianWeights
    assert "_DWA(" in src and "_Lagrangian(" in src

    def steps_from_one(mu, mean_return, r_min, r_max, lr):  # forgets every step but the last
        return sol.ch7.lagrangian_update(np.ones_like(mu), mean_return, r_min, r_max, lr)
    message = failure("check_lagrangian_update", steps_from_one)
    assert "case 2 of 8 (N=4, grown multipliers" in message, message
    assert ex.check_lagrangian_update(sol.ch7.lagrangian_update).endswith("passed on 8 random cases")


def test_component_normalisation_makes_each_weight_its_components_share():
    """What the exercise is for: with each A_i standardised first, scaling one component's
    advantages changes nothing, where the thesis's Rhat follows the widest component."""
    rng = np.random.default_rng(5)
    adv, lam = rng.standard_normal((64, 3)), np.array([0.2, 0.3, 0.5])
    wide = adv * np.array([1.0, 1.0, 50.0])
    np.testing.assert_allclose(sol.ch4.component_advantage(wide, lam), sol.ch4.component_advantage(adv, lam),
                               atol=1e-9)
    assert not np.allclose(sol.ch4.weighted_advantage(wide, lam), sol.ch4.weighted_advantage(adv, lam))


def test_a_floored_dylam_keeps_every_weight_at_least_the_floor_and_at_floor_when_all_mastered():
    d = sol.ch4.MyFlooredDyLam([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 2, 0.0, 1e-4, 0.1)
    assert np.allclose(d.update(), 1 / 3)                  # uniform until the queue is full
    for returns in ([0.0, 0.5, 1.2], [0.0, 0.5, 1.2]):
        d.add_episode(returns)
    w = d.update()
    assert w.min() >= 0.1 and np.isclose(w[2], 0.1) and w[0] > w[1]   # the order is kept
    for _ in range(2):
        d.add_episode([2.0, 2.0, 2.0])
    np.testing.assert_allclose(d.update(), 0.1)            # every component mastered


def test_the_zeta_checker_compares_with_the_weights_dylam_used():
    """The reference's zeta, through Eq. 4.7, is the weights a DyLam run used: checked on
    the chapter's run (seed 0), whose queue holds one iteration's 10 episodes."""
    from dylam_np.course import ch1
    from dylam_np.weighting import dynamic_weights
    run = ch1.dylam_seeds()[0]
    zeta = ex.REFERENCES["check_zeta_history"](run.sampled_returns, np.zeros(2), np.ones(2),
                                               ch1.TAU)
    assert np.allclose([dynamic_weights(z) for z in zeta], run.lam, rtol=0, atol=1e-15)
    assert np.allclose(zeta, sol.ch1.zeta_history(run.sampled_returns, np.zeros(2), np.ones(2),
                                              ch1.TAU))


def test_ranges_from_data_is_dylam_on_the_designers_range_and_zeta_1_before_a_success():
    """The reference's two properties on Chapter 6's loop: with [0, 1] it is weighting.DyLam's
    run bit for bit; from the data, the hard skill's zeta is 1 until its first success."""
    from dylam_np.theory import skills_mdp, weighted_policy_ascent
    from dylam_np.weighting import DyLam, inverse_score
    skills, ones = skills_mdp((1, 3, 6), n_actions=3, gamma=0.99), np.ones(3)
    loop = dict(n_iterations=60, step_size=3.0, n_episodes=10, seed=0)
    designed = weighted_policy_ascent(skills, ex.ch6.RangesFromData(3, 0 * ones, ones), **loop)
    plain = weighted_policy_ascent(skills, DyLam(0 * ones, ones, queue_len=10, tau=0.9), **loop)
    assert np.array_equal(designed.lam, plain.lam)

    class Watched(ex.ch6.RangesFromData):
        def update(self):
            weights = super().update()
            self.zetas = getattr(self, "zetas", []) + [inverse_score(self.r_bar, self.r_min,
                                                                     self.r_max)]
            return weights

    watched = Watched(3)
    run = weighted_policy_ascent(skills, watched, **loop)
    first = int(np.flatnonzero(run.sampled_returns[:, :, 2].max(axis=1) > 0)[0])
    assert first > 0 and np.all(np.array(watched.zetas)[:first, 2] == 1.0)


def test_the_printed_ranges_solution_runs_on_the_librarys_dylam():
    """ch6 prints the solution with MyDyLam renamed DyLam, the class its stub subclasses: so
    printed, on weighting.DyLam, it passes the checker too."""
    from dylam_np.weighting import DyLam
    text = ex.solution_source("check_ranges_from_data", {"MyDyLam": "DyLam"})
    assert text.startswith("class MyRangesFromData(DyLam):")
    namespace = {"np": np, "DyLam": DyLam}
    exec(text, namespace)
    verdict = ex.check_ranges_from_data(namespace["MyRangesFromData"])
    assert verdict.endswith("passed on 5 random cases")


# ---- checkers that name the slip (issue 30, item 8)
# A wrong answer that makes one of the classic slips fails with a message that names the slip
# and where it is explained (the equation, the errata entry), not only a numeric mismatch:
# the literal Eq. 4.5, the printed - eps, a sign flip, PPO's clip mask, ddof, the missing copy
# and the missing clip. Each slip is written here as a student would write it.

def _literal_eq_4_5(r_t, previous, tau):
    """Eq. 4.5 as printed: Rbar_t = R_t + tau (R_{t-1} - R_t), R_{t-1} the previous raw mean."""
    return r_t if previous is None else r_t + tau * (previous - r_t)


def zeta_literal_eq_4_5(sampled_returns, r_min, r_max, tau):
    previous, out = None, []
    for r_t in sampled_returns.mean(axis=1):
        r_bar = _literal_eq_4_5(r_t, previous, tau)
        previous = r_t
        out.append(np.clip((r_max - r_bar) / (r_max - r_min), 0, 1))
    return np.array(out)


class DyLamLiteralEq45(sol.ch4.MyDyLam):
    r_prev = None

    def update(self):
        if len(self.queue) == self.queue_len:
            r_t = np.mean(self.queue, axis=0)
            self.r_bar, self.r_prev = _literal_eq_4_5(r_t, self.r_prev, self.tau), r_t
            zeta = sol.ch4.inverse_score(self.r_bar, self.r_min, self.r_max)
            self.weights = sol.ch4.dynamic_weights(zeta, self.eps)
        return self.weights.copy()


class DyLamWithoutClip(sol.ch4.MyDyLam):
    def update(self):
        if len(self.queue) == self.queue_len:
            r_t = np.mean(self.queue, axis=0)
            self.r_bar = r_t if self.r_bar is None else sol.ch4.smooth_returns(self.r_bar, r_t,
                                                                               self.tau)
            zeta = (self.r_max - self.r_bar) / (self.r_max - self.r_min)  # Eq. 4.6, no clip
            self.weights = sol.ch4.dynamic_weights(zeta, self.eps)
        return self.weights.copy()


class FloorWithoutClip(sol.ch4.MyFlooredDyLam, DyLamWithoutClip):
    """The floor on top of DyLamWithoutClip's weights (its super().update())."""


class FloorLiteralEq45(sol.ch4.MyFlooredDyLam, DyLamLiteralEq45):
    """The floor on top of the literal Eq. 4.5."""


def critic_gradient_of_y_minus_q(critic, critic_target, actor_target, batch, gamma):
    loss = sol.ch4.ddpg_critic_loss_and_grad(critic, critic_target, actor_target, batch, gamma)
    for g in critic.grads():  # as if it went back with 2 (y - Q) / (B N)
        g *= -1.0
    return loss


def actor_loss_of_plus_q(actor, critic, obs, lam):
    return -sol.ch4.ddpg_actor_loss_and_grad(actor, critic, obs, lam)


def _surrogate_terms(new, old, rhat, c):
    ratio = np.exp(new - old)
    inside = (ratio > 1 - c) & (ratio < 1 + c)
    return ratio, -rhat * ratio, -rhat * np.clip(ratio, 1 - c, 1 + c), inside


def surrogate_clip_without_the_max(new, old, rhat, c):
    ratio, _, clipped, inside = _surrogate_terms(new, old, rhat, c)
    return clipped.mean(), np.where(inside, -rhat * ratio, 0.0) / len(rhat)


def surrogate_mask_from_the_ratio_alone(new, old, rhat, c):
    ratio, _, _, inside = _surrogate_terms(new, old, rhat, c)
    loss, _ = sol.ch2.clipped_surrogate(new, old, rhat, c)
    return loss, np.where(inside, -rhat * ratio, 0.0) / len(rhat)


def surrogate_mask_on_the_wrong_side(new, old, rhat, c):
    ratio, _, _, _ = _surrogate_terms(new, old, rhat, c)
    loss, _ = sol.ch2.clipped_surrogate(new, old, rhat, c)
    helps = ((rhat > 0) & (ratio < 1 - c)) | ((rhat < 0) & (ratio > 1 + c))
    return loss, np.where(helps, 0.0, -rhat * ratio) / len(rhat)


def surrogate_grad_wrt_ratio(new, old, rhat, c):
    _, unclipped, clipped, _ = _surrogate_terms(new, old, rhat, c)
    loss, _ = sol.ch2.clipped_surrogate(new, old, rhat, c)
    return loss, np.where(unclipped >= clipped, -rhat, 0.0) / len(rhat)


def surrogate_objective_not_loss(new, old, rhat, c):
    """L^CLIP itself, the objective to climb, with its gradient: the loss's sign flipped."""
    ratio, unclipped, clipped, _ = _surrogate_terms(new, old, rhat, c)
    objective = np.minimum(-unclipped, -clipped)           # min(rhat r, rhat clip(r))
    return objective.mean(), np.where(unclipped >= clipped, rhat * ratio, 0.0) / len(rhat)


def surrogate_loss_sign_alone(new, old, rhat, c):
    loss, grad = sol.ch2.clipped_surrogate(new, old, rhat, c)
    return -loss, grad


def surrogate_gradient_sign_alone(new, old, rhat, c):
    loss, grad = sol.ch2.clipped_surrogate(new, old, rhat, c)
    return loss, -grad


def rhat_std_ddof_1(advantages, lam):
    rhat = advantages @ lam
    return (rhat - rhat.mean()) / (rhat.std(ddof=1) + 1e-8)


def component_std_ddof_1(advantages, lam):
    z = (advantages - advantages.mean(axis=0)) / (advantages.std(axis=0, ddof=1) + 1e-8)
    rhat = z @ lam
    return (rhat - rhat.mean()) / (rhat.std(ddof=1) + 1e-8)


def inverse_score_clipped_at_0_only(r_bar, r_min, r_max):
    return np.maximum((r_max - r_bar) / (r_max - r_min), 0.0)


ENTRY_1, ENTRY_2, ENTRY_3 = (f"docs/errata.md entry {k}" for k in (1, 2, 3))
LITERAL, MINUS_EPS, NO_CLIP = "the literal Eq. 4.5", "the printed -eps", "the missing clip"
QUEUE_ONE_LONG, SOFTMAX = "an off-by-one in the reward queue", "a softmax in place of Eq. 4.7"
NAMED_SLIPS = [  # (checker, a wrong answer, substrings its message must hold)
    ("check_gae", gae_through_a_terminal, ["GAE bootstraps through a terminal"]),
    ("check_gae", gae_truncation_not_bootstrapped, ["a truncated step treated as terminal"]),
    ("check_gae", gae_only_terminated_stops,
     ["you let only terminated stop the recursion; a truncated step ends it too"]),
    ("check_gae", gae_without_done_mask, ["the recursion runs across episode ends"]),
    ("check_gae", gae_without_lambda, ["gae_lambda left out of the recursion"]),
    ("check_zeta_history", zeta_literal_eq_4_5,
     ["case 1 of 7", "zeta[2, 0] is wrong", LITERAL, "previous smoothed value", ENTRY_1]),
    ("check_zeta_history", zeta_unclipped, ["case 2 of 7", NO_CLIP, ENTRY_2]),
    ("check_dylam_update", DyLamLiteralEq45, ["case 1 of 5", LITERAL, ENTRY_1]),
    ("check_dylam_in_the_loop", DyLamLiteralEq45,
     ["case 1 of 3 (the notebook's loop", "iteration 2: weights[0] is wrong", LITERAL, ENTRY_1]),
    ("check_dylam_floor", FloorLiteralEq45, ["case 2 of 5", LITERAL, ENTRY_1]),
    ("check_dynamic_weights", weights_minus_eps,
     ["case 1 of 6 (N=3)", "rel error 0.000161", MINUS_EPS, "+ eps", ENTRY_3, "not rounding"]),
    ("check_dylam_update", DyLamPrintedEps, ["case 1 of 5", MINUS_EPS, ENTRY_3]),
    ("check_dylam_update", DyLamQueueOneLong, ["case 1 of 5", QUEUE_ONE_LONG, "queue_len + 1"]),
    ("check_dylam_in_the_loop", DyLamQueueOneLong, ["case 1 of 3", QUEUE_ONE_LONG, "entry 4"]),
    ("check_dylam_update", DyLamPopsBeforeAppending, ["case 1 of 5", QUEUE_ONE_LONG, "queue_len + 1"]),
    ("check_dylam_in_the_loop", DyLamPopsBeforeAppending, ["case 1 of 3", QUEUE_ONE_LONG]),
    ("check_dylam_update", DyLamSoftmax, ["case 1 of 5", SOFTMAX, "e^zeta_i - 1"]),
    ("check_dylam_in_the_loop", DyLamSoftmax, ["case 1 of 3", SOFTMAX, "e^zeta_i - 1"]),
    ("check_dynamic_weights", weights_softmax, ["case 1 of 6", SOFTMAX, "e^zeta_i - 1"]),
    ("check_dylam_in_the_loop", DyLamPrintedEps,
     ["case 1 of 3", "rel error 4.7e-05", MINUS_EPS, ENTRY_3]),
    ("check_actor_loss_and_grad", actor_gradient_of_plus_q,
     ["case 1 of 6", "actor dW1[0, 0] is wrong", "a sign flip", "Eq. 4.11",
      "dloss/dQ_bj = -lam_j / B"]),
    ("check_actor_loss_and_grad", actor_loss_of_plus_q,
     ["case 1 of 6", "loss is wrong", "a sign flip", "Eq. 4.11"]),
    ("check_critic_loss_and_grad", critic_gradient_of_y_minus_q,
     ["case 1 of 5", "critic dW1[0, 0] is wrong", "a sign flip", "Eq. 4.10",
      "Q minus the target"]),
    ("check_clipped_surrogate", surrogate_clip_without_the_max,
     ["case 1 of 4", "loss is wrong", "the clip without the max", "Eq. 2.14"]),
    ("check_clipped_surrogate", surrogate_wrong_side,  # the min of the negated terms
     ["case 1 of 4", "loss is wrong", "min instead of max", SURROGATE_MIN_MAX, "Eq. 2.14"]),
    ("check_clipped_surrogate", surrogate_mask_from_the_ratio_alone,
     ["case 1 of 4", "grad[0] is wrong", "the clip mask from the ratio alone"]),
    ("check_clipped_surrogate", surrogate_mask_on_the_wrong_side,
     ["case 1 of 4", "grad[0] is wrong", "the clip mask on the wrong side", "Eq. 2.14"]),
    ("check_clipped_surrogate", surrogate_grad_never_zero,
     ["case 1 of 4", "grad[2] is wrong", "the clip mask is missing"]),
    ("check_clipped_surrogate", surrogate_grad_wrt_ratio, ["d r / d new_log_prob = r"]),
    ("check_clipped_surrogate", surrogate_objective_not_loss,
     ["case 1 of 4", "loss is wrong", "a sign flip of the loss", "the objective L^CLIP",
      "-L^CLIP"]),
    ("check_clipped_surrogate", surrogate_loss_sign_alone,
     ["case 1 of 4", "loss is wrong", "a sign flip of the loss alone", "the objective L^CLIP"]),
    ("check_clipped_surrogate", surrogate_gradient_sign_alone,
     ["case 1 of 4", "grad[0] is wrong", "a sign flip of the gradient", "the objective's"]),
    ("check_weight_shift", weight_shift_last_row_minus_first,
     ["case 1 of 5", "change[0] is wrong", "the last row minus the first", "*means*"]),
    ("check_weight_shift", weight_shift_by_halves, ["case 1 of 5", "halves instead of fifths"]),
    # round() agrees with int() on every case but T = 7, where it equals the last row minus
    # the first: it is named as what it is
    ("check_weight_shift", weight_shift_rounded, ["case 3 of 5", "round() instead of int()"]),
    ("check_weighted_advantage", rhat_std_ddof_1,
     ["case 1 of 6 (B=8, N=3)", "rhat[0] is wrong", "ddof", "ddof = 0", "ddof = 1"]),
    ("check_weighted_advantage", rhat_normalised_before_weighting,
     ["case 1 of 6", "the advantages normalised before weighting", NORMALISED_BEFORE_WEIGHTING,
      "jointly", "docs/errata.md entry 7"]),
    ("check_component_advantage", component_std_ddof_1, ["case 1 of 6 (B=8, N=3)", "ddof = 1"]),
    ("check_inverse_score", inverse_score_unclipped, ["case 3 of 5", NO_CLIP, ENTRY_2]),
    ("check_inverse_score", inverse_score_clipped_at_0_only,
     ["case 3 of 5", "zeta[0] is wrong", "clipped at 1 too", ENTRY_2]),
    ("check_dylam_update", DyLamKeepsTheCallersArray,
     ["case 5 of 5 (N=3, E=4, tau=0.8, the caller reuses its returns array)",
      "the missing copy", "store a copy"]),
    ("check_dylam_update", DyLamWithoutClip, ["case 2 of 5", NO_CLIP, ENTRY_2]),
    ("check_dylam_floor", FloorWithoutClip, ["case 1 of 5", NO_CLIP, ENTRY_2]),
    # the loophole: both classes passed the loop checker, whose loop passed each episode in a
    # fresh array and whose ranges [0, 1] the 0-or-1 returns never leave
    ("check_dylam_in_the_loop", DyLamKeepsTheCallersArray,
     ["case 1 of 3 (the notebook's loop", "iteration 0: weights[0] is wrong",
      "the missing copy", "store a copy"]),
    ("check_dylam_in_the_loop", DyLamWithoutClip,
     ["case 3 of 3 (skills (1, 2), E=25", "ranges [0, 0.6] and [0.2, 1], which the returns "
      "pass", "iteration 2: weights[0] is wrong", NO_CLIP, ENTRY_2]),
]


@pytest.mark.parametrize("check, wrong, parts", NAMED_SLIPS,
                         ids=[f"{c}-{w.__name__}" for c, w, _ in NAMED_SLIPS])
def test_a_classic_slip_fails_with_a_message_that_names_it(check, wrong, parts):
    message = failure(check, wrong)
    for part in parts:
        assert part in message, message


def test_the_named_slips_cover_the_issues_list():
    names = " ".join(" ".join(parts) for _, _, parts in NAMED_SLIPS)
    for slip in (LITERAL, MINUS_EPS, "a sign flip", "the clip mask", "ddof", "the missing copy",
                 NO_CLIP, QUEUE_ONE_LONG, SOFTMAX):
        assert slip in names, slip


@pytest.mark.parametrize("check", ["check_dylam_update", "check_dylam_in_the_loop",
                                   "check_dylam_floor"])
def test_the_slip_watch_follows_the_right_class_without_a_slip(check):
    """Fed a right DyLam, no slip's weights agree with it at every update but a slip that
    never shows on these inputs; the check passes, as the reference's does."""
    assert ex.CHECKS[check](sol.SOLUTIONS[check]).startswith(f"{check}: passed on ")


def _plus_1e3(fn):
    def shifted(*args):
        out = fn(*args)
        return tuple(o + 1e-3 for o in out) if isinstance(out, tuple) else out + 1e-3
    return shifted


class DyLamOffBy1e3(sol.ch4.MyDyLam):
    def update(self):
        return super().update() + 1e-3


@pytest.mark.parametrize("check, wrong", [
    ("check_zeta_history", _plus_1e3(sol.ch1.zeta_history)),
    ("check_clipped_surrogate", _plus_1e3(sol.ch2.clipped_surrogate)),
    ("check_smooth_returns", _plus_1e3(sol.ch4.smooth_returns)),
    ("check_inverse_score", _plus_1e3(sol.ch4.inverse_score)),
    ("check_dynamic_weights", _plus_1e3(sol.ch4.dynamic_weights)),
    ("check_weighted_advantage", _plus_1e3(sol.ch4.weighted_advantage)),
    ("check_component_advantage", _plus_1e3(sol.ch4.component_advantage)),
    ("check_dylam_update", DyLamOffBy1e3), ("check_dylam_in_the_loop", DyLamOffBy1e3)])
def test_a_wrong_answer_that_is_no_known_slip_is_given_none(check, wrong):
    message = failure(check, wrong)
    assert "abs error 0.001" in message and "errata" not in message, message
    after = re.sub(r"\(abs error [^)]*\)", "", message.rsplit(" is wrong", 1)[1])
    assert "(" not in after, message  # no slip named after the mismatch


def test_a_sign_flip_is_said_only_when_every_entry_is_flipped():
    from dylam_np.course.exercises.checking import compare_outputs
    expected = np.array([1.0, -2.0, 0.0])
    with pytest.raises(ExerciseError, match="every entry is minus the expected one: a sign flip"):
        compare_outputs("here", ("x",), expected, -expected)
    with pytest.raises(ExerciseError) as info:
        compare_outputs("here", ("x",), expected, np.array([-1.0, -2.0, 0.0]))
    assert "sign flip" not in str(info.value)
    compare_outputs("here", ("x",), np.zeros(2), -np.zeros(2))  # 0 is its own minus: passes


def test_a_slip_that_agrees_with_the_reference_is_never_named():
    """On the tolerance's edge an answer can differ from the reference while matching a variant
    that itself agrees with the reference there; that variant is no slip on this case."""
    from dylam_np.course.exercises.checking import slip_hint
    expected, variant, got = 1.0, 1.0 + 0.9e-8, 1.0 + 1.8e-8
    assert slip_hint(("x",), expected, got, [(variant, "a slip")]) == ""
    assert slip_hint(("x",), expected, 1.5, [(1.5, "a slip")]) == " (a slip)"
