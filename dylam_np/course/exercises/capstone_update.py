"""The capstone's stage 2: one PPO minibatch update written by the student, checked bit for bit.

The student writes ``fn(agent, mb, lam) -> (policy_loss, value_loss, entropy, loss,
grad_norm)``, the minibatch update ``agent.learn`` takes (the losses of ``PPO.loss_and_grads``,
their gradients through the networks, the global-norm clip, Adam's step); ``check_ppo_update``
runs it and the library's from the same state on the same minibatches and compares the loss
terms, the clipped gradients, the parameters after the step and Adam's state bit for bit, naming
the first that differs and the slip (``UPDATE_SLIPS``). Stage 1, the iteration around it, is
``capstone.py``.
"""
import numpy as np

from ...core.blas import one_blas_thread
from ...core.buffers import gae
from ...core.ppo import weighted_advantage
from .capstone import make_capstone_agent, number, same
from .checking import REFERENCES, SURROGATE_MIN_MAX, ExerciseError, call_checked, mismatch

# ---------------------------------------------------------------- stage 2: the PPO update
# The student writes one minibatch update of PPO.learn: the losses of PPO.loss_and_grads, their
# gradients through the hand-written networks, the global-norm clip and Adam's step.

#: Each classic slip of stage 2 -> what the checker says about it.
UPDATE_SLIPS = {
    "surrogate_max": SURROGATE_MIN_MAX,
    "surrogate_unclipped": "the surrogate is not clipped: the loss is built from both "
                           "r Rhat and clip(r, 1 - eps, 1 + eps) Rhat (Eq. 4.13)",
    "clip_mask": "the gradient flows through the clipped term where the clip binds: there "
                 "clip(r) is a constant, so that sample gives the actor no gradient",
    "value_unclipped": "the value loss is not clipped though config.clip_vloss is on: each "
                       "head's error is the larger of (V - G)^2 and (V_clip - G)^2, with "
                       "V_clip = V_old + clip(V - V_old, -eps, eps)",
    "value_clipped_off": "the value loss is clipped though config.clip_vloss is off: then it "
                         "is plain 0.5 mean (V - G)^2",
    "value_min": "the value loss is clipped the wrong way: PPO keeps the larger of the two "
                 "squared errors (the pessimistic one), not the smaller",
    "entropy_sign": "the entropy bonus has the wrong sign: the loss subtracts ent_coef times "
                    "the mean entropy, so that minimising it keeps the policy spread",
    "no_vf_coef": "the value loss coefficient is missing: the value loss enters the total "
                  "loss, and the critic's gradient, times config.vf_coef",
    "value_grad_per_row": "the value loss's gradient is not divided by the N heads: value_loss "
                          "is a mean over the minibatch and the N heads, so d value_loss / d V "
                          "carries 1 / (B N), one over V.size, not 1 / B",
    "entropy_grad_per_row": "the entropy bonus's gradient is not divided by B: entropy is a "
                            "mean over the minibatch, so each row's logits get ent_coef / B "
                            "times d H / d logits, not ent_coef times it",
    "norm_after_clip": "grad_norm is the global norm before the clip, the one the clip tests",
    "not_clipped": "the gradients are not clipped: when their global norm exceeds "
                   "config.max_grad_norm, every gradient is scaled by max_grad_norm / norm",
    "per_tensor_clip": "each gradient array is clipped on its own norm: the clip is on the "
                       "global norm of all arrays taken together, one scale for all of them",
    "no_zero_grad": "the gradients were not zeroed before the backward pass: backward adds to "
                    "what the arrays hold, the last minibatch's gradients",
    "no_bias_correction": "Adam's bias correction is missing: divide m by 1 - beta1^t and v by "
                          "1 - beta2^t before the step",
    "ascent": "the step goes up the gradient: Adam subtracts lr m_hat / (sqrt(v_hat) + eps)",
}

UPDATE_NAMES = ("policy_loss", "value_loss", "entropy", "loss", "grad_norm")


def reference_update(agent, mb, lam):
    """The library's minibatch update in the student's signature, as ``PPO.learn`` runs it:
    ``loss_and_grads``, the global-norm clip, Adam's step; returns the five numbers."""
    from ...core.optim import clip_grad_norm
    terms = agent.loss_and_grads(mb, lam)
    norm = clip_grad_norm([agent.flat_grads], agent.config.max_grad_norm)
    agent.optimizer.step()
    return tuple(float(terms[k]) for k in UPDATE_NAMES[:4]) + (norm,)


