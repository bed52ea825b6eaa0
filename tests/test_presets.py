"""The presets' departures from the thesis, where users meet them (issue 18, item 4): the
help of ``train`` lists every preset with its departures and errata entries, and ``--tau``,
``--floor``, ``--adv-norm`` and ``--ranges`` state each preset's default and whether it is
the thesis's. The expected values are read from ``PRESETS`` here, not from the help's own
tables, and every errata number is checked against docs/errata.md."""
import os
import re

import pytest

from dylam_np.runs import options, run_config as cli, presets
from dylam_np.runs.presets import ERRATA, PRESETS, THESIS

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def errata_entries():
    """docs/errata.md's numbered entries: number -> text."""
    with open(os.path.join(ROOT, "docs", "errata.md")) as f:
        text = f.read()
    parts = re.split(r"^(\d+)\. ", text, flags=re.M)
    return {int(n): body for n, body in zip(parts[1::2], parts[2::2])}


def flat(text):
    return " ".join(text.split())


def option_helps(parser=None):
    """Each option's help as ``--help`` prints it, whitespace folded: dest -> text."""
    parser = parser or options.train_parser()
    text = flat(parser.format_help())
    found = {}
    for action in parser._actions:
        if action.help and action.option_strings:
            found[action.dest] = flat(action.help)
            assert found[action.dest] in text  # as printed, unbroken (no name split at "-")
    return found, text


def dylam_value(name, key):
    preset = PRESETS[name]
    if key == "adv_norm":
        return preset.get("dylam_algo_config", {}).get("adv_norm", "weighted")
    return preset.get(key, {"floor": 0.0}.get(key))


@pytest.mark.parametrize("key, thesis", [("tau", None), ("floor", 0.0), ("adv_norm", "weighted")])
def test_the_help_states_every_presets_default_and_whether_it_is_the_thesiss(key, thesis):
    helps, _ = option_helps()
    text = helps[key]
    for name, preset in PRESETS.items():
        table = THESIS[preset["env"]]["table"]
        if key == "adv_norm" and THESIS[preset["env"]]["algo"] != "ppo":
            assert f"{name} none (DDPG)" in text
            continue
        value = dylam_value(name, key)
        was = THESIS[preset["env"]]["tau"] if key == "tau" else thesis
        shown = f"{value:g}" if isinstance(value, float) else value
        if value == was:  # the thesis's: unmarked
            assert re.search(rf"(^|, |: ){re.escape(name)} {re.escape(shown)}(,|;)", text), \
                (name, text)
        else:
            entry = ERRATA[name][key]
            said = {"floor": "beyond the thesis, which has none",
                    "adv_norm": "thesis: weighted, as errata 7 reads it"}.get(key)
            said = said or f"thesis {table}: {was:g}"
            assert f"{name} {shown} ({said}; errata {entry})" in text, (name, text)
    assert "unmarked values are the thesis's" in text


def test_the_brief_s_example_of_the_tau_help():
    helps, _ = option_helps()
    assert helps["tau"].startswith(
        "DyLam smoothing factor of Eq. 4.5, in [0, 1); default: lunar 0 (thesis Table 3: 0.995; "
        "errata 39), lunar-thesis 0.995, soccer 0 (thesis Table 2: 0.99999; errata 22), "
        "soccer-table2 0.99999, soccer-vss 0 (thesis Table 2: 0.99999; errata 44), "
        "soccer-vss-table2 0.99999; with --env, 0 (errata 39)")


def test_ranges_auto_is_marked_as_beyond_the_thesis():
    helps, _ = option_helps()
    text = helps["ranges"]
    assert "'auto' estimates them from the run's own episodes, beyond the thesis (errata 35)" \
        in text
    for name, preset in PRESETS.items():
        assert name in text and THESIS[preset["env"]]["ranges"] in text
    assert "`--ranges auto`" in errata_entries()[35]


def preset_entries(help_text):
    """The help's list of presets: name -> its entry, whitespace folded (an entry starts
    with the name, indented by two, and goes on with the lines indented further)."""
    entries, name = {}, None
    for line in help_text.split("presets:\n", 1)[1].splitlines():
        m = re.match(r"^  (\S+) +(.*)$", line)
        if m:
            name = m.group(1)
            entries[name] = m.group(2)
        elif line.startswith("   ") and name:
            entries[name] += " " + line.strip()
    return entries


