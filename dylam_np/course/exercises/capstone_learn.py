"""The capstone's stage 3: PPO's update epochs and its learning-rate schedule, written by the student.

The student writes ``learn(agent, data, lam, update) -> {name: mean}``, what ``PPO.learn`` does
with a rollout (``config.update_epochs`` passes, each over a fresh permutation of the rows drawn
from ``agent.batch_rng``, cut into ``config.num_minibatches`` parts as ``np.array_split`` cuts
them, a part of fewer than 2 rows skipped, ``update`` called on each other part, the mean of each
of its five numbers returned), and ``anneal_lr(agent)``, the line ``PPO.iterate`` runs before each
rollout. ``check_ppo_learn`` and ``check_lr_annealing`` compare them with the library's bit for
bit and name the slip (``LEARN_SLIPS``, ``ANNEAL_SLIPS``). Stages 1 and 2 are ``capstone.py`` and
``capstone_update.py``.
"""
import numpy as np

from ...core.blas import one_blas_thread
from ...core.buffers import gae
from .capstone import make_capstone_agent, number, same
from .capstone_update import UPDATE_NAMES, reference_update
from .checking import REFERENCES, ExerciseError

#: Each classic slip of stage 3's epochs -> what the checker says about it.
LEARN_SLIPS = {
    "one_permutation": "one permutation for all epochs: draw a fresh agent.batch_rng.permutation(m) "
                       "at the start of every epoch, so that each epoch cuts the rows differently",
    "no_shuffle": "the rows are not shuffled: each epoch visits them in the order of a fresh "
                  "permutation from agent.batch_rng",
    "other_rng": "the permutation is not drawn from agent.batch_rng (it did not advance): the run "
                 "is seeded through the agent's generators, one per purpose",
    "kept_tiny": "a minibatch of fewer than 2 rows was kept: PPO.learn skips such a part (its "
                 "advantage cannot be normalised: the std of one number is 0)",
    "ceil_size": "the minibatches are cut with a fixed size ceil(m / num_minibatches): cut the "
                 "permutation as np.array_split(order, num_minibatches) does, the first m % "
                 "num_minibatches parts one row longer than the rest",
    "floor_size": "the minibatches are cut with a fixed size m // num_minibatches and the rows left "
                  "over dropped: np.array_split keeps every row, the first m % num_minibatches "
                  "parts one row longer",
    "epochs_plus_one": "one epoch too many: config.update_epochs passes over the rollout, no more",
    "epochs_minus_one": "one epoch too few: config.update_epochs passes over the rollout",
    "lr_per_minibatch": "learn changed agent.optimizer.lr: the rate is annealed once per "
                        "iteration, before the rollout (anneal_lr), not per minibatch inside learn",
    "summed": "the values returned are sums over the minibatches: return each one's mean over "
              "the minibatches that were updated",
    "last_only": "the values returned are the last minibatch's: return each one's mean over all "
                 "the minibatches that were updated",
}

#: Each classic slip of the learning-rate schedule -> what the checker says about it.
ANNEAL_SLIPS = {
    "off": "the rate was not annealed: with config.anneal_lr on, set agent.optimizer.lr = "
           "learning_rate * (1 - global_step / total_steps) before each rollout",
    "ignores_config": "the rate was annealed though config.anneal_lr is off: then it stays put",
    "rising": "the fraction is upside down: the rate falls from learning_rate at step 0 to 0 at "
              "total_steps, learning_rate * (1 - global_step / total_steps)",
    "no_floor": "the rate went negative: past total_steps it stays at 0, "
                "max(1 - global_step / total_steps, 0)",
    "compounded": "the rate was multiplied into the current one: the schedule starts from "
                  "config.learning_rate every time, not from agent.optimizer.lr",
    "after_rollout": "the fraction counts the rollout about to run: it is global_step before the "
                     "rollout, the steps done so far",
}


