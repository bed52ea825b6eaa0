"""One written-out solution per exercise of ``exercises.py``, as a student would write it.

Plain NumPy, a few lines each, without the library's speed-ups, so that a notebook can show
one in a collapsible block (``source("check_gae")``). Each passes its checker
(``tests/test_exercises.py``); ``SOLUTIONS`` maps a checker's name to its solution.
"""
import inspect

import numpy as np


def linear_backward(x, W, grad_out):
    """``y = x W + b``: ``dL/dx = dL/dy W^T``, ``dL/dW = x^T dL/dy``, ``dL/db = sum_b dL/dy``."""
    dx = grad_out @ W.T
    dW = x.T @ grad_out
    db = grad_out.sum(axis=0)
    return dx, dW, db


def tanh_backward(x, grad_out):
    """``d tanh(x) / dx = 1 - tanh(x)^2``, times the gradient arriving from above."""
    y = np.tanh(x)
    return grad_out * (1.0 - y ** 2)


def categorical_log_prob_grad(logits, actions):
    """``log p_a`` by a stable log-softmax, and ``d log p_a / d z_k = 1[k = a] - p_k``."""
    z = logits - logits.max(axis=1, keepdims=True)  # exp of 1000 would overflow
    log_p = z - np.log(np.exp(z).sum(axis=1, keepdims=True))
    rows = np.arange(len(actions))
    grad = -np.exp(log_p)
    grad[rows, actions] += 1.0
    return log_p[rows, actions], grad


def gae(rewards, values, terminated, truncated, gamma, gae_lambda):
    """GAE per component, from the last step backwards; an ended episode stops the sum."""
    advantages = np.zeros_like(rewards)
    next_advantage = np.zeros_like(rewards[0])  # [K, N]
    for t in reversed(range(len(rewards))):
        not_terminated = 1.0 - terminated[t][:, None]  # [K, 1]: shared by the N components
        goes_on = 1.0 - (terminated[t] | truncated[t])[:, None]
        delta = rewards[t] + gamma * values[t + 1] * not_terminated - values[t]
        next_advantage = delta + gamma * gae_lambda * goes_on * next_advantage
        advantages[t] = next_advantage
    return advantages


def clipped_surrogate(new_log_prob, old_log_prob, rhat, clip_coef):
    """``-L^CLIP`` (Eq. 4.13) and its gradient, which is 0 where the clipped term wins."""
    ratio = np.exp(new_log_prob - old_log_prob)
    clipped = np.clip(ratio, 1.0 - clip_coef, 1.0 + clip_coef)
    loss_unclipped = -rhat * ratio
    loss_clipped = -rhat * clipped
    loss = np.maximum(loss_unclipped, loss_clipped).mean()
    # d ratio / d new_log_prob = ratio; the clipped term is flat in new_log_prob
    grad = np.where(loss_unclipped >= loss_clipped, -rhat * ratio, 0.0) / len(rhat)
    return loss, grad


def smooth_returns(r_bar_prev, r_t, tau):
    """Eq. (4.5): keep ``tau`` of the previous smoothed value, take ``1 - tau`` of the new."""
    return tau * r_bar_prev + (1.0 - tau) * r_t


def inverse_score(r_bar, r_min, r_max):
    """Eq. (4.6): 1 at ``R_min`` (nothing learned), 0 at ``R_max`` (mastered), clipped."""
    zeta = (r_max - r_bar) / (r_max - r_min)
    return np.clip(zeta, 0.0, 1.0)


def dynamic_weights(zeta, eps):
    """Eq. (4.7): ``e^zeta - 1`` is 0 for a mastered component, ``e - 1`` for a new one."""
    g = np.exp(zeta) - 1.0
    return g / (g.sum() + eps)


def weighted_advantage(advantages, lam):
    """Eq. (4.12), ``Rhat = sum_i lam_i A_i``, normalised over the batch as PPO does."""
    rhat = advantages @ lam
    return (rhat - rhat.mean()) / (rhat.std() + 1e-8)


