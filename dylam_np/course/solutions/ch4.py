"""Chapter 4's exercises, solved as a student would write them: plain NumPy, a few
lines each, without the library's speed-ups, so that a notebook can show one in a folded
block (``source``). ``SOLUTIONS`` maps each checker's name to its solution."""
import numpy as np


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
    "check_smooth_returns": smooth_returns,
    "check_inverse_score": inverse_score,
    "check_dynamic_weights": dynamic_weights,
    "check_weighted_advantage": weighted_advantage,
    "check_dylam_update": MyDyLam,
}


# ---- ch4 exercises ---------------------------------------------------------------------------
# DyLam in the loop is exercise 5's class, MyDyLam, again; Eqs. 4.10-4.11 with the networks'
# own forward and backward passes (dylam_np.core.nn.MLP), as the notebooks' stubs are written.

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


# ---- ch4 exercises (round 2) ---------------------------------------------------------------
# The lunar preset's two departures from the thesis (Appendix D's exercises): Eq. 4.12 with each component's advantage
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


