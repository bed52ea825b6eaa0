"""The capstone's checker (``course/exercises/capstone.py`` and ``capstone_update.py``): the written-out solution passes bit for
bit, and each planted slip fails with a message that names it."""
import inspect

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from dylam_np.course.exercises import CHECKS, ExerciseError, check_dylam_ppo_iteration  # noqa: E402
from dylam_np.course.exercises.capstone import SLIPS  # noqa: E402
from dylam_np.course.solutions import SOLUTIONS, capstone as solution  # noqa: E402

SOURCE = inspect.getsource(solution)


def variant(*edits, name="dylam_ppo_iteration"):
    """The solution module's ``name`` (stage 1's iteration unless told) with each ``(old, new)``
    text edit made."""
    text = SOURCE
    for old, new in edits:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    namespace = {"__name__": "capstone_variant"}
    exec(compile(text.replace("from ...core", "from dylam_np.core"), "variant", "exec"), namespace)
    return namespace[name]


def test_the_solution_passes_bit_for_bit():
    assert "check_dylam_ppo_iteration" in CHECKS
    assert check_dylam_ppo_iteration(SOLUTIONS["check_dylam_ppo_iteration"]) == \
        "check_dylam_ppo_iteration: passed on 2 random cases"


PLANTED = {
    "no_reset": [("                sums[k] = 0.0\n", "")],
    "terminal_bootstrap": [("values[t + 1] * not_term", "values[t + 1]")],
    "summed_target": [("    keep = valid.reshape(-1)\n",
                       "    returns = np.repeat(returns.sum(axis=2, keepdims=True), N, axis=2)\n"
                       "    keep = valid.reshape(-1)\n")],
    "normalise_first": [("    rhat = advantages @ lam\n    return (rhat - rhat.mean()) / (rhat.std() + 1e-8)",
                         "    a = (advantages - advantages.mean()) / (advantages.std() + 1e-8)\n"
                         "    return a @ lam")],
    "not_normalised": [("    return (rhat - rhat.mean()) / (rhat.std() + 1e-8)", "    return rhat")],
    "ddof": [("    return (rhat - rhat.mean()) / (rhat.std() + 1e-8)",
              "    return (rhat - rhat.mean()) / (rhat.std(ddof=1) + 1e-8)")],
    "early_update": [("    lam = np.array(agent.weighting.update(), dtype=np.float64)  # after the rollout's episodes\n", ""),
                     ("    obs, done = agent.next_obs, agent.next_done\n",
                      "    obs, done = agent.next_obs, agent.next_done\n"
                      "    lam = np.array(agent.weighting.update(), dtype=np.float64)\n")],
    "per_episode": [("                sums[k] = 0.0\n",
                     "                sums[k] = 0.0\n                agent.weighting.update()\n")],
}


@pytest.mark.parametrize("slip", sorted(PLANTED))
def test_each_planted_slip_fails_naming_it(slip):
    with pytest.raises(ExerciseError) as err:
        check_dylam_ppo_iteration(variant(*PLANTED[slip]))
    assert SLIPS[slip] in str(err.value), str(err.value)


def test_a_single_head_value_target_is_named():
    fn = variant(("    keep = valid.reshape(-1)\n",
                  "    returns = returns.sum(axis=2, keepdims=True)\n    keep = valid.reshape(-1)\n"),
                 ('"returns": returns.reshape(T * K, N)[keep]', '"returns": returns.reshape(T * K, 1)[keep]'))
    with pytest.raises(ExerciseError, match="single-head"):
        check_dylam_ppo_iteration(fn)


def test_what_the_first_difference_names():
    """Messages name the quantity, the component, the step and the env."""
    with pytest.raises(ExerciseError, match=r"the advantages of component \d differ at step \d+ "
                                            r"\(env \d\)"):
        check_dylam_ppo_iteration(variant(*PLANTED["terminal_bootstrap"]))
    with pytest.raises(ExerciseError, match=r"lambda after the update differs"):
        check_dylam_ppo_iteration(variant(*PLANTED["early_update"]))
    with pytest.raises(ExerciseError, match=r"the episode returns recorded for env \d"):
        check_dylam_ppo_iteration(variant(*PLANTED["no_reset"]))
    # a per-step critic pass in place of one batched pass may round differently: if it does, the
    # checker says so through the values it was given; a wrong gamma is just a difference
    wrong_gamma = variant(("gamma, lam_gae = cfg.gamma, cfg.gae_lambda",
                           "gamma, lam_gae = cfg.gamma * 0.5, cfg.gae_lambda"))
    with pytest.raises(ExerciseError, match=r"the advantages of component") as err:
        check_dylam_ppo_iteration(wrong_gamma)
    assert not any(what in str(err.value) for what in SLIPS.values())


