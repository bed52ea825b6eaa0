"""The presets of ``python -m dylam_np.train`` and where each departs from the thesis.

``PRESETS`` are ready-made experiments. ``THESIS`` holds what the thesis prints for each of
their environments (Table 3 for Lunar Lander, whose values are ``PPOConfig``'s defaults;
Table 2 for the soccer task, ``core.hyperparams.table2_preset()``), so ``departures`` can compute, for a
preset or for any resolved configuration, every value that differs from the thesis's;
``ERRATA`` names the docs/errata.md entry that explains each of a preset's departures
(``tests/test_presets.py`` checks that every departure has one and that the entry names the
preset). The help of ``train`` (``preset_lines``, ``option_help``) and ``--dry-run``
(``dry_run.py``) are written from these tables, so they cannot go stale.
"""
import textwrap

from ..weighting import METHODS

#: The soccer presets' DDPG settings, sized for ~12 minutes per 1M-step run of the single
#: robot, two runs on two cores (docs/errata.md 19, 20): the exploration schedule ten times
#: faster than Table 2's, 2 x 128 networks, learning rates 3e-4 (actor) and 1e-3 (critic).
SOCCER_CPU = {"sigma_decay_every": 300, "actor_hidden": (128, 128),
              "critic_hidden": (128, 128), "actor_lr": 3e-4, "critic_lr": 1e-3}

PRESETS = {
    # The main job: the thesis's settings plus, for DyLam, the three levers of the Lunar
    # Lander study (docs/results.md): each component's advantage standardised before
    # weighting, a floor of 0.02 under every weight, and no smoothing of the returns
    # (tau = 0; docs/errata.md entries 37-39). The advantage normalisation applies to every
    # method that weights the components (static weights and DyLam's rivals too, so that
    # comparisons differ only in the weights); --weighting scalar is the thesis's PPO.
    "lunar": {
        "env": "dylam/LunarLanderStrat-v0",
        "total_steps": 2_000_000,
        "tau": 0.0,
        "queue_len": 10,
        "floor": 0.02,
        "dylam_algo_config": {"adv_norm": "component"},
    },
    # Table 3 and Section 5.2.3 as printed: what the reproduction of Figs. 15-17 and 19 uses.
    "lunar-thesis": {
        "env": "dylam/LunarLanderStrat-v0",
        "total_steps": 2_000_000,
        "tau": 0.995,
        "queue_len": 10,
    },
    "soccer": {
        "env": "dylam/VSSStrat-v0",
        "total_steps": 1_000_000,
        "tau": 0.0,
        "queue_len": 10,
        "algo_config": dict(SOCCER_CPU),
    },
    # Table 2 as printed (ddpg.table2_preset), DyLam's smoothing 0.99999 and the ~8M steps
    # of the thesis's soccer curves. Hours per run on a CPU; here for fidelity.
    "soccer-table2": {
        "env": "dylam/VSSStrat-v0",
        "total_steps": 8_000_000,
        "tau": 0.99999,
        "queue_len": 10,
        "algo_config": "table2",
    },
    # The thesis's setting, rSoccer's VSS-v0: the controlled robot among 2 team-mates and 3
    # opponents, all five driven by rSoccer's Ornstein-Uhlenbeck wheel commands, with the
    # soccer preset's DDPG settings (docs/errata.md 44) and twice its budget.
    "soccer-vss": {
        "env": "dylam/VSSStrat3v3-v0",
        "total_steps": 2_000_000,
        "tau": 0.0,
        "queue_len": 10,
        "algo_config": dict(SOCCER_CPU),
    },
    # Table 2 as printed in that setting: the thesis's own configuration, one preset away.
    "soccer-vss-table2": {
        "env": "dylam/VSSStrat3v3-v0",
        "total_steps": 8_000_000,
        "tau": 0.99999,
        "queue_len": 10,
        "algo_config": "table2",
    },
}
DEFAULTS = {"total_steps": 1_000_000, "tau": 0.0, "queue_len": 10, "seed": 1,
            "checkpoint_every": 100_000}
#: With ``--env`` DyLam's smoothing defaults to 0, as in every preset of the project's
#: own (errata 39): with the thesis's 0.995 the smoothed return has a time constant of about
#: 200 weight updates, so over a short run the weights lag far behind the returns.


def preset_tau(preset):
    """DyLam's smoothing factor tau of Eq. 4.5 for a run of ``preset`` (``{}`` for an
    ``--env`` run): the preset's, else ``DEFAULTS["tau"]``."""
    return preset.get("tau", DEFAULTS["tau"])

#: What each preset is, in a few words (its budget is added and its departures computed).
ABOUT = {
    "lunar": "the main job: PPO + DyLam on Lunar Lander",
    "lunar-thesis": "Table 3 and Section 5.2.3 as printed; the reproduction of the thesis's "
                    "figures uses it",
    "soccer": "DDPG + DyLam on the reduced robot soccer, sized for a CPU (about 12 minutes "
              "a run)",
    "soccer-table2": "Table 2 as printed on the robot soccer (hours per run)",
    "soccer-vss": "DDPG + DyLam in the thesis's soccer setting, 3 against 3 as rSoccer's "
                  "VSS-v0 (2 team-mates and 3 opponents on random Ornstein-Uhlenbeck wheel "
                  "commands), with the soccer preset's settings",
    "soccer-vss-table2": "Table 2 as printed in the thesis's soccer setting, 3 against 3 "
                         "(hours per run)",
}