def q_values(P, R, gamma, pi):
    """``Q_i = r_i + gamma P V_i`` with ``V_i`` solving ``(I - gamma P_pi) V_i = r_pi,i``."""
    S = P.shape[0]
    r = (P[None] * R).sum(axis=3)  # expected reward r[i, s, a]
    P_pi = (pi[:, :, None] * P).sum(axis=1)  # P_pi[s, s'] = sum_a pi(a|s) P[s, a, s']
    r_pi = (pi[None] * r).sum(axis=2)  # r_pi[i, s]
    V = np.linalg.solve(np.eye(S) - gamma * P_pi, r_pi.T).T  # [N, S]
    return r + gamma * np.einsum("sat,it->isa", P, V)


class MyDyLam:
    """DyLam, Eqs. (4.5)-(4.7): weights from a queue of the last ``queue_len`` returns."""

    def __init__(self, r_min, r_max, queue_len, tau, eps):
        self.r_min = np.array(r_min, dtype=float)
        self.r_max = np.array(r_max, dtype=float)
        self.queue_len, self.tau, self.eps = queue_len, tau, eps
        self.queue = []
        self.r_bar = None
        self.weights = np.full(len(self.r_min), 1.0 / len(self.r_min))

    def add_episode(self, returns):
        self.queue.append(np.array(returns, dtype=float))  # a copy: the caller may reuse it
        if len(self.queue) > self.queue_len:
            self.queue.pop(0)

    def update(self):
        if len(self.queue) == self.queue_len:
            r_t = np.mean(self.queue, axis=0)
            self.r_bar = r_t if self.r_bar is None else smooth_returns(self.r_bar, r_t, self.tau)
            zeta = inverse_score(self.r_bar, self.r_min, self.r_max)
            self.weights = dynamic_weights(zeta, self.eps)
        return self.weights.copy()


SOLUTIONS = {
    "check_linear_backward": linear_backward,
    "check_tanh_backward": tanh_backward,
    "check_categorical_log_prob_grad": categorical_log_prob_grad,
    "check_gae": gae,
    "check_clipped_surrogate": clipped_surrogate,
    "check_smooth_returns": smooth_returns,
    "check_inverse_score": inverse_score,
    "check_dynamic_weights": dynamic_weights,
    "check_weighted_advantage": weighted_advantage,
    "check_q_decomposition": q_values,
    "check_dylam_update": MyDyLam,
}


def source(check):
    """The source text of the solution to ``check`` (a checker's name), for a notebook."""
    return inspect.getsource(SOLUTIONS[check])


# ---- ch1 exercises

def skill_gradient_norms(lengths, n_actions, gamma):
    """``|grad J_i|`` at the uniform policy: ``J_i = gamma^t_i prod_j pi(0|s_ij)``, so at each of
    skill i's L_i "on" states ``dJ_i / d theta[s, b] = J_i (1[b = 0] - 1/A)``, whose squares sum
    to ``J_i^2 (A - 1) / A``; no other state moves J_i."""
    lengths = np.array(lengths)
    A = n_actions
    t = np.cumsum(lengths) - 1  # the step at which skill i pays
    J = gamma ** t * (1.0 / A) ** lengths  # every decision right, with probability 1/A each
    return J * np.sqrt(lengths * (A - 1) / A)


def simplex_grid(n, n_components):
    """Every ``(k_1, ..., k_N) / n`` with integers ``k_i >= 0`` summing to ``n``: choose the
    first count k, then share the ``n - k`` left among the other ``N - 1``, recursively."""
    def counts(total, N):
        if N == 1:
            return [[total]]
        return [[k] + rest for k in range(total + 1) for rest in counts(total - k, N - 1)]
    return np.array(counts(n, n_components), dtype=float) / n


SOLUTIONS.update({
    "check_skill_gradient_norms": skill_gradient_norms,
    "check_simplex_grid": simplex_grid,
})


# ---- ch3 exercises

def potential_shaping(mdp, potential):
    """``F[s, a, s'] = gamma Phi(s') - Phi(s)`` for every action; 0 out of a terminal state."""
    S, A = mdp.n_states, mdp.n_actions
    F = np.zeros((S, A, S))
    for s in range(S):
        for a in range(A):
            F[s, a] = mdp.gamma * potential - potential[s]
    if mdp.terminal is not None:
        F[mdp.terminal] = 0.0
    return F


