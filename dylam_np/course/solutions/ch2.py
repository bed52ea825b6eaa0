"""Chapter 2's exercises, solved as a student would write them: plain NumPy, a few
lines each, without the library's speed-ups, so that a notebook can show one in a folded
block (``source``). ``SOLUTIONS`` maps each checker's name to its solution."""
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


def q_values(P, R, gamma, pi):
    """``Q_i = r_i + gamma P V_i`` with ``V_i`` solving ``(I - gamma P_pi) V_i = r_pi,i``."""
    S = P.shape[0]
    r = (P[None] * R).sum(axis=3)  # expected reward r[i, s, a]
    P_pi = (pi[:, :, None] * P).sum(axis=1)  # P_pi[s, s'] = sum_a pi(a|s) P[s, a, s']
    r_pi = (pi[None] * r).sum(axis=2)  # r_pi[i, s]
    V = np.linalg.solve(np.eye(S) - gamma * P_pi, r_pi.T).T  # [N, S]
    return r + gamma * np.einsum("sat,it->isa", P, V)


SOLUTIONS = {
    "check_linear_backward": linear_backward,
    "check_tanh_backward": tanh_backward,
    "check_categorical_log_prob_grad": categorical_log_prob_grad,
    "check_gae": gae,
    "check_clipped_surrogate": clipped_surrogate,
    "check_q_decomposition": q_values,
}