def reference_learn(agent, data, lam, update):
    """The library's epochs in the student's signature: ``PPO.learn``, its minibatch update
    replaced by ``update`` when that is not the library's own; returns the five means."""
    if update is reference_update:
        out = agent.learn(data, lam)
        return {k: out[k] for k in UPDATE_NAMES} if out else {}
    # another update: PPO.learn's loop as it is written, update in place of its minibatch step
    cfg, m = agent.config, len(data["actions"])
    edges = np.cumsum([0] + [len(p) for p in np.array_split(np.arange(m), cfg.num_minibatches)])
    sums, count = {}, 0
    for _ in range(cfg.update_epochs):
        order = agent.batch_rng.permutation(m)
        shuffled = {k: v[order] for k, v in data.items()}
        for lo, hi in zip(edges[:-1], edges[1:]):
            if hi - lo < 2:
                continue
            out = update(agent, {k: v[lo:hi] for k, v in shuffled.items()}, lam)
            for k, v in zip(UPDATE_NAMES, out):
                sums[k] = sums.get(k, 0.0) + float(v)
            count += 1
    return {k: v / max(count, 1) for k, v in sums.items()}


def reference_anneal(agent):
    """The first line of ``PPO.iterate``."""
    cfg = agent.config
    if cfg.anneal_lr:
        agent.optimizer.lr = cfg.learning_rate * max(1.0 - agent.global_step / agent.total_steps, 0.0)


REFERENCES["check_ppo_learn"] = reference_learn
REFERENCES["check_lr_annealing"] = reference_anneal