def greedy_path(mdp, Q, start, max_len):
    """Follow argmax_a Q(s, a) to its one successor; stop at a terminal state or after max_len."""
    path = [start]
    s = start
    for _ in range(max_len):
        if mdp.terminal is not None and mdp.terminal[s]:
            break
        a = np.argmax(Q[s])
        s = int(np.argmax(mdp.P[s, a]))  # the successor: P[s, a] is 1 there, 0 elsewhere
        path.append(s)
    return path


SOLUTIONS.update({
    "check_potential_shaping": potential_shaping,
    "check_greedy_path": greedy_path,
})


# ---- ch7 exercises

def interquartile_mean(scores):
    """The mean of the middle half: sort, drop ``int(0.25 n)`` scores at each end, average."""
    s = np.sort(scores)  # a sorted copy: the caller's array keeps its order
    cut = int(0.25 * len(s))
    return s[cut:len(s) - cut].mean()


def iqm_bootstrap_ci(scores, reps, confidence, seed):
    """The IQM of all tasks' runs pooled, with a percentile interval from ``reps``
    stratified bootstrap replicates: each resamples every task's runs within the task."""
    rng = np.random.default_rng(seed)
    tasks = [np.asarray(runs, dtype=float) for runs in scores.values()]
    # per task, in order: row r of `resampled` is that task's runs drawn for replicate r
    resampled = [runs[rng.integers(0, len(runs), size=(reps, len(runs)))] for runs in tasks]
    replicates = [interquartile_mean(np.concatenate([task[r] for task in resampled]))
                  for r in range(reps)]
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(replicates, [alpha, 1.0 - alpha])
    return interquartile_mean(np.concatenate(tasks)), low, high


def probability_of_improvement(x, y):
    """``P(X > Y) + P(X = Y) / 2`` over every pair of a run of X and a run of Y."""
    higher = x[:, None] > y[None, :]  # [n_x, n_y]: every pair
    tied = x[:, None] == y[None, :]
    return higher.mean() + 0.5 * tied.mean()


SOLUTIONS.update({
    "check_iqm": interquartile_mean,
    "check_iqm_bootstrap_ci": iqm_bootstrap_ci,
    "check_probability_of_improvement": probability_of_improvement,
})


# ---- ch4 exercises ---------------------------------------------------------------------------
# DyLam in the loop is exercise 5's class, MyDyLam, again; Eqs. 4.10-4.11 with the networks'
# own forward and backward passes (dylam_np.nn.MLP), as the notebooks' stubs are written.

def ddpg_critic_loss_and_grad(critic, critic_target, actor_target, batch, gamma):
    """Eq. (4.10) for the N heads at once: targets from the target networks, no bootstrap from
    a terminal state; the loss is the mean of the N losses ``L_j``; ``dL/dw`` in the critic."""
    next_obs = batch["next_obs"]
    q_next = critic_target.forward(np.concatenate([next_obs, actor_target.forward(next_obs)], 1))
    y = batch["reward"] + gamma * (1.0 - batch["terminated"])[:, None] * q_next  # [B, N]
    q = critic.forward(np.concatenate([batch["obs"], batch["action"]], axis=1))
    diff = q - y
    critic.zero_grad()  # the gradients of the last step are still there
    critic.backward(2.0 * diff / diff.size)  # d/dQ_bj of mean_bj (Q_bj - y_bj)^2; y is fixed
    return float(np.mean(diff ** 2))


def ddpg_actor_loss_and_grad(actor, critic, obs, lam):
    """Eq. (4.11): the actor climbs ``sum_j lam_j Q_j(s, mu(s))``, so its loss is minus the
    batch mean; the chain rule goes back through the critic without training it."""
    action = actor.forward(obs)
    q = critic.forward(np.concatenate([obs, action], axis=1))  # [B, N]
    B = len(obs)
    grad_q = np.tile(-lam / B, (B, 1))  # dL/dQ_bj = -lam_j / B
    grad_input = critic.backward(grad_q, param_grads=False)  # dL/d(s, a); the critic is left alone
    actor.zero_grad()
    actor.backward(grad_input[:, obs.shape[1]:])  # dL/da, through mu(s) to dL/dtheta
    return float(-np.mean(q @ lam))


