"""Worked answers to the open exercises of ``notebooks/ch4_proposed_method.ipynb``.

Read this once you have tried the exercises: it gives them away. One function per exercise;
each runs the experiment its answer describes, prints every number the answer quotes and
asserts what the answer claims, so that the notebook's folded answer is followed by one line,
``ch4.exercise_k(...)``, whose output backs it. Exercises 1 and 3 rerun the notebook's
*DyLam in the loop* (``LOOP`` on ``skills()``, seed 0) with other settings; 2 takes the
notebook's gap study and its prediction; 4 the notebook's toy minibatch. (What E and tau, and a
range set too low, do to the loop are Chapter 1's exercises 3 and 4 and Chapter 6.)
"""
from functools import lru_cache

import numpy as np

from ..ch4 import first_reaching, make_lunar_agent
from ...theory import dylam_gap_study, skills_mdp, weighted_policy_ascent
from ...weighting import DyLam, StaticWeights, inverse_score

#: The loop of the notebook's "DyLam in the loop": 400 iterations of Eq. 2.7 ascent with step
#: 3 on Theorem 4.1.1's exact gradient, 10 sampled episodes per iteration into the weighting.
LOOP = dict(n_iterations=400, step_size=3.0, n_episodes=10)
SEED = 0


@lru_cache(maxsize=None)
def skills():
    """The notebook's three skills: chains of 1, 3 and 6 decisions among 3 actions."""
    return skills_mdp((1, 3, 6), n_actions=3, gamma=0.99)


@lru_cache(maxsize=None)
def dylam_loop(queue_len=10, tau=0.9, r_max=(1.0, 1.0, 1.0), seed=SEED):
    """The loop with ``DyLam(0, r_max, queue_len, tau)``; the defaults are the notebook's."""
    return weighted_policy_ascent(skills(), DyLam([0.0] * 3, list(r_max), queue_len=queue_len, tau=tau),
                                  seed=seed, **LOOP)


# ---- exercise 1 -----------------------------------------------------------------------------

def exercise_1():
    """A negative static weight on the hard skill: the agent unlearns it. DyLam cannot give a
    negative weight: every weight of the notebook's DyLam loop, and of three variants of it (E = 1,
    tau = 0; E = 50, tau = 0.99; the easy skill's range set too low), is at least 0."""
    negative = weighted_policy_ascent(skills(), StaticWeights([0.5, 0.5, -0.5]), seed=SEED, **LOOP)
    print("success probabilities at the start:", negative.expected_returns[0],
          " after 400 iterations:", negative.expected_returns[-1])
    g_range = np.expm1(np.array([0.0, 1.0]))                   # e^zeta - 1 at the two ends of [0, 1]
    loops = [dylam_loop(), dylam_loop(1, 0.0), dylam_loop(50, 0.99), dylam_loop(r_max=(0.5, 1.0, 1.0))]
    smallest = min(run.lam.min() for run in loops)
    print(f"e^zeta - 1 for zeta in [0, 1]: from {g_range[0]:g} to {g_range[1]:.4f}; the smallest DyLam "
          f"weight in the notebook's loop and three variants of it: {smallest:g}")
    assert negative.expected_returns[-1, 2] < negative.expected_returns[0, 2] / 4   # unlearned
    assert smallest >= 0
    return negative


# ---- exercise 2 -----------------------------------------------------------------------------

def exercise_2(study, predicted, theta):
    """How precise is the study of Theorem 4.2.1? The tau = 0.98 column again, with 16
    streams of 2,000 updates instead of 4 of 300: it moves to within 10% of the prediction.
    ``study``, ``predicted`` and ``theta`` are the notebook's (the fixed policy's logits)."""
    longer = dylam_gap_study(theta=theta, queue_lens=study.queue_lens, taus=(0.98,), n_updates=2000,
                             n_seeds=16, burn_in=300, seed=SEED)
    column = list(study.taus).index(0.98)
    before, after = study.mean_gap[:, column] / predicted[:, column], longer.mean_gap[:, 0] / predicted[:, column]
    print("measured / predicted gap at tau = 0.98, rows E = " + ", ".join(map(str, study.queue_lens))
          + ":  4 x 300 updates", before.round(2), "  16 x 2,000 updates", after.round(2))
    corr = 1 / (1 - 0.98)                                       # updates over which R-bar stays correlated
    print(f"independent values of R-bar: about {4 * 300 / corr:.0f} in 4 x 300 updates, "
          f"{16 * 2000 / corr:.0f} in 16 x 2,000")
    assert np.all(np.abs(after - 1) < np.abs(before - 1)) and np.all(np.abs(after - 1) < 0.1)
    return after