def test_the_help_lists_every_preset_with_its_departures_and_errata():
    entries = preset_entries(options.train_parser().format_help())
    assert sorted(entries) == sorted(PRESETS)
    for name, preset in PRESETS.items():
        entry, table = entries[name], THESIS[preset["env"]]["table"]
        assert f"{preset['total_steps'] / 1e6:g}M steps" in entry
        if ERRATA[name]:
            assert f"Departs from {table}" in entry, entry
            for key, n in ERRATA[name].items():
                assert re.search(rf"{key} \S+ \([^)]*errata {n}\)", entry), (name, key, entry)
        else:
            assert f"No departure from {table}" in entry, entry
    for piece in ("tau 0 (Table 3: 0.995; errata 39)", "floor 0.02 (the thesis has no floor; "
                  "errata 37)", "adv_norm component (thesis: weighted, as errata 7 reads it; "
                  "errata 38)", "for weighted runs (its scalar runs are Table 3's)"):
        assert piece in entries["lunar"]
    for piece in ("tau 0 (Table 2: 0.99999; errata 22)", "sigma_decay_every 300 (Table 2: 3000; "
                  "errata 20)", "actor_hidden 128,128 (Table 2: 256,256,512,512,256; errata 19)"):
        assert piece in entries["soccer"]
    for piece in ("tau 0 (Table 2: 0.99999; errata 44)", "sigma_decay_every 300 (Table 2: 3000; "
                  "errata 44)", "2M steps"):
        assert piece in entries["soccer-vss"]
    assert "No departure from Table 2" in entries["soccer-vss-table2"]


def test_the_soccer_vss_preset_is_the_soccer_preset_in_the_three_against_three_setting():
    """Same learner as ``soccer`` (so a difference between the two settings is the other
    robots'), 2M steps, on the registered 3-against-3 environment; its Table 2 twin is one
    preset away."""
    import gymnasium as gym
    import envs  # noqa: F401
    vss, soccer = PRESETS["soccer-vss"], PRESETS["soccer"]
    assert vss["env"] == "dylam/VSSStrat3v3-v0" and vss["total_steps"] == 2_000_000
    assert gym.spec(vss["env"]).kwargs == {"n_teammates": 2, "n_opponents": 3}
    for key in ("tau", "queue_len", "algo_config"):
        assert vss[key] == soccer[key]
    assert presets.preset_algo_config("soccer-vss") == presets.preset_algo_config("soccer")
    assert THESIS[vss["env"]] == THESIS[soccer["env"]]
    twin = PRESETS["soccer-vss-table2"]
    assert twin["env"] == vss["env"]
    assert {k: v for k, v in twin.items() if k != "env"} == \
        {k: v for k, v in PRESETS["soccer-table2"].items() if k != "env"}
    entry = errata_entries()[44]
    for other in (19, 20, 22, 31):
        assert f"entry {other})" in entry


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_departure_has_an_errata_entry_that_names_the_preset(name):
    """Computed from the values: a preset that changes a setting needs its errata entry, and
    an entry listed for a setting that no longer departs is stale."""
    found = presets.departures(presets.preset_config(name))
    assert {key for key, *_ in found} == set(ERRATA[name]), found
    entries = errata_entries()
    for key, value, was, entry in found:
        assert entry == ERRATA[name][key]
        assert f"`{name}`" in entries[entry], f"errata {entry} does not name `{name}` ({key})"
    if name in ("lunar", "soccer", "soccer-vss"):
        assert found  # each departs
    else:
        assert not found  # the thesis's as printed


def test_scalar_runs_of_lunar_are_the_thesis_s_and_static_ones_share_dylam_s_normalisation():
    """Plain PPO under ``lunar`` is Table 3's; a static weighting (and every rival) gets the
    preset's advantage normalisation, so that a comparison with DyLam differs in the weights
    alone, and a method that takes a floor (DyLam's rivals) gets the preset's floor too."""
    from dylam_np.weighting import METHODS
    assert presets.departures(presets.preset_config("lunar", "scalar")) == []
    for method in ("static", "uniform", "dwa", "lagrangian"):
        found = presets.departures(presets.preset_config("lunar", method))
        floor = [("floor", 0.02)] if "floor" in METHODS[method].options else []
        assert [(k, v) for k, v, *_ in found] == floor + [("adv_norm", "component")], method
    assert presets.departures(presets.preset_config("soccer", "static"))  # its networks