SOLUTIONS.update({
    "check_dylam_in_the_loop": MyDyLam,
    "check_critic_loss_and_grad": ddpg_critic_loss_and_grad,
    "check_actor_loss_and_grad": ddpg_actor_loss_and_grad,
})


# ---- ch7 exercises (round 2)
# Chapter 7's two rivals of DyLam: Dynamic Weight Average and one step of the Lagrange
# multipliers, from what dylam_np/weighting/rivals.py's classes read.

def dwa_weights(returns, r_min, r_max, temperature, delta):
    """Dynamic Weight Average: the ratio of each component's loss (its inverse score, floored
    at ``delta``) in the recent window to the earlier one, through a softmax at ``temperature``."""
    E = len(returns) // 2
    earlier, recent = returns[:E].mean(axis=0), returns[E:].mean(axis=0)
    loss_earlier = np.maximum(np.clip((r_max - earlier) / (r_max - r_min), 0.0, 1.0), delta)
    loss_recent = np.maximum(np.clip((r_max - recent) / (r_max - r_min), 0.0, 1.0), delta)
    z = loss_recent / loss_earlier / temperature
    e = np.exp(z - z.max())  # minus the largest: exp of 2000 would overflow
    return e / e.sum()


def lagrangian_update(mu, mean_return, r_min, r_max, lr):
    """One step of projected gradient ascent on each component's shortfall from ``R_max``,
    in units of its range; the weights are the multipliers normalised to sum 1."""
    shortfall = (r_max - mean_return) / (r_max - r_min)
    mu = np.maximum(0.0, mu + lr * shortfall)  # a new array: the caller's mu is left alone
    total = mu.sum()
    weights = mu / total if total > 0 else np.full(len(mu), 1.0 / len(mu))
    return mu, weights


SOLUTIONS.update({
    "check_dwa_weights": dwa_weights,
    "check_lagrangian_update": lagrangian_update,
})


# ---- ch4 exercises (round 2) ---------------------------------------------------------------
# The lunar preset's two departures from the thesis: Eq. 4.12 with each component's advantage
# standardised first (adv_norm="component"), and a floor under DyLam's weights.

def component_advantage(advantages, lam):
    """Eq. (4.12) as the lunar preset trains on it: each ``A_i`` standardised over the batch
    first, so that ``lam_i`` is component i's share of ``Rhat`` whatever the spread of its
    advantage; then ``Rhat`` normalised over the batch, as PPO normalises its advantage."""
    z = (advantages - advantages.mean(axis=0)) / (advantages.std(axis=0) + 1e-8)  # [B, N]
    rhat = z @ lam
    return (rhat - rhat.mean()) / (rhat.std() + 1e-8)


class MyFlooredDyLam(MyDyLam):
    """DyLam with a floor: once the queue is full, ``(1 - N floor) lam + floor``, so every
    weight is at least ``floor`` and the weights keep their order."""

    def __init__(self, r_min, r_max, queue_len, tau, eps, floor):
        super().__init__(r_min, r_max, queue_len, tau, eps)
        self.floor = floor

    def update(self):
        lam = super().update()  # Eq. 4.7's weights, or the uniform ones before the queue is full
        if len(self.queue) < self.queue_len:
            return lam
        return (1.0 - len(lam) * self.floor) * lam + self.floor


SOLUTIONS.update({
    "check_component_advantage": component_advantage,
    "check_dylam_floor": MyFlooredDyLam,
})


# ---- ch1 exercises (round 2)
# Chapter 1's exercises 3 and 4: the chapter's score, and the inverse scores behind DyLam's
# weights rebuilt from the episodes it was fed (Eqs. 4.5 and 4.6, in a loop).

def first_both_mastered(successes, level=0.9):
    """The first row in which every skill's success is at ``level`` or above; None if none."""
    for k, row in enumerate(successes):
        if np.all(row >= level):
            return k
    return None


