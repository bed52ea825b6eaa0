"""Worked answers to Chapter 7's open exercises (notebooks/ch7_dylam_against_its_rivals.ipynb).

Each function runs the rivals' own classes (``dylam_np.weighting``) on made-up streams of
episodes, prints the numbers the folded answer quotes and asserts its claims. Read them once
you have tried the exercises: they give the answers away.
"""
import numpy as np

from ..ch7 import TOY_FINAL, toy_returns
from ...weighting import DyLam, DynamicWeightAverage, LagrangianWeights

#: Exercise 1's stream: ten components on [-1, 1], nine shaping terms whose mean inverse score
#: is ``SHAPING_ZETA`` with per-episode noise ``NOISE``, and Land (the last) stuck at R_min.
SHAPING_ZETA, NOISE, N_COMPONENTS, QUEUE_LEN = 0.1, 0.3, 10, 10
TEMPERATURES = (10.0, 2.0, 0.5, 0.1)


def land_share(temperature, episodes=2000, seed=0):
    """Land's mean weight under ``DynamicWeightAverage(temperature)`` over exercise 1's
    stream, from the first full pair of windows on."""
    rng = np.random.default_rng(seed)
    n = N_COMPONENTS
    dwa = DynamicWeightAverage(-np.ones(n), np.ones(n), queue_len=QUEUE_LEN,
                               temperature=temperature)
    shares = []
    for k in range(episodes):
        shaping = 1.0 - 2.0 * SHAPING_ZETA + NOISE * rng.standard_normal(n - 1)
        dwa.add_episode(np.append(shaping, -1.0))
        weights = dwa.update()
        if k + 1 >= 2 * QUEUE_LEN:
            shares.append(weights[-1])
    return float(np.mean(shares))


def exercise_1():
    """DWA's temperature: Land's mean weight is below 1/N at every temperature, lower the
    sharper the softmax; as T grows the weights tend to 1/N, the uniform arm."""
    shares = {T: land_share(T) for T in TEMPERATURES}
    print(f"nine shaping terms at a mean inverse score of {SHAPING_ZETA}, noise {NOISE} per "
          f"episode; Land stuck at R_min; E = {QUEUE_LEN}")
    for T, share in shares.items():
        print(f"T = {T:>4}: Land's mean weight {share:.3f}  (uniform: {1 / N_COMPONENTS:.3f})")
    huge = land_share(1e6, episodes=200)
    print(f"T = 1e6: Land's mean weight {huge:.4f}, the uniform arm's 1/N")
    values = list(shares.values())
    assert all(s < 1 / N_COMPONENTS for s in values)
    assert all(a > b for a, b in zip(values, values[1:]))  # sharper softmax, less for Land
    assert abs(huge - 1 / N_COMPONENTS) < 1e-4
    # Jensen: a ratio of two noisy window means is above 1 on average, and exp is convex
    rng = np.random.default_rng(1)
    zeta = np.clip(SHAPING_ZETA + NOISE / 2 / np.sqrt(QUEUE_LEN) * rng.standard_normal((2, 100_000)),
                   1e-3, 1.0)
    ratio = zeta[1] / zeta[0]
    print(f"a shaping term's ratio L(recent) / L(earlier): mean {ratio.mean():.2f}, "
          f"median {np.median(ratio):.2f}; Land's is exactly 1")
    assert ratio.mean() > 1.0
    return shares


def exercise_2(level=0.05, max_episodes=5000):
    """The multipliers' memory: in section 1's stream the first component is mastered by
    episode 30, yet its multiplier stays where it was, so its weight falls only as the other
    multipliers grow, like 1 / t; DyLam's falls to 0 at once."""
    returns = toy_returns()
    episodes, n = returns.shape
    lagrangian = LagrangianWeights([0.0] * n, [1.0] * n, queue_len=5, lr=0.05)
    dylam = DyLam([0.0] * n, [1.0] * n, queue_len=5, tau=0.0)
    mu = {}
    for k, r in enumerate(returns, 1):
        for m in (lagrangian, dylam):
            m.add_episode(r)
        weights, dylam_weights = lagrangian.update(), dylam.update()
        if k in (30, episodes):
            mu[k] = lagrangian.mu.copy()
    print(f"multipliers after episode 30: {mu[30].round(3)}; after episode {episodes}: "
          f"{mu[episodes].round(3)}")
    print(f"episode {episodes}: the first component's weight {weights[0]:.3f} (Lagrangian), "
          f"{dylam_weights[0]:.3f} (DyLam)")
    # the prediction: mu_1 frozen, the others growing by lr * (their shortfalls) per update
    final_level = np.array(TOY_FINAL)  # where each component ends
    growth = lagrangian.lr * (1.0 - final_level[1:]).sum()
    c, others = mu[episodes][0], mu[episodes][1:].sum()
    print(f"the other two shortfalls: {(1.0 - final_level[1:]).round(1)}, so their multipliers grow "
          f"by {growth:.3f} per update in all, and mu_1 / sum(mu) falls like 1 / t")
    predicted = episodes + int(np.ceil((c / level - c - others) / growth))
    rng = np.random.default_rng(1)
    k = episodes
    while weights[0] >= level and k < max_episodes:
        lagrangian.add_episode(final_level + rng.normal(scale=0.03, size=n))
        weights, k = lagrangian.update(), k + 1
    print(f"continued at its final levels {final_level}, the first component's weight falls "
          f"below {level} at episode {k}; frozen mu_1 predicts episode {predicted}")
    assert abs(mu[episodes][0] - mu[30][0]) < 0.05 and weights[0] < level
    assert dylam_weights[0] < 0.01 and abs(k - predicted) < 0.15 * predicted
    return {"mu": mu, "episode": k, "predicted": predicted}