# ---- exercise 3 -----------------------------------------------------------------------------

class PrintedEpsDyLam(DyLam):
    """DyLam with Eq. 4.7 as printed, ``- eps`` in the denominator; records each denominator."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.denominators = []

    def update(self):
        super().update()
        if self.r_bar is not None:
            g = np.expm1(inverse_score(self.r_bar, self.r_min, self.r_max))
            self.denominators.append(g.sum() - self.eps)
            self.weights = g / (g.sum() - self.eps)
        return self.weights.copy()


def exercise_3():
    """The printed ``- eps`` in the loop: nothing changes, because the denominator stays far
    above eps (each skill still fails now and then)."""
    printed = PrintedEpsDyLam([0.0] * 3, [1.0] * 3, queue_len=10, tau=0.9, keep_history=False)
    typo = weighted_policy_ascent(skills(), printed, seed=SEED, **LOOP)
    mastered = first_reaching(dylam_loop().expected_returns)
    smallest = min(printed.denominators)
    print(f"with - eps the skills reach 0.9 at iterations {first_reaching(typo.expected_returns)} (with + eps "
          f"{mastered}); the smallest denominator over the run is {smallest:.4f}, "
          f"{smallest / printed.eps:.0f} times eps = {printed.eps:g}")
    inflation = max((d + 2 * printed.eps) / d for d in printed.denominators) - 1   # (g + eps) / (g - eps) - 1
    print(f"so - eps makes a weight at most {inflation:.1%} larger than + eps does on the same smoothed "
          f"returns; the lowest weight with - eps is {typo.lam.min():.4f}")
    assert smallest > 10 * printed.eps and typo.lam.min() >= 0
    assert list(first_reaching(typo.expected_returns)) == list(mastered)
    return typo


# ---- exercise 4 -----------------------------------------------------------------------------

def exercise_4(mb, mb1, lam10, seed=SEED):
    """The N = 10 against N = 1 check with ``adv_norm="joint"``: the policy losses and the
    actor gradients differ, though the two Rhat are perfectly correlated. ``mb``, ``mb1`` and
    ``lam10`` are the notebook's toy minibatch and weights."""
    from ...core.ppo import PPOConfig, weighted_advantage
    joint = PPOConfig(num_envs=2, num_steps=64, adv_norm="joint")
    joint10 = make_lunar_agent(10, StaticWeights(lam10), joint, seed=seed)
    joint1 = make_lunar_agent(1, StaticWeights([1.0]), joint, scalar=True, seed=seed)
    loss10 = joint10.loss_and_grads(mb, lam10)["policy_loss"]
    loss1 = joint1.loss_and_grads(mb1, np.array([1.0]))["policy_loss"]
    grad_gap = max(np.abs(a - b).max() for a, b in zip(joint10.actor.grads(), joint1.actor.grads()))
    for agent in (joint10, joint1):
        agent.envs.close()
    rhat10 = weighted_advantage(mb["advantages"], lam10, "joint")
    rhat1 = weighted_advantage(mb1["advantages"], np.array([1.0]), "joint")
    print(f"joint normalisation: policy loss {loss10:.6f} (N = 10) against {loss1:.6f} (N = 1), actor "
          f"gradients apart by up to {grad_gap:.2e}")
    mean1 = round(rhat1.mean(), 3) + 0.0  # + 0.0: no "-0.000" from a mean of round-off size
    print(f"Rhat, N = 10: mean {rhat10.mean():.3f}, std {rhat10.std():.3f};  N = 1: mean {mean1:.3f}, "
          f"std {rhat1.std():.3f};  correlation {np.corrcoef(rhat10, rhat1)[0, 1]:.4f}; of opposite sign in "
          f"{np.mean(np.sign(rhat10) != np.sign(rhat1)):.0%} of the samples")
    assert loss10 != loss1 and grad_gap > 1e-6
    return loss10, loss1