REFERENCES["check_ppo_update"] = reference_update


def _variant_grads(agent, mb, lam, slip):
    """The flat gradient of one planted slip (before the clip), from ``agent``'s state (its
    gradient arrays are overwritten; parameters untouched)."""
    from ...core.distributions import Categorical
    from ...core.ppo import clipped_surrogate, clipped_value_loss
    cfg = agent.config
    rhat = weighted_advantage(mb["advantages"], lam, cfg.adv_norm)
    agent.flat_grads.fill(0.0)
    obs = np.asarray(mb["obs"], dtype=agent.dtype)
    dist = Categorical(agent.actor.forward(obs))
    new_log_prob = dist.log_prob(mb["actions"])
    _, d_logp, ratio = clipped_surrogate(new_log_prob, mb["log_probs"], rhat, cfg.clip_coef)
    if slip == "clip_mask":
        d_logp = -rhat * ratio / len(rhat)
    ent = -cfg.ent_coef if slip == "entropy_sign" else cfg.ent_coef
    d_ent = ent * dist.grad_entropy() if slip == "entropy_grad_per_row" \
        else ent / len(rhat) * dist.grad_entropy()
    d_logits = d_logp[:, None] * dist.grad_log_prob(mb["actions"]) - d_ent
    agent.actor.backward(d_logits, input_grad=False)
    v = agent.critic.forward(obs)
    clip = cfg.clip_vloss != (slip in ("value_unclipped", "value_clipped_off"))
    _, d_v = clipped_value_loss(v, mb["values"], mb["returns"], cfg.clip_coef, clip)
    if slip == "value_min" and cfg.clip_vloss:
        err = v - mb["returns"]
        v_clip = mb["values"] + np.clip(v - mb["values"], -cfg.clip_coef, cfg.clip_coef)
        inside = np.abs(v - mb["values"]) < cfg.clip_coef
        d_v = np.where(err * err <= (v_clip - mb["returns"]) ** 2, err,
                       (v_clip - mb["returns"]) * inside) / v.size
    if slip == "value_grad_per_row":
        d_v = d_v * v.shape[1]  # divided by B alone, not by B N
    agent.critic.backward(d_v if slip == "no_vf_coef" else cfg.vf_coef * d_v, input_grad=False)
    return agent.flat_grads.copy()


def _clip_global(g, max_norm):
    norm = np.sqrt(np.vdot(g, g))
    return g * (max_norm / norm) if norm > max_norm else g.copy()


def _parameter_arrays(agent):
    """``(name, start, stop, shape)`` of each parameter array in ``agent.flat_params``."""
    out, start = [], 0
    for net in ("actor", "critic"):
        for i, layer in enumerate(getattr(agent, net).linears):
            for name, p in (("W", layer.W), ("b", layer.b)):
                out.append((f"{net} layer {i}'s {name}", start, start + p.size, p.shape))
                start += p.size
    return out


def _where_in(agent, flat_index):
    for name, start, stop, shape in _parameter_arrays(agent):
        if start <= flat_index < stop:
            idx = np.unravel_index(flat_index - start, shape)
            return f"{name} [{', '.join(str(int(i)) for i in idx)}]"
    return f"entry {flat_index}"


def _near(expected, got):
    exp, got = np.asarray(expected, dtype=float), np.asarray(got, dtype=float)
    scale = max(float(np.max(np.abs(exp))) if exp.size else 0.0, 1e-300)
    return exp.shape == got.shape and bool(np.all(np.abs(got - exp) <= 1e-10 * scale))


_UPDATE_ROUNDING = (" (within rounding of the expected values everywhere: your formula is right, "
                    "but the check is bit for bit, so compute in the library's order: the scale "
                    "factors first, (ent_coef / B) and vf_coef times the value loss's gradient, "
                    "the clip's one scale max_grad_norm / norm, and Adam's step in the order the "
                    "docstring of dylam_np.core.optim.Adam writes it, e.g. (g * g) * (1 - beta2), "
                    "not (1 - beta2) * g * g)")


def _float_or(x, default):
    try:
        return float(x)
    except (TypeError, ValueError):
        return float(default)