def test_parameters_are_compared_after_the_update():
    """A learning step the reference does not take shows in the parameters (here: learn run twice
    with the same data would also be caught by the call count, so skip the epochs' shuffle instead)."""
    fn = variant(("    agent.learn(data, lam, weigh=weighted_advantage)\n",
                  "    agent.batch_rng.random()\n    agent.learn(data, lam, weigh=weighted_advantage)\n"))
    with pytest.raises(ExerciseError, match=r"the actor's parameters after the update differ"):
        check_dylam_ppo_iteration(fn)


def test_a_stub_is_not_written_yet(capsys):
    from dylam_np.course.exercises import attempt

    def stub(agent, sums):
        raise NotImplementedError

    assert attempt(check_dylam_ppo_iteration, stub) is False
    assert "not written yet" in capsys.readouterr().out


def test_the_checker_compares_bits_not_tolerances():
    """One ulp off in a value target fails (np.array_equal, not allclose)."""
    right = SOLUTIONS["check_dylam_ppo_iteration"]

    def one_ulp(agent, sums):
        out = list(right(agent, sums))
        out[4] = out[4].copy()
        idx = np.argwhere(out[4] != 0)[0]
        out[4][tuple(idx)] = np.nextafter(out[4][tuple(idx)], np.inf)
        return tuple(out)

    with pytest.raises(ExerciseError, match="the value targets of component"):
        check_dylam_ppo_iteration(one_ulp)


def test_a_planted_bug_in_the_reference_side_fails_the_solution(monkeypatch):
    """The checker compares with ``REFERENCES["check_dylam_ppo_iteration"]``: a reference whose
    lambda is one ulp off fails the right solution, naming lambda."""
    from dylam_np.course.exercises import REFERENCES
    reference = REFERENCES["check_dylam_ppo_iteration"]

    def off(agent, sums):
        out = list(reference(agent, sums))
        out[2] = np.nextafter(out[2], np.inf)
        return tuple(out)

    monkeypatch.setitem(REFERENCES, "check_dylam_ppo_iteration", off)
    with pytest.raises(ExerciseError, match="lambda after the update differs"):
        check_dylam_ppo_iteration(SOLUTIONS["check_dylam_ppo_iteration"])


def test_the_library_iteration_passes_as_an_answer():
    from dylam_np.course.exercises import REFERENCES
    assert check_dylam_ppo_iteration(REFERENCES["check_dylam_ppo_iteration"]).endswith("passed on 2 random cases")


def test_an_episode_not_pushed_into_the_queue_is_named_as_such():
    fn = variant(("                agent.weighting.add_episode(sums[k].copy())\n", ""))
    with pytest.raises(ExerciseError, match="reward queue holds 0 episodes") as err:
        check_dylam_ppo_iteration(fn)
    assert SLIPS["early_update"] not in str(err.value)


def test_counting_reset_steps_as_transitions_is_caught():
    fn = variant(("agent.global_step += int(valid[t].sum())", "agent.global_step += K"))
    with pytest.raises(ExerciseError, match="counts valid transitions only"):
        check_dylam_ppo_iteration(fn)


def test_calling_the_library_iteration_is_refused():
    """A function that hands the work to PPO.iterate or PPO.collect is told to write it."""
    from dylam_np.course.exercises.capstone import reference_iteration

    def delegates(agent, sums):
        return reference_iteration(agent, sums)

    def collects(agent, sums):
        agent.collect()

    for fn, name in ((delegates, "PPO.iterate"), (collects, "PPO.collect")):
        with pytest.raises(ExerciseError, match=f"write what {name} does yourself"):
            check_dylam_ppo_iteration(fn)


