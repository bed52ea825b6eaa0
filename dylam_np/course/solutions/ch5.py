"""Chapter 5's exercises, solved as a student would write them: plain NumPy, a few
lines each, without the library's speed-ups, so that a notebook can show one in a folded
block (``source``). ``SOLUTIONS`` maps each checker's name to its solution."""
import numpy as np


SOLUTIONS = {}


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


def weight_shift(lam):
    """Each weight's mean over the last fifth of the rows minus its mean over the first fifth."""
    n = len(lam)
    early = lam[:int(0.2 * n)].mean(axis=0)
    late = lam[int(0.8 * n):].mean(axis=0)
    return late - early


SOLUTIONS.update({
    "check_lunar_rewards": lunar_rewards,
    "check_first_reach": first_reach,
    "check_rescaled_tau": rescaled_tau,
    "check_weight_shift": weight_shift,
})