def _flat_difference(where, what, agent, expected, got, slips, scaled=None):
    """ExerciseError naming the first parameter array entry where ``got`` differs from
    ``expected``, with the slip ``got`` matches, or the rounding note."""
    if same(expected, got):
        return
    if not isinstance(got, np.ndarray) or got.shape != expected.shape:
        raise ExerciseError(f"{where}: {what} is not an array like agent.flat_params")
    hint = next((_slip_of(name) for name, out in slips
                 if not _near(out, expected) and _near(out, got)), "")
    if not hint and _near(expected, got):
        hint = _UPDATE_ROUNDING
    i = int(np.argmax(~(got == expected)))
    if scaled is not None:
        # the clip scales every array alike, so a wrong critic gradient changes the actor's
        # too: undo each side's clip (from the norms before it) and name the first array wrong
        raw, norm, max_norm = scaled
        mine = got * (norm / max_norm) if norm > max_norm else got
        wrong = [a for _, a, b, _ in _parameter_arrays(agent) if not _near(raw[a:b], mine[a:b])]
        if wrong:
            a = wrong[0]
            i = a + int(np.argmax(~(got[a:] == expected[a:])))
    raise ExerciseError(f"{where}: {what} differ first at "
                        f"{_where_in(agent, i)}: expected {number(expected[i])}, got {number(got[i])}"
                        f"{hint}")


def _slip_of(name):
    return f" ({UPDATE_SLIPS[name]})"


def _update_case(agent, clip_vloss, max_grad_norm, ent_coef, clip_coef):
    agent.config.clip_vloss, agent.config.max_grad_norm = clip_vloss, max_grad_norm
    agent.config.ent_coef, agent.config.clip_coef = ent_coef, clip_coef
    return agent