def test_a_right_formula_summed_in_another_order_is_told_it_is_rounding():
    """delta_t as (r_t - V(s_t)) + gamma V(s_{t+1}): the same number up to the last bits. The
    check stays bit for bit, and its message says the formula is right (a student would
    otherwise hunt for a bug that is not there); a wrong formula never gets that note."""
    reordered = variant(("delta = rewards[t] + gamma * values[t + 1] * not_term - values[t]",
                         "delta = (rewards[t] - values[t]) + gamma * values[t + 1] * not_term"))
    with pytest.raises(ExerciseError, match="within rounding of the expected values everywhere"):
        check_dylam_ppo_iteration(reordered)
    wrong = variant(("delta = rewards[t] + gamma * values[t + 1] * not_term - values[t]",
                     "delta = rewards[t] + gamma * values[t + 1] - values[t]"))
    with pytest.raises(ExerciseError) as e:
        check_dylam_ppo_iteration(wrong)
    assert "within rounding" not in str(e.value)


# ---- stage 2: the PPO update ----------------------------------------------------------------

from dylam_np.course.exercises import check_ppo_update  # noqa: E402
from dylam_np.course.exercises.capstone_update import UPDATE_SLIPS  # noqa: E402


def update_variant(*edits):
    return variant(*edits, name="ppo_update")


def test_the_update_solution_and_the_library_pass_bit_for_bit():
    from dylam_np.course.exercises import REFERENCES
    for fn in (SOLUTIONS["check_ppo_update"], REFERENCES["check_ppo_update"]):
        assert check_ppo_update(fn) == "check_ppo_update: passed on 2 random cases"


UPDATE_PLANTED = {
    "surrogate_max": [("policy_loss = np.maximum(unclipped, clipped).mean()",
                       "policy_loss = np.minimum(unclipped, clipped).mean()")],
    "surrogate_unclipped": [("policy_loss = np.maximum(unclipped, clipped).mean()",
                             "policy_loss = unclipped.mean()")],
    "clip_mask": [("d_logp = np.where(unclipped >= clipped, unclipped, unclipped * inside) / B",
                   "d_logp = unclipped / B")],
    "value_unclipped": [("    if cfg.clip_vloss:\n", "    if False:\n")],
    "value_clipped_off": [("    if cfg.clip_vloss:\n", "    if True:\n")],
    "value_min": [("np.maximum(err * err, err_clip * err_clip)",
                   "np.minimum(err * err, err_clip * err_clip)")],
    "entropy_sign": [("loss = policy_loss - cfg.ent_coef", "loss = policy_loss + cfg.ent_coef")],
    "no_vf_coef": [("+ cfg.vf_coef * value_loss", "+ value_loss")],
    "norm_after_clip": [("return policy_loss, value_loss, entropy.mean(), loss, grad_norm",
                         "return policy_loss, value_loss, entropy.mean(), loss, "
                         "min(grad_norm, cfg.max_grad_norm)")],
    "not_clipped": [("        g *= cfg.max_grad_norm / grad_norm\n", "        pass\n")],
    "per_tensor_clip": [("        g *= cfg.max_grad_norm / grad_norm\n",
                         "        for gi in agent.actor.grads() + agent.critic.grads():\n"
                         "            n = np.sqrt(np.sum(gi * gi))\n"
                         "            if n > cfg.max_grad_norm:\n"
                         "                gi *= cfg.max_grad_norm / n\n")],
    "no_zero_grad": [("    agent.flat_grads.fill(0.0)", "    pass")],
    "no_bias_correction": [("m_hat = m / (1.0 - beta1 ** opt.t)", "m_hat = m"),
                           ("v_hat = v2 / (1.0 - beta2 ** opt.t)", "v_hat = v2")],
    "ascent": [("agent.flat_params -= m_hat", "agent.flat_params += m_hat")],
    "value_grad_per_row": [("d_v = np.where(err * err >= err_clip * err_clip, err, err_clip * "
                            "inside_v) / v.size",
                            "d_v = np.where(err * err >= err_clip * err_clip, err, err_clip * "
                            "inside_v) / B"),
                           ("d_v = err / v.size", "d_v = err / B")],
    "entropy_grad_per_row": [("- cfg.ent_coef / B * d_entropy", "- cfg.ent_coef * d_entropy")],
}