def about(name):
    """What preset ``name`` is, with its budget: ``the main job: ...; 2M steps``."""
    return f"{ABOUT[name]}; {PRESETS[name]['total_steps'] / 1e6:g}M steps"


#: The thesis's values for each environment a preset trains on: the table they are printed
#: in, the algorithm, DyLam's smoothing and queue length, where the DyLam ranges are (the
#: environment declares them), and the hyperparameters (``thesis_algo_config``). The thesis
#: has no floor under the weights, and its Rhat is normalised as ``adv_norm`` "weighted"
#: reads it (docs/errata.md entry 7).
THESIS = {
    "dylam/LunarLanderStrat-v0": {"table": "Table 3", "algo": "ppo", "tau": 0.995,
                                  "queue_len": 10, "floor": 0.0, "ranges": "Section 5.1.2"},
    "dylam/VSSStrat-v0": {"table": "Table 2", "algo": "ddpg", "tau": 0.99999,
                          "queue_len": 10, "floor": 0.0, "ranges": "Section 5.1.1"},
    "dylam/VSSStrat3v3-v0": {"table": "Table 2", "algo": "ddpg", "tau": 0.99999,
                             "queue_len": 10, "floor": 0.0, "ranges": "Section 5.1.1"},
}

#: The docs/errata.md entry behind each of a preset's departures from ``THESIS``, by
#: setting (``tau``, ``floor``, ``queue_len``, ``ranges`` or a hyperparameter's field).
ERRATA = {
    "lunar": {"adv_norm": 38, "floor": 37, "tau": 39},
    "lunar-thesis": {},
    "soccer": {"tau": 22, "sigma_decay_every": 20, "actor_hidden": 19, "critic_hidden": 19,
               "actor_lr": 19, "critic_lr": 19, "buffer_size": 19, "learning_starts": 19,
               "env_steps_per_update": 31},
    "soccer-table2": {},
    "soccer-vss": {key: 44 for key in ("tau", "sigma_decay_every", "actor_hidden",
                                       "critic_hidden", "actor_lr", "critic_lr", "buffer_size",
                                       "learning_starts", "env_steps_per_update")},
    "soccer-vss-table2": {},
}
#: ``--ranges auto`` is beyond the thesis (Section 6.3 names hand-set ranges a limitation).
AUTO_RANGES_ERRATUM = 35


def preset_saved(preset, weighting="dylam"):
    """The hyperparameter values a preset (a dict of ``PRESETS``) sets for ``weighting``,
    None for none (``dylam_algo_config`` applies to DyLam runs only)."""
    saved = preset.get("algo_config")
    if saved == "table2":
        from ..core.ddpg import table2_preset
        saved = table2_preset().to_dict()
    if METHODS[weighting].vector and "dylam_algo_config" in preset:
        saved = dict(saved or {}, **preset["dylam_algo_config"])
    return saved


def _config_class(algo):
    if algo == "ppo":
        from ..core.ppo import PPOConfig
        return PPOConfig
    from ..core.ddpg import DDPGConfig
    return DDPGConfig


def preset_algo_config(name, weighting="dylam"):
    """The hyperparameters a preset gives a new run of ``weighting``, as ``to_dict()``."""
    preset = PRESETS[name]
    algo = THESIS[preset["env"]]["algo"]
    return _config_class(algo)(**(preset_saved(preset, weighting) or {})).to_dict()


def thesis_algo_config(env):
    """The hyperparameters the thesis prints for ``env`` as ``to_dict()`` (None for an
    environment the thesis does not train on): Table 3 is ``PPOConfig()``, Table 2
    ``core.hyperparams.table2_preset()``."""
    if env not in THESIS:
        return None
    if THESIS[env]["algo"] == "ppo":
        return _config_class("ppo")().to_dict()
    from ..core.ddpg import table2_preset
    return table2_preset().to_dict()


def preset_config(name, weighting="dylam"):
    """The settings of a new run of preset ``name`` that ``departures`` compares (what
    ``runs.run_config.resolve_config`` gives it, without an environment to probe)."""
    preset = PRESETS[name]
    return {"env": preset["env"], "weighting": weighting, "tau": preset["tau"],
            "queue_len": preset["queue_len"], "floor": preset.get("floor", 0.0),
            "ranges": preset.get("ranges"), "algo_config": preset_algo_config(name, weighting)}