def _orders(rng_state, m, epochs, parts, slip=None):
    """The rows of each minibatch ``update`` sees, in order, for the library's epochs or a slip."""
    rng = np.random.default_rng()
    rng.bit_generator.state = rng_state
    e = epochs + {"epochs_plus_one": 1, "epochs_minus_one": -1}.get(slip, 0)
    first = rng.permutation(m)
    out = []
    for i in range(e):
        order = first if i == 0 or slip == "one_permutation" else rng.permutation(m)
        if slip == "no_shuffle":
            order = np.arange(m)
        if slip == "ceil_size":
            size = -(-m // parts)
            cut = [order[a:a + size] for a in range(0, m, size)]
        elif slip == "floor_size":
            size = m // parts
            cut = [order[a * size:(a + 1) * size] for a in range(parts)]
        else:
            cut = np.array_split(order, parts)
        out += [rows for rows in cut if len(rows) >= 2 or slip == "kept_tiny"]
    return out


def _rollout(seed, K, T, epochs, parts, m):
    """A capstone agent after one rollout (annealing on), and the rollout's first ``m`` rows."""
    agent = make_capstone_agent(seed, K, T)
    agent.config.update_epochs, agent.config.num_minibatches = epochs, parts
    agent.collect()
    buf, cfg = agent.buffer, agent.config
    adv, ret = gae(buf.rewards, buf.values, buf.terminated, buf.truncated, buf.valid, cfg.gamma,
                   cfg.gae_lambda)
    data = {k: v[:m].copy() for k, v in buf.flat_valid(adv, ret).items()}
    agent.optimizer.lr = 1e-3  # as an annealed rate would be: not the config's
    return agent, data


def _refuse(name):
    def refused(*args, **kwargs):
        raise ExerciseError(f"stage 3 asks you to write what {name} does yourself; call update "
                            "on each minibatch instead")
    return refused


def check_ppo_learn(fn, seed=0):
    """``fn(agent, data, lam, update) -> {name: mean}``: the update epochs of ``PPO.learn``, bit for bit.

    ``data``: the rollout's rows as ``RolloutBuffer.flat_valid`` lays them out (``m`` rows);
    ``update(agent, mb, lam)``: one minibatch update (stage 2's signature, returns
    ``(policy_loss, value_loss, entropy, loss, grad_norm)``). ``fn`` runs
    ``config.update_epochs`` epochs; each draws ``agent.batch_rng.permutation(m)``, cuts it into
    ``config.num_minibatches`` parts as ``np.array_split`` does, skips a part of fewer than 2 rows
    and calls ``update`` on the rows of each other part (every array of ``data`` indexed by
    them). It returns ``{name: mean over the updated minibatches}`` for the five names, ``{}``
    if none was. The checker compares the minibatches ``update`` saw, ``agent.batch_rng``, the
    learning rate, the parameters, Adam's state and the means with the library's.
    """
    check = "check_ppo_learn"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    cases = [("3 epochs of 4 minibatches on 45 rows: parts of 12, 11, 11, 11", seed, 3, 4, 45),
             ("2 epochs of 5 minibatches on 7 rows: parts of 2, 2, 1, 1, 1", seed + 1, 2, 5, 7),
             ("4 epochs of 2 minibatches on 30 rows", seed + 2, 4, 2, 30)]
    lam = np.array([0.5, 0.3, 0.2])
    for c, (label, s, epochs, parts, m) in enumerate(cases, 1):
        where = f"{check} failed on case {c} of {len(cases)} ({label})"
        ref, data = _rollout(s, 3, 20, epochs, parts, m)
        mine, _ = _rollout(s, 3, 20, epochs, parts, m)
        rng0 = mine.batch_rng.bit_generator.state
        expected = REFERENCES[check](ref, {k: v.copy() for k, v in data.items()}, lam.copy(),
                                     reference_update)
        seen, values = [], []

        def update(agent, mb, lam_):
            seen.append({k: np.array(v, copy=True) for k, v in mb.items()})
            values.append(reference_update(agent, mb, lam_))
            return values[-1]
        blocked = [] if fn is REFERENCES[check] else ["learn", "iterate"]
        for name in blocked:
            setattr(mine, name, _refuse(f"PPO.{name}"))
        mine_data = {k: v.copy() for k, v in data.items()}
        try:
            got = one_blas_thread(fn)(mine, mine_data, lam.copy(), update)
        except ExerciseError:
            raise
        except Exception as exc:
            text = str(exc).strip().splitlines()
            raise ExerciseError(f"{where}: your code raised {type(exc).__name__}"
                                f"{': ' + text[0] if text else ''}") from exc
        finally:
            for name in blocked:
                delattr(mine, name)
        for k, v in data.items():
            if not same(v, mine_data[k]):
                raise ExerciseError(f"{where}: your code changed its input data[{k!r}]; index "
                                    "it into new arrays")
        _compare_learn(where, ref, mine, data, expected, got, seen, values, rng0, epochs, parts, m)
    return f"{check}: passed on {len(cases)} random cases"


def _sequence(data, orders):
    return [{k: v[rows] for k, v in data.items()} for rows in orders]


def _same_sequence(a, b):
    return len(a) == len(b) and all(set(x) == set(y) and all(same(x[k], y[k]) for k in x)
                                    for x, y in zip(a, b))


def _compare_learn(where, ref, mine, data, expected, got, seen, values, rng0, epochs, parts, m):
    want = _sequence(data, _orders(rng0, m, epochs, parts))
    if not _same_sequence(want, seen):
        for slip in ("one_permutation", "no_shuffle", "kept_tiny", "ceil_size", "floor_size",
                     "epochs_plus_one", "epochs_minus_one"):
            if _same_sequence(_sequence(data, _orders(rng0, m, epochs, parts, slip)), seen):
                raise ExerciseError(f"{where}: the minibatches update saw are not the library's "
                                    f"({len(seen)} calls, expected {len(want)}; "
                                    f"{LEARN_SLIPS[slip]})")
        if mine.batch_rng.bit_generator.state == rng0:
            raise ExerciseError(f"{where}: the minibatches differ ({LEARN_SLIPS['other_rng']})")
        i = next((i for i, (x, y) in enumerate(zip(want, seen)) if not _same_sequence([x], [y])),
                 min(len(want), len(seen)))
        raise ExerciseError(f"{where}: update was called {len(seen)} times, expected {len(want)}; "
                            f"the first minibatch that differs is call {i + 1} (each is every "
                            "array of data indexed by one part of the epoch's permutation)")
    if mine.batch_rng.bit_generator.state != ref.batch_rng.bit_generator.state:
        raise ExerciseError(f"{where}: agent.batch_rng after learn is not where the library's "
                            "is: draw exactly one permutation per epoch from it, nothing else")
    if mine.optimizer.lr != ref.optimizer.lr:
        raise ExerciseError(f"{where}: agent.optimizer.lr is {number(mine.optimizer.lr)}, expected "
                            f"{number(ref.optimizer.lr)} ({LEARN_SLIPS['lr_per_minibatch']})")
    for what, a, b in (("the parameters", ref.flat_params, mine.flat_params),
                       ("Adam's moment m[0]", ref.optimizer.m[0], mine.optimizer.m[0]),
                       ("Adam's moment v[0]", ref.optimizer.v[0], mine.optimizer.v[0])):
        if not same(a, b):
            raise ExerciseError(f"{where}: {what} after learn differ (update does the step: "
                                "call it once per minibatch and change nothing else)")
    if mine.optimizer.t != ref.optimizer.t:
        raise ExerciseError(f"{where}: Adam took {mine.optimizer.t} steps, expected {ref.optimizer.t}")
    if not isinstance(got, dict) or set(got) != set(expected):
        raise ExerciseError(f"{where}: learn returned {type(got).__name__} "
                            f"{sorted(got) if isinstance(got, dict) else ''}, expected a dict of "
                            f"the means of {', '.join(UPDATE_NAMES)}")
    _check_means(where, expected, got, values)


def _check_means(where, expected, got, values):
    for i, k in enumerate(UPDATE_NAMES):
        e, g = expected[k], got[k]
        if np.asarray(g).shape == () and float(g) == e:
            continue
        hint = ""
        if np.asarray(g).shape == () and len(values) > 1:
            total = sum(float(v[i]) for v in values)
            if np.isclose(float(g), total, rtol=1e-12, atol=0.0):
                hint = f" ({LEARN_SLIPS['summed']})"
            elif float(g) == float(values[-1][i]):
                hint = f" ({LEARN_SLIPS['last_only']})"
            elif np.isclose(float(g), e, rtol=1e-12, atol=0.0):
                hint = (" (within rounding: add the minibatches' float values in the order they "
                        "were updated, then divide by their count)")
        raise ExerciseError(f"{where}: the mean {k} returned is {number(g)}, expected {number(e)}{hint}")


def check_lr_annealing(fn, seed=0):
    """``fn(agent) -> None``: the learning-rate schedule ``PPO.iterate`` applies before each
    rollout, bit for bit: with ``config.anneal_lr`` on, ``agent.optimizer.lr = learning_rate *
    max(1 - global_step / total_steps, 0)``; with it off the rate is left alone. The checker calls
    ``fn`` at several points of a run (step 0, mid-run, the last rollout, past the end) and
    compares the rate with the library's (three of the steps drawn at random)."""
    check = "check_lr_annealing"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    agent = make_capstone_agent(0)
    cfg = agent.config
    cfg.learning_rate, agent.total_steps = 3e-4, 1000
    mid = sorted(int(x) for x in np.random.default_rng(seed).integers(1, 1000, 3))
    steps = [(True, 0)] + [(True, x) for x in mid] + [(True, 1000), (True, 1300),
                                                      (False, int(mid[1]))]
    lr = cfg.learning_rate  # a fresh agent's rate; then each case starts from the last one's
    for c, (on, step) in enumerate(steps, 1):
        where = (f"{check} failed on case {c} of {len(steps)} (anneal_lr {'on' if on else 'off'}, "
                 f"global_step {step} of total_steps {agent.total_steps})")
        cfg.anneal_lr, agent.global_step, agent.optimizer.lr = on, step, lr
        REFERENCES[check](agent)
        want = agent.optimizer.lr
        agent.optimizer.lr = lr
        try:
            fn(agent)
        except Exception as exc:
            text = str(exc).strip().splitlines()
            raise ExerciseError(f"{where}: your code raised {type(exc).__name__}"
                                f"{': ' + text[0] if text else ''}") from exc
        got = agent.optimizer.lr
        if isinstance(got, (float, int, np.floating)) and float(got) == want:
            lr = want
            continue
        frac = step / agent.total_steps
        ahead = (step + cfg.num_envs * cfg.num_steps) / agent.total_steps
        slips = [("ignores_config", cfg.learning_rate * max(1 - frac, 0.0)), ("off", lr), ("rising", cfg.learning_rate * min(frac, 1.0)),
                 ("no_floor", cfg.learning_rate * (1 - frac)),
                 ("compounded", lr * max(1 - frac, 0.0)),
                 ("after_rollout", cfg.learning_rate * max(1 - ahead, 0.0))]
        hint = next((f" ({ANNEAL_SLIPS[s]})" for s, v in slips
                     if np.isclose(float(got), v, rtol=1e-12, atol=0.0)
                     and (s != "ignores_config" or not on) and (s != "off" or on)), "")
        raise ExerciseError(f"{where}: agent.optimizer.lr is {number(got)}, expected "
                            f"{number(want)}{hint}")
    return f"{check}: passed on {len(steps)} random cases"


# ---------------------------------------------------------------- the capstone's closing run
LANDER = "dylam/LunarLanderStrat-v0"


def make_lunar_agent(total_steps, seed=0):
    """PPO + DyLam on LunarLanderStrat with Table 3's settings (4 envs x 128 steps, 4 epochs of
    4 minibatches, the rate annealed over ``total_steps``), DyLam with E = 10, tau = 0.995 and
    the thesis's ranges, float64 networks so that the stages' solutions match bit for bit."""
    import gymnasium as gym

    import envs  # noqa: F401  (registers the dylam/ environments)
    from envs.vector import make_vector_env

    from ...core.ppo import PPO, PPOConfig
    from ...weighting.dylam import DyLam
    lander = gym.make(LANDER).unwrapped
    config = PPOConfig(dtype="float64")
    dylam = DyLam(*lander.reward_ranges.T, queue_len=10, tau=0.995)
    return PPO(make_vector_env(lambda: gym.make(LANDER), config.num_envs, lander.reward_dim),
               dylam, config, seed=seed, total_steps=total_steps)


def train_with(iteration, update, learn, anneal, total_steps, seed=0):
    """Train ``make_lunar_agent(total_steps, seed)`` for ``total_steps`` steps with the stages'
    functions: before each iteration ``anneal(agent)``; then ``iteration(agent, sums)``, whose
    ``agent.learn(data, lam, weigh)`` runs ``learn(agent, data, lam, update)``. Returns the
    agent, the episodes ``(global step, env, returns[N])``, the ``(global step, lambda)`` of
    each iteration, and each episode's Lunar Lander score (Gymnasium's own reward, summed)."""
    agent = make_lunar_agent(total_steps, seed)
    agent.learn = lambda data, lam, weigh=None: learn(agent, data, lam, update)
    sums = np.zeros((agent.config.num_envs, agent.n_components))
    episodes, lams = [], []
    originals = _watch_original_returns(agent)
    step = one_blas_thread(lambda: iteration(agent, sums))  # one BLAS thread, as PPO.iterate
    while agent.global_step < total_steps:
        anneal(agent)
        sums, ended, lam = step()[:3]
        episodes += list(ended)
        lams.append((agent.global_step, np.array(lam, dtype=float)))
    del agent.learn, agent.envs.step
    return agent, episodes, lams, originals


def _watch_original_returns(agent):
    """Make ``agent.envs.step`` also add up Gymnasium's own reward (``info["original_reward"]``,
    Lunar Lander's score) of each episode; returns the list it appends each ended episode's score
    to, in the order the episodes end (step order, env order within a step)."""
    envs, step = agent.envs, agent.envs.step
    score, live = np.zeros(agent.config.num_envs), ~np.asarray(agent.next_done).copy()
    out = []

    def watched(actions):
        obs, reward, term, trunc, info = step(actions)
        valid = live.copy()  # a step after an end is the autoreset: no transition, no score
        score[:] += np.where(valid, np.asarray(info["original_reward"], dtype=float), 0.0)
        done = np.asarray(term) | np.asarray(trunc)
        for k in np.nonzero(done & valid)[0]:
            out.append(float(score[k]))
            score[k] = 0.0
        live[:] = ~done
        return obs, reward, term, trunc, info
    envs.step = watched
    return out


def library_run(total_steps, seed=0):
    """The same agent trained by ``PPO.iterate`` for the same steps."""
    agent = make_lunar_agent(total_steps, seed)
    while agent.global_step < total_steps:
        agent.iterate()
    return agent