@pytest.mark.parametrize("slip", sorted(UPDATE_PLANTED))
def test_each_planted_update_slip_fails_naming_it(slip):
    with pytest.raises(ExerciseError) as err:
        check_ppo_update(update_variant(*UPDATE_PLANTED[slip]))
    assert UPDATE_SLIPS[slip] in str(err.value), str(err.value)
    assert "within rounding" not in str(err.value)


@pytest.mark.parametrize("slip, edits, what", [
    ("entropy_sign", [("- cfg.ent_coef / B * d_entropy", "+ cfg.ent_coef / B * d_entropy")],
     "the clipped gradients in agent.flat_grads differ first at actor layer"),
    ("no_vf_coef", [("agent.critic.backward(cfg.vf_coef * d_v,", "agent.critic.backward(d_v,")],
     "the clipped gradients in agent.flat_grads differ first at critic layer"),
    ("value_grad_per_row", UPDATE_PLANTED["value_grad_per_row"],
     "the clipped gradients in agent.flat_grads differ first at critic layer"),
    ("entropy_grad_per_row", UPDATE_PLANTED["entropy_grad_per_row"],
     "the clipped gradients in agent.flat_grads differ first at actor layer"),
])
def test_a_slip_only_in_the_gradient_is_named_where_the_gradient_differs(slip, edits, what):
    with pytest.raises(ExerciseError) as err:
        check_ppo_update(update_variant(*edits))
    assert what in str(err.value) and UPDATE_SLIPS[slip] in str(err.value), str(err.value)


def test_the_update_names_the_first_differing_quantity():
    with pytest.raises(ExerciseError, match=r"case 1 of 2 \(clipped value loss, the gradient clip "
                                            r"binding\), minibatch 1: value_loss is wrong"):
        check_ppo_update(update_variant(*UPDATE_PLANTED["value_min"]))
    with pytest.raises(ExerciseError, match=r"minibatch 2: the clipped gradients"):
        check_ppo_update(update_variant(*UPDATE_PLANTED["no_zero_grad"]))
    with pytest.raises(ExerciseError, match=r"the parameters after the step differ first at "
                                            r"actor layer 0's W \[0, 0\]"):
        check_ppo_update(update_variant(*UPDATE_PLANTED["ascent"]))
    forgot_t = update_variant(("    opt.t += 1\n", "    t = opt.t + 1\n"),
                              ("beta1 ** opt.t", "beta1 ** t"), ("beta2 ** opt.t", "beta2 ** t"))
    with pytest.raises(ExerciseError, match=r"agent.optimizer.t is 0, expected 1"):
        check_ppo_update(forgot_t)


def test_the_update_in_another_order_is_told_it_is_rounding():
    reordered = update_variant(("        g *= cfg.max_grad_norm / grad_norm\n",
                                "        g[:] = g * cfg.max_grad_norm / grad_norm\n"))
    with pytest.raises(ExerciseError, match="within rounding of the expected values everywhere") as e:
        check_ppo_update(reordered)
    assert not any(what in str(e.value) for what in UPDATE_SLIPS.values())


def test_an_unattempted_update_is_not_written_yet_and_the_library_is_refused(capsys):
    from dylam_np.course.exercises import attempt

    def stub(agent, mb, lam):
        raise NotImplementedError

    assert attempt(check_ppo_update, stub) is False
    assert "not written yet" in capsys.readouterr().out

    def delegates(agent, mb, lam):
        return agent.loss_and_grads(mb, lam)

    def steps(agent, mb, lam):
        agent.optimizer.step()

    for fn, name in ((delegates, "PPO.loss_and_grads"), (steps, "Adam.step")):
        with pytest.raises(ExerciseError, match=f"write what {name} does yourself"):
            check_ppo_update(fn)


# ---- stage 1: a truncation treated as a terminal, and where the first TD error differs --------

def test_a_truncation_treated_as_a_terminal_is_named():
    fn = variant(("not_term = 1.0 - terminated[t].astype(float)[:, None]",
                  "not_term = 1.0 - (terminated[t] | truncated[t]).astype(float)[:, None]"))
    with pytest.raises(ExerciseError) as err:
        check_dylam_ppo_iteration(fn)
    message = str(err.value)
    assert SLIPS["truncation_as_terminal"] in message and SLIPS["terminal_bootstrap"] not in message
    assert "a truncated step" in message, message