def fmt(value):
    """A setting as the command line writes it: 0 and 0.995, 128,128, true."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (list, tuple)):
        return ",".join(fmt(v) for v in value)
    return str(value)


def erratum(env, key, value):
    """The errata entry of the preset of ``env`` whose ``key`` is ``value``, or None."""
    for name, preset in PRESETS.items():
        if preset["env"] == env and key in ERRATA[name]:
            own = preset_config(name)
            mine = own["algo_config"].get(key, own.get(key))
            if fmt(mine) == fmt(value):
                return ERRATA[name][key]
    return None


def departures(config, declared_ranges=None):
    """Where a configuration departs from the thesis: ``(key, value, thesis_value, entry)``
    per setting, ``entry`` the errata number when a preset explains it (else None: a value
    given on the command line). ``config`` is a resolved configuration (or
    ``preset_config``); ``declared_ranges`` the environment's (the thesis's) ranges, to
    compare explicit ``ranges`` with. Empty for an environment the thesis does not use."""
    env = config["env"]
    if env not in THESIS:
        return []
    thesis = THESIS[env]
    found = []
    options = METHODS[config["weighting"]].options
    for key in ("tau", "queue_len", "floor"):
        if key in options and config[key] != thesis[key]:
            found.append((key, config[key], thesis[key]))
    if "ranges" in options:
        ranges = config.get("ranges")
        if ranges == "auto":
            found.append(("ranges", "auto", thesis["ranges"]))
        elif ranges is not None and declared_ranges is not None and \
                fmt(ranges) != fmt(declared_ranges):
            found.append(("ranges", ",".join(f"{a:g}:{b:g}" for a, b in zip(*ranges)),
                          thesis["ranges"]))
    reference = thesis_algo_config(env)
    for key, value in config["algo_config"].items():
        if key in reference and fmt(value) != fmt(reference[key]):
            found.append((key, value, reference[key]))
    return [(key, value, was, AUTO_RANGES_ERRATUM if value == "auto" else
             erratum(env, key, value)) for key, value, was in found]


def describe(key, value, was, entry, table):
    """One departure in words: ``tau 0 (Table 3: 0.995; errata 39)``."""
    where = f"errata {entry}" if entry else "set on the command line"
    if key == "ranges" and value == "auto":
        return f"ranges auto (beyond the thesis, whose ranges are in {was}; {where})"
    thesis = {"floor": "the thesis has no floor", "ranges": f"the thesis's: {was}",
              "adv_norm": f"thesis: {fmt(was)}, as errata 7 reads it"}.get(
        key, f"{table}: {fmt(was)}")
    return f"{key} {fmt(value)} ({thesis}; {where})"


def preset_lines(width=79):
    """The help's list of presets, one entry each: what it is and where it departs from the
    thesis, with the errata entries."""
    lines = ["presets:"]
    for name in PRESETS:
        table = THESIS[PRESETS[name]["env"]]["table"]
        found = departures(preset_config(name))
        text = f"{about(name)}. No departure from {table}."
        if found:
            only = "" if departures(preset_config(name, "scalar")) else \
                f" for weighted runs (its scalar runs are {table}'s)"
            text = (f"{about(name)}. Departs from {table}{only}: "
                    + "; ".join(describe(*d, table) for d in found) + ".")
        lines += textwrap.wrap(text, width, initial_indent=f"  {name:<14} ",
                               subsequent_indent=" " * 17, break_on_hyphens=False)
    return "\n".join(lines)


def option_help(key):
    """``default: ...`` of ``--tau``, ``--floor``, ``--adv-norm`` or ``--ranges`` for every
    preset, each marked where it is not the thesis's (with its errata entry)."""
    if key == "ranges":
        groups = {}
        for name, preset in PRESETS.items():
            value = PRESETS[name].get("ranges")
            text = (f"{fmt(value)} (set by the preset)" if value is not None else
                    f"the environment's, the thesis's ({THESIS[preset['env']]['ranges']})")
            groups.setdefault(text, []).append(name)
        return ("default: " + "; ".join(f"{', '.join(names)} {text}"
                                        for text, names in groups.items())
                + f"; with --env, the environment's reward_ranges; 'auto' estimates them "
                  f"from the run's own episodes, beyond the thesis (errata {AUTO_RANGES_ERRATUM})")
    parts = []
    for name, preset in PRESETS.items():
        thesis = THESIS[preset["env"]]
        own = preset_config(name)
        if key == "adv_norm" and thesis["algo"] != "ppo":
            parts.append(f"{name} none (DDPG)")
            continue
        if key == "adv_norm":
            value, was = own["algo_config"][key], thesis_algo_config(preset["env"])[key]
        else:
            value, was = own[key], thesis[key]
        if fmt(value) == fmt(was):
            parts.append(f"{name} {fmt(value)}")
            continue
        beyond = {"floor": "beyond the thesis, which has none",
                  "adv_norm": f"thesis: {fmt(was)}, as errata 7 reads it"}
        thesis_says = beyond.get(key, f"thesis {thesis['table']}: {fmt(was)}")
        parts.append(f"{name} {fmt(value)} ({thesis_says}; errata {ERRATA[name][key]})")
    with_env = {"tau": f'{DEFAULTS["tau"]:g} (errata 39)', "floor": 0.0, "adv_norm": "weighted"}[key]
    dylam_only = " (weighted runs; scalar runs: weighted)" if key == "adv_norm" else ""
    return (f"default{dylam_only}: " + ", ".join(parts) + f"; with --env, {fmt(with_env)}; "
            "unmarked values are the thesis's")
