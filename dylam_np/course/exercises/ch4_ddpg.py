"""Chapter 4's exercises on Algorithm 3: the critic's loss and gradient (Eq. 4.10) and the actor's (Eq. 4.11).

Each ``check_*`` runs the student's function and the library's on the same seeded inputs
(``checking.py`` says how); ``REFERENCES`` maps each to the library code it compares with."""
import copy

import numpy as np

from .checking import REFERENCES, ExerciseError, call_checked, compare_outputs


from ...core.ddpg import actor_loss_and_grad as _lib_actor_loss, critic_loss_and_grad as _lib_critic_loss
from ...core.nn import MLP as _MLP
from .checking import unchanged

REFERENCES.update({
    "check_critic_loss_and_grad": lambda *args: _lib_critic_loss(*args)[0],
    "check_actor_loss_and_grad": _lib_actor_loss,
})


def _ch4_networks(rng, obs_dim, act_dim, n_heads, hidden, activation):
    """A DDPG actor ``mu(s)`` (tanh output) and an N-head critic ``Q(s, a)``, biases not 0."""
    actor = _MLP([obs_dim, *hidden, act_dim], activation, output_activation="tanh", rng=rng)
    critic = _MLP([obs_dim + act_dim, *hidden, n_heads], activation, rng=rng)
    for net in (actor, critic):
        for layer in net.linears:
            layer.b += rng.normal(0.0, 0.3, layer.b.shape)
    return actor, critic


def _ch4_stale(rng, *nets):
    """Fill every parameter gradient with noise: what an earlier step left behind."""
    for net in nets:
        for g in net.grads():
            g[...] = rng.standard_normal(g.shape)


def _ch4_grad_names(owner, net):
    """``actor dW1``, ``actor db1``, ``actor dW2``, ...: ``net.grads()`` by layer."""
    return [f"{owner} d{p}{k}" for k in range(1, len(net.linears) + 1) for p in ("W", "b")]


def _ch4_check_net(where, owner, net, kept, ids, expected=None, why=""):
    """The gradients of ``net`` after the student's call: the same arrays as before (an
    optimiser holds them), equal to ``expected``'s if given, else unchanged (``kept``, a
    copy from before the call); and its parameters unchanged."""
    names = _ch4_grad_names(owner, net)
    for name, g, before in zip(names, net.grads(), ids):
        if id(g) != before:
            raise ExerciseError(f"{where}: your code replaced the array of {name} with a new "
                                "one, and an optimiser holds the old one; write into it "
                                f"({owner}.zero_grad(), then {owner}.backward(...))")
    for p, (g, g0, w, w0) in enumerate(zip(net.grads(), kept.grads(), net.params(),
                                           kept.params())):
        if not np.array_equal(w, w0):
            raise ExerciseError(f"{where}: your code changed the {owner}'s parameters "
                                f"({names[p][len(owner) + 2:]}); compute the gradient only, "
                                "the optimiser takes the step")
        if expected is None and not np.array_equal(g, g0):
            raise ExerciseError(f"{where}: your code changed {names[p]}, the {owner}'s "
                                f"gradient; {why}")
    if expected is not None:
        for name, e, g in zip(names, expected.grads(), net.grads()):
            compare_outputs(where, (name,), e, g)


def _name_the_sign(compare, equation):
    """Run ``compare()``; a failure that reports a sign flip also says where the sign comes
    from (``equation``)."""
    try:
        compare()
    except ExerciseError as err:
        if "a sign flip" not in str(err):
            raise
        raise ExerciseError(f"{err} ({equation})") from None


_CRITIC_SIGN = ("Eq. 4.10: the loss is the mean of (y - Q_j)^2, so dloss/dQ_bj = 2 (Q_bj - "
                "y_bj) / (B N): Q minus the target, not the target minus Q")
_ACTOR_SIGN = ("Eq. 4.11: the actor climbs sum_j lam_j Q_j, so its loss is minus the batch mean, "
               "-(1/B) sum_b sum_j lam_j Q_j(s_b, mu(s_b)), and dloss/dQ_bj = -lam_j / B")