def test_the_first_differing_td_error_is_located():
    """Bootstrapping through a terminal: the advantages differ from the start of the episode, but
    the TD error that is wrong is at the terminated step, and the message says where."""
    with pytest.raises(ExerciseError) as err:
        check_dylam_ppo_iteration(variant(*PLANTED["terminal_bootstrap"]))
    message = str(err.value)
    import re
    found = re.search(r"the first TD error delta_t that differs, read back from your advantages "
                      r"as .*, is at step (\d+) \(env (\d)\, a terminated step\)", message)
    assert found, message
    # a wrong gamma makes every delta wrong: the first is the first valid step
    wrong_gamma = variant(("gamma, lam_gae = cfg.gamma, cfg.gae_lambda",
                           "gamma, lam_gae = cfg.gamma * 0.5, cfg.gae_lambda"))
    with pytest.raises(ExerciseError, match=r"is at step 0 \(env 0"):
        check_dylam_ppo_iteration(wrong_gamma)


def test_adams_docstring_is_its_order_of_operations():
    """The docstring of ``Adam`` writes the step in the order the code computes it: run as
    written, it gives Adam.step's bits, in float64 and float32 (review of issue 30)."""
    import inspect
    import re

    from dylam_np.core.optim import Adam
    block = inspect.getdoc(Adam).split("::", 1)[1].split("\n\n")[1]
    lines = [line.strip() for line in block.splitlines() if line.strip()]
    assert [line.split(" = ")[0] for line in lines] == ["m", "v", "m_hat", "v_hat", "p"], lines
    assert "(g * g) * (1 - beta2)" in block
    for dtype in (np.float64, np.float32):
        rng = np.random.default_rng(3)
        p, g = rng.normal(size=500).astype(dtype), np.zeros(500, dtype)
        opt = Adam([p], [g], lr=3e-4, eps=1e-5)
        env = {"np": np, "p": p.copy(), "m": np.zeros_like(p), "v": np.zeros_like(p),
               "beta1": opt.betas[0], "beta2": opt.betas[1], "lr": opt.lr, "eps": opt.eps}
        for t in range(1, 6):
            g[:] = rng.normal(size=500).astype(dtype) * 10.0 ** rng.uniform(-3, 1)
            opt.step()
            env.update(g=g.copy(), t=t)
            for line in lines:
                exec(re.sub(r"\s+", " ", line), env)
            assert env["p"].dtype == dtype
            for name, lib in (("p", p), ("m", opt.m[0]), ("v", opt.v[0])):
                assert np.array_equal(env[name], lib), (dtype, t, name)


def test_adam_in_another_order_is_told_the_librarys_order():
    """``(1 - beta2) * g * g`` is Adam's formula but not its bits: the message says rounding
    and points at the docstring's order."""
    other = update_variant(("v2 += g * g * (1.0 - beta2)", "v2 += (1.0 - beta2) * g * g"))
    with pytest.raises(ExerciseError, match="within rounding of the expected values") as e:
        check_ppo_update(other)
    assert "(g * g) * (1 - beta2), not (1 - beta2) * g * g" in str(e.value), str(e.value)


# ---------------------------------------------------------------- stage 3: the epochs, the schedule
from dylam_np.course.exercises import REFERENCES, check_lr_annealing, check_ppo_learn  # noqa: E402
from dylam_np.course.exercises.capstone_learn import ANNEAL_SLIPS, LEARN_SLIPS  # noqa: E402


def test_the_epochs_and_the_schedule_pass_bit_for_bit():
    assert check_ppo_learn(SOLUTIONS["check_ppo_learn"]) == "check_ppo_learn: passed on 3 random cases"
    assert check_ppo_learn(REFERENCES["check_ppo_learn"]) == "check_ppo_learn: passed on 3 random cases"
    assert check_lr_annealing(SOLUTIONS["check_lr_annealing"]) == "check_lr_annealing: passed on 7 random cases"
    assert check_lr_annealing(REFERENCES["check_lr_annealing"]) == "check_lr_annealing: passed on 7 random cases"