def _minibatches(seed, K, T, steps):
    """A rollout of the capstone's agent, its GAE, and ``steps`` minibatches of it whose old
    log-probabilities and values are moved off the current ones, so that both clips bind."""
    agent = make_capstone_agent(seed, K, T)
    agent.collect()
    buf, cfg = agent.buffer, agent.config
    adv, ret = gae(buf.rewards, buf.values, buf.terminated, buf.truncated, buf.valid, cfg.gamma,
                   cfg.gae_lambda)
    data = buf.flat_valid(adv, ret)
    rng = np.random.default_rng([seed, 99])
    m = len(data["actions"])
    out = []
    for _ in range(steps):
        rows = rng.permutation(m)[: m // 2]
        mb = {k: v[rows].copy() for k, v in data.items()}
        mb["log_probs"] = mb["log_probs"] + rng.normal(0.0, 0.25, len(rows))
        mb["values"] = mb["values"] + rng.normal(0.0, 0.3, mb["values"].shape)
        out.append(mb)
    return out, np.array([0.5, 0.3, 0.2])


#: What the student's update may not call: the library's own update.
UPDATE_IT_YOURSELF = ("loss_and_grads", "learn", "iterate")


def check_ppo_update(fn, seed=0, steps=4):
    """``fn(agent, mb, lam) -> (policy_loss, value_loss, entropy, loss, grad_norm)``: one
    minibatch update of ``ppo.PPO``, as ``PPO.learn`` makes it, bit for bit.

    ``mb``: a minibatch dict as ``RolloutBuffer.flat_valid`` lays it out (``obs``, ``actions``,
    ``log_probs`` and ``values`` of the rollout, ``advantages[B, N]``, ``returns[B, N]``);
    ``lam[N]``: the weights. ``fn`` computes the weighted, normalised advantage (Eq. 4.12),
    the clipped surrogate (Eq. 4.13), the N-head value loss (clipped if
    ``config.clip_vloss``), the entropy bonus and ``loss = policy_loss - ent_coef * entropy +
    vf_coef * value_loss``; fills ``agent.flat_grads`` (the networks' gradient arrays are views
    of it) by backward passes of ``agent.actor`` and ``agent.critic``; clips them on their
    global norm at ``config.max_grad_norm``; and takes Adam's step on ``agent.flat_params``
    with the state of ``agent.optimizer`` (``m[0]``, ``v[0]``, ``t``, ``lr``, ``betas``,
    ``eps``). ``grad_norm`` is the norm before the clip. The checker runs it and the library's
    update from the same state on the same minibatches, ``steps`` in a row.
    """
    check = "check_ppo_update"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    cases = [("clipped value loss, the gradient clip binding", seed, True, 0.5, 0.01, 0.2),
             ("value loss not clipped, a loose gradient clip, more entropy", seed + 1, False,
              50.0, 0.05, 0.1)]
    for c, (label, s, clip_vloss, max_norm, ent, clip) in enumerate(cases, 1):
        minibatches, lam = _minibatches(s, 3, 20, steps)
        ref, mine, probe = (_update_case(make_capstone_agent(s, 3, 20), clip_vloss, max_norm,
                                         ent, clip) for _ in range(3))
        for step, mb in enumerate(minibatches, 1):
            where = f"{check} failed on case {c} of {len(cases)} ({label}), minibatch {step}"
            before = ref.flat_grads.copy()
            probe.flat_params[:] = ref.flat_params
            m0, v0, t0 = ref.optimizer.m[0].copy(), ref.optimizer.v[0].copy(), ref.optimizer.t
            probe.loss_and_grads(mb, lam)
            raw = probe.flat_grads.copy()
            slips = {k: _variant_grads(probe, mb, lam, k) for k in
                     ("clip_mask", "entropy_sign", "no_vf_coef", "value_min",
                      "value_grad_per_row", "entropy_grad_per_row",
                      "value_unclipped" if clip_vloss else "value_clipped_off")}
            expected = REFERENCES[check](ref, {k: v.copy() for k, v in mb.items()}, lam.copy())
            kept = {k: v.copy() for k, v in mb.items()}
            blocked = []
            if fn is not REFERENCES[check]:
                for name in UPDATE_IT_YOURSELF:
                    setattr(mine, name, _refuse(f"PPO.{name}"))
                    blocked.append((mine, name))
                mine.optimizer.step = _refuse("Adam.step")
                blocked.append((mine.optimizer, "step"))
            try:
                got = call_checked(where, one_blas_thread(fn),
                                   {"agent": mine, "mb": mb, "lam": lam.copy()})
            finally:
                for owner, name in blocked:
                    delattr(owner, name)
            for k, v in kept.items():
                if not same(v, mb[k]):
                    raise ExerciseError(f"{where}: your code changed its input mb[{k!r}]; work "
                                        "on a copy (x = x.copy()) or build new arrays")
            _compare_update(where, ref, mine, probe, expected, got, mb, lam, raw, before, slips,
                            (m0, v0, t0))
    return f"{check}: passed on {len(cases)} random cases"


def _refuse(name):
    def refused(*args, **kwargs):
        raise ExerciseError(f"stage 2 asks you to write what {name} does yourself; call the "
                            "networks' forward and backward and Categorical's methods instead")
    return refused


def _loss_variants(agent, mb, lam, expected):
    """``name -> (policy_loss, value_loss, loss)`` of the slips that show in the loss terms."""
    from ...core.distributions import Categorical
    cfg = agent.config
    rhat = weighted_advantage(mb["advantages"], lam, cfg.adv_norm)
    obs = np.asarray(mb["obs"], dtype=agent.dtype)
    new_log_prob = Categorical(agent.actor.forward(obs)).log_prob(mb["actions"])
    ratio = np.exp(new_log_prob - mb["log_probs"])
    l1, l2 = -rhat * ratio, -rhat * np.clip(ratio, 1.0 - cfg.clip_coef, 1.0 + cfg.clip_coef)
    v = agent.critic.forward(obs)
    sq = (v - mb["returns"]) ** 2
    sq_clip = (mb["values"] + np.clip(v - mb["values"], -cfg.clip_coef, cfg.clip_coef)
               - mb["returns"]) ** 2
    pg, vl, ent = expected[0], expected[1], expected[2]
    return {"surrogate_max": np.mean(np.minimum(l1, l2)),
            "surrogate_unclipped": np.mean(l1),
            "value_unclipped" if cfg.clip_vloss else "value_clipped_off":
                0.5 * np.mean(np.maximum(sq, sq_clip) if not cfg.clip_vloss else sq),
            "value_min": 0.5 * np.mean(np.minimum(sq, sq_clip)) if cfg.clip_vloss else None,
            "entropy_sign": pg + cfg.ent_coef * ent + cfg.vf_coef * vl,
            "no_vf_coef": pg - cfg.ent_coef * ent + vl}


def _compare_update(where, ref, mine, probe, expected, got, mb, lam, raw, before, slips, adam0):
    if not isinstance(got, (tuple, list)) or len(got) != len(UPDATE_NAMES):
        what = f"{len(got)} values" if isinstance(got, (tuple, list)) else f"a {type(got).__name__}"
        raise ExerciseError(f"{where}: your function returned {what}, expected a tuple "
                            f"({', '.join(UPDATE_NAMES)})")
    # the loss terms at the state before the step: the probe agent holds it
    variants = None
    # the loss terms, then the gradients, then grad_norm (a wrong gradient has a wrong norm too,
    # and the gradient's message says more), then the step
    for name, e, g in zip(UPDATE_NAMES[:4], expected, got):
        problem = mismatch(name, e, g, 0.0, 0.0)
        if not problem:
            continue
        hint = ""
        if name in ("policy_loss", "value_loss", "loss"):
            if variants is None:
                variants = _loss_variants(probe, mb, lam, expected)
            for slip, out in variants.items():
                if out is not None and _target(slip) == name and _close(out, g) \
                        and not _close(out, e):
                    hint = _slip_of(slip)
                    break
        if not hint and _close(e, g):
            hint = _UPDATE_ROUNDING
        raise ExerciseError(f"{where}: {problem}{hint}")
    cfg = ref.config
    clipped = ref.flat_grads
    grad_slips = [("not_clipped", raw),
                  ("per_tensor_clip", np.concatenate([
                      _clip_global(raw[a:b], cfg.max_grad_norm)
                      for _, a, b, _ in _parameter_arrays(ref)])),
                  ("no_zero_grad", _clip_global(before + raw, cfg.max_grad_norm))]
    grad_slips += [(k, _clip_global(g, cfg.max_grad_norm)) for k, g in slips.items()]
    _flat_difference(where, "the clipped gradients in agent.flat_grads", ref, clipped,
                     mine.flat_grads, grad_slips,
                     scaled=(raw, _float_or(got[4], expected[4]), cfg.max_grad_norm))
    problem = mismatch("grad_norm", expected[4], got[4], 0.0, 0.0)
    if problem:
        e, g = expected[4], got[4]
        hint = (_slip_of("norm_after_clip") if _close(g, min(e, ref.config.max_grad_norm))
                and not _close(g, e) else _UPDATE_ROUNDING if _close(e, g) else "")
        raise ExerciseError(f"{where}: {problem}{hint}")
    m0, v0, t0 = adam0
    opt = ref.optimizer
    b1, b2 = opt.betas
    m1, v1 = b1 * m0 + (1 - b1) * clipped, b2 * v0 + (1 - b2) * (clipped * clipped)
    p0 = probe.flat_params
    step = opt.lr * m1 / (np.sqrt(v1) + opt.eps)
    t = t0 + 1
    full = opt.lr * (m1 / (1 - b1 ** t)) / (np.sqrt(v1 / (1 - b2 ** t)) + opt.eps)
    _flat_difference(where, "the parameters after the step", ref, ref.flat_params,
                     mine.flat_params, [("no_bias_correction", p0 - step), ("ascent", p0 + full)])
    if mine.optimizer.t != opt.t:
        raise ExerciseError(f"{where}: agent.optimizer.t is {mine.optimizer.t}, expected {opt.t} "
                            "(Adam counts its steps, one per minibatch; the bias correction "
                            "reads the count)")
    for name, a, b in (("m[0]", opt.m[0], mine.optimizer.m[0]), ("v[0]", opt.v[0], mine.optimizer.v[0])):
        _flat_difference(where, f"Adam's moment agent.optimizer.{name}", ref, a, b, [])


def _close(a, b):
    """Two numbers equal to within rounding."""
    try:
        a, b = float(a), float(b)
    except (TypeError, ValueError):
        return False
    return abs(a - b) <= 1e-10 * max(abs(a), abs(b), 1e-300)


def _target(slip):
    return {"surrogate_max": "policy_loss", "surrogate_unclipped": "policy_loss",
            "value_unclipped": "value_loss", "value_clipped_off": "value_loss",
            "value_min": "value_loss", "entropy_sign": "loss", "no_vf_coef": "loss"}[slip]