def check_critic_loss_and_grad(fn, seed=0):
    """``fn(critic, critic_target, actor_target, batch, gamma) -> loss``, Eq. (4.10) for an
    N-head critic, as ``core.ddpg.critic_loss_and_grad`` computes it (its first output).

    ``batch``: ``obs[B, obs_dim]``, ``action[B, act_dim]``, ``reward[B, N]``,
    ``next_obs[B, obs_dim]``, ``terminated[B]`` (0.0 or 1.0). Targets from the target
    networks, ``y[b, j] = r[b, j] + gamma (1 - terminated[b]) Q'_j(s'_b, mu'(s'_b))``; the
    loss ``mean over b and j of (y - Q_j(s_b, a_b))^2`` (the mean of the N losses L_j), a
    float; ``dloss/dw`` left in ``critic.grads()``, which hold an earlier step's gradients
    when ``fn`` is called (``zero_grad`` first). The targets are constants: the target
    networks get no gradient, and no network's parameters change.
    """
    check = "check_critic_loss_and_grad"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    cases = [("B=8, N=3, some transitions terminal", 8, 3, 2, 3, (16,), "tanh", 0.99, 0.4),
             ("B=1, N=1: one transition, one head", 1, 2, 1, 1, (4,), "tanh", 0.9, 0.0),
             ("B=6, N=2, every transition terminal", 6, 2, 2, 2, (8,), "tanh", 0.99, 1.0),
             ("B=5, N=4, gamma=0", 5, 3, 2, 4, (8,), "relu", 0.0, 0.4),
             ("B=12, N=2, two hidden layers, ReLU", 12, 4, 2, 2, (16, 8), "relu", 0.95, 0.25)]
    for k, (label, B, obs_dim, act_dim, n, hidden, act, gamma, p_end) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        actor, critic = _ch4_networks(rng, obs_dim, act_dim, n, hidden, act)
        actor_target, critic_target = copy.deepcopy(actor), copy.deepcopy(critic)
        for p in actor_target.params() + critic_target.params():  # targets lag the online nets
            p += rng.normal(0.0, 0.2, p.shape)
        _ch4_stale(rng, critic, critic_target, actor_target)
        terminated = (rng.random(B) < p_end).astype(float)
        if label.startswith("B=8"):
            terminated[:2] = [1.0, 0.0]
        batch = {"obs": rng.standard_normal((B, obs_dim)),
                 "action": rng.uniform(-1, 1, (B, act_dim)),
                 "reward": rng.standard_normal((B, n)),
                 "next_obs": rng.standard_normal((B, obs_dim)), "terminated": terminated}
        args = {"critic": critic, "critic_target": critic_target, "actor_target": actor_target,
                "batch": batch, "gamma": gamma}
        ref = copy.deepcopy(args)
        expected = REFERENCES[check](*ref.values())
        kept = copy.deepcopy(args)
        ids = {name: [id(g) for g in args[name].grads()]
               for name in ("critic", "critic_target", "actor_target")}
        got = call_checked(where, fn, args)
        unchanged(where, {f'batch["{key}"]': v for key, v in batch.items()},
                   {f'batch["{key}"]': v for key, v in kept["batch"].items()})
        _name_the_sign(lambda: compare_outputs(where, ("loss",), expected, got), _CRITIC_SIGN)
        _name_the_sign(lambda: _ch4_check_net(where, "critic", critic, kept["critic"],
                                              ids["critic"], ref["critic"]), _CRITIC_SIGN)
        for owner in ("critic_target", "actor_target"):
            _ch4_check_net(where, owner, args[owner], kept[owner], ids[owner],
                           why="the targets y are constants of the loss: the target networks "
                               "get no gradient (forward passes only)")
    return f"{check}: passed on {len(cases)} random cases"


def check_actor_loss_and_grad(fn, seed=0):
    """``fn(actor, critic, obs, lam) -> loss``, Eq. (4.11) for an N-head critic, as
    ``core.ddpg.actor_loss_and_grad`` computes it.

    ``obs[B, obs_dim]``, ``lam[N]``; the loss ``-mean over b of sum_j lam_j Q_j(s_b,
    mu(s_b))`` (a float), and ``dloss/dtheta`` left in ``actor.grads()``, which hold an
    earlier step's gradients when ``fn`` is called (``zero_grad`` first): the chain rule of
    Eq. (2.11), ``dloss/dQ_bj = -lam_j / B`` back through the critic to its action inputs,
    then through the actor. The critic's gradients are left as they are (Eq. 4.11 trains
    the actor only: ``critic.backward(..., param_grads=False)``), and no parameter changes.
    """
    check = "check_actor_loss_and_grad"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    cases = [("B=8, N=3", 8, 3, 2, 3, (16,), "tanh", None),
             ("B=1, N=1: one state, one head", 1, 1, 1, 1, (4,), "tanh", [1.0]),
             ("B=6, N=4, ReLU, a zero weight", 6, 4, 2, 4, (8,), "relu", [0.0, 0.5, 0.3, 0.2]),
             ("B=5, N=2, weights off the simplex", 5, 2, 3, 2, (8,), "tanh", [0.7, -0.4]),
             ("B=4, N=3, every weight 0: no gradient", 4, 3, 2, 3, (8,), "tanh", [0.0] * 3),
             ("B=16, N=3, two hidden layers", 16, 5, 2, 3, (16, 8), "tanh", None)]
    for k, (label, B, obs_dim, act_dim, n, hidden, act, lam) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        actor, critic = _ch4_networks(rng, obs_dim, act_dim, n, hidden, act)
        _ch4_stale(rng, actor, critic)
        lam = rng.dirichlet(np.ones(n)) if lam is None else np.array(lam, dtype=float)
        args = {"actor": actor, "critic": critic, "obs": rng.standard_normal((B, obs_dim)),
                "lam": lam}
        ref = copy.deepcopy(args)
        expected = REFERENCES[check](*ref.values())
        kept = copy.deepcopy(args)
        ids = {name: [id(g) for g in args[name].grads()] for name in ("actor", "critic")}
        got = call_checked(where, fn, args)
        _name_the_sign(lambda: compare_outputs(where, ("loss",), expected, got), _ACTOR_SIGN)
        _name_the_sign(lambda: _ch4_check_net(where, "actor", actor, kept["actor"], ids["actor"],
                                              ref["actor"]), _ACTOR_SIGN)
        _ch4_check_net(where, "critic", critic, kept["critic"], ids["critic"],
                       why="Eq. 4.11 trains the actor only: go back through the critic with "
                           "critic.backward(..., param_grads=False)")
    return f"{check}: passed on {len(cases)} random cases"