SHUFFLE = "        order = agent.batch_rng.permutation(m)  # a new order every epoch, from the agent's RNG\n"
SPLIT = "        for rows in np.array_split(order, cfg.num_minibatches):\n"
LEARN_PLANTED = {
    "one_permutation": [(SHUFFLE, ""), ("    for epoch in", "    order = agent.batch_rng.permutation(m)\n"
                                                         "    for epoch in")],
    "no_shuffle": [(SHUFFLE, "        order = np.arange(m)\n")],
    "other_rng": [(SHUFFLE, "        order = np.random.default_rng(epoch).permutation(m)\n")],
    "kept_tiny": [("            if len(rows) < 2:", "            if len(rows) < 1:")],
    "ceil_size": [(SPLIT, "        size = -(-m // cfg.num_minibatches)\n"
                          "        for rows in [order[a:a + size] for a in range(0, m, size)]:\n")],
    "floor_size": [(SPLIT, "        size = m // cfg.num_minibatches\n        for rows in "
                           "[order[a * size:(a + 1) * size] for a in range(cfg.num_minibatches)]:\n")],
    "epochs_plus_one": [("range(cfg.update_epochs)", "range(cfg.update_epochs + 1)")],
    "epochs_minus_one": [("range(cfg.update_epochs)", "range(cfg.update_epochs - 1)")],
    "lr_per_minibatch": [("            count += 1\n", "            count += 1\n"
                                                     "            agent.optimizer.lr *= 0.99\n")],
    "summed": [("{name: s / count for", "{name: s for")],
    "last_only": [("{name: s / count for name, s in zip(names, sums)}",
                   "{name: float(x) for name, x in zip(names, out)}")],
}


@pytest.mark.parametrize("slip", sorted(LEARN_PLANTED))
def test_each_planted_epochs_slip_fails_naming_it(slip):
    with pytest.raises(ExerciseError) as err:
        check_ppo_learn(variant(*LEARN_PLANTED[slip], name="learn"))
    assert LEARN_SLIPS[slip] in str(err.value), str(err.value)


ANNEAL = "        agent.optimizer.lr = cfg.learning_rate * max(1.0 - done, 0.0)"
ANNEAL_PLANTED = {
    "off": [(ANNEAL, "        pass")],
    "ignores_config": [("    if cfg.anneal_lr:\n", "    if True:\n")],
    "rising": [(ANNEAL, "        agent.optimizer.lr = cfg.learning_rate * min(done, 1.0)")],
    "no_floor": [(ANNEAL, "        agent.optimizer.lr = cfg.learning_rate * (1.0 - done)")],
    "compounded": [(ANNEAL, "        agent.optimizer.lr = agent.optimizer.lr * max(1.0 - done, 0.0)")],
    "after_rollout": [("agent.global_step / agent.total_steps",
                       "(agent.global_step + cfg.num_envs * cfg.num_steps) / agent.total_steps")],
}


@pytest.mark.parametrize("slip", sorted(ANNEAL_PLANTED))
def test_each_planted_schedule_slip_fails_naming_it(slip):
    with pytest.raises(ExerciseError) as err:
        check_lr_annealing(variant(*ANNEAL_PLANTED[slip], name="anneal_lr"))
    assert ANNEAL_SLIPS[slip] in str(err.value), str(err.value)


def test_the_epochs_may_not_call_the_library_learn():
    with pytest.raises(ExerciseError, match="stage 3 asks you to write what PPO.learn does"):
        check_ppo_learn(lambda agent, data, lam, update: agent.learn(data, lam))


def test_a_planted_bug_in_the_epochs_or_schedule_reference_fails_the_solution(monkeypatch):
    """The stage 3 checkers compare with REFERENCES: a reference that returns shifted means, or
    sets a shifted rate, fails the written-out solution (so the comparison is not vacuous)."""
    learn, anneal = REFERENCES["check_ppo_learn"], REFERENCES["check_lr_annealing"]

    def shifted_learn(*args):
        return {k: v + 1e-3 for k, v in learn(*args).items()}

    def shifted_anneal(agent):
        anneal(agent)
        agent.optimizer.lr += 1e-3
    monkeypatch.setitem(REFERENCES, "check_ppo_learn", shifted_learn)
    with pytest.raises(ExerciseError, match="the mean policy_loss returned is"):
        check_ppo_learn(SOLUTIONS["check_ppo_learn"])
    monkeypatch.setitem(REFERENCES, "check_lr_annealing", shifted_anneal)
    with pytest.raises(ExerciseError, match="agent.optimizer.lr is"):
        check_lr_annealing(SOLUTIONS["check_lr_annealing"])