def zeta_history(sampled_returns, r_min, r_max, tau):
    """Per iteration: the queue's mean, Eq. 4.5's smoothing (from the first mean on), Eq.
    4.6's inverse score clipped to [0, 1]."""
    zeta = []
    r_bar = None
    for episodes in sampled_returns:  # [E, N]: the queue holds this iteration's episodes
        r_t = episodes.mean(axis=0)
        if r_bar is None:
            r_bar = r_t  # the first smoothed return is the first mean
        else:
            r_bar = r_t + tau * (r_bar - r_t)  # Eq. 4.5
        zeta.append(np.clip((r_max - r_bar) / (r_max - r_min), 0.0, 1.0))  # Eq. 4.6
    return np.array(zeta)


SOLUTIONS.update({
    "check_first_both_mastered": first_both_mastered,
    "check_zeta_history": zeta_history,
})


# ---- ch5 exercises (round 2)

def lunar_rewards(obs, actions, terminated, landed):
    """Section 5.1.2's ten components per step: nine potential differences, then Land."""
    def potential(o, side_on, main_on):
        x, y, vx, vy, angle, _omega, leg_left, leg_right = o
        return np.array([-abs(x), -abs(y), -abs(vx), -abs(vy), -abs(angle),
                         -side_on, -main_on, leg_left, leg_right])

    T = len(actions)
    rewards = np.zeros((T, 10))
    phi_prev = potential(obs[0], 0.0, 0.0)  # at reset no engine has fired yet
    for t in range(T):
        side_on = 1.0 if actions[t] in (1, 3) else 0.0
        main_on = 1.0 if actions[t] == 2 else 0.0
        phi = potential(obs[t + 1], side_on, main_on)
        rewards[t, :9] = phi - phi_prev
        phi_prev = phi
    if terminated:  # Land pays on the last step only, and not when time runs out
        rewards[T - 1, 9] = 1.0 if landed else -1.0
    return rewards


def first_reach(steps, returns, target, window):
    """The step of the first episode whose last ``window`` episodes average ``>= target``."""
    for k in range(window - 1, len(returns)):  # only full windows count
        if np.mean(returns[k - window + 1:k + 1]) >= target:
            return steps[k]
    return None


def rescaled_tau(tau, thesis_run, run):
    """Each run's gradient steps (one DyLam update each), then ``1 - tau`` scaled so that the
    time constant ``1 / (1 - tau)`` is the same share of either run."""
    def gradient_steps(r):
        return (r["total_steps"] - r["learning_starts"]) // r["env_steps_per_update"]

    updates, run_updates = gradient_steps(thesis_run), gradient_steps(run)
    return updates, run_updates, 1.0 - (1.0 - tau) * updates / run_updates


SOLUTIONS.update({
    "check_lunar_rewards": lunar_rewards,
    "check_first_reach": first_reach,
    "check_rescaled_tau": rescaled_tau,
})


# ---- ch6 exercises (round 2)

class MyRangesFromData(MyDyLam):
    """DyLam whose range of each component widens to the smallest and the largest queue
    mean seen so far, never narrower than ``min_width``; without the designer's range it
    starts from the first full queue."""

    def __init__(self, n, r_min, r_max, min_width, queue_len, tau, eps):
        from_data = r_min is None
        super().__init__(np.zeros(n) if from_data else r_min,
                         np.ones(n) if from_data else r_max, queue_len, tau, eps)
        if from_data:  # nothing seen yet: the first full queue sets the range
            self.r_min, self.r_max = np.full(n, np.inf), np.full(n, -np.inf)
        self.min_width = min_width

    def update(self):
        if len(self.queue) == self.queue_len:  # widen first: the update uses this range
            r_t = np.mean(self.queue, axis=0)
            self.r_min = np.minimum(self.r_min, r_t)
            self.r_max = np.maximum(np.maximum(self.r_max, r_t), self.r_min + self.min_width)
        return super().update()


SOLUTIONS.update({"check_ranges_from_data": MyRangesFromData})
