"""The experiments of Chapter 5 as data (dylam_np/experiments/sweeps.py): Table 1 as printed, and
the options each experiment passes to the real command line."""
import os

import numpy as np
import pytest

from dylam_np.experiments import sweeps as experiments

from dylam_np.experiments import arms


# Table 1 of the thesis ("Grid Search table for the static lambda vector"), typed again from
# the thesis text: experiment, Move, Ball, Energy, Goal.
PRINTED_TABLE_1 = """
Balanced       0.2500 0.2500 0.2500 0.2500
Move_double    0.4000 0.2000 0.2000 0.2000
Move_half      0.1428 0.2857 0.2857 0.2857
Move_null      0.0000 0.3333 0.3333 0.3333
Ball_double    0.2400 0.4400 0.2400 0.2400
Ball_half      0.2857 0.1428 0.2857 0.2857
Ball_null      0.3333 0.0000 0.3333 0.3333
Energy_double  0.2400 0.2400 0.4400 0.2400
Energy_half    0.2857 0.2857 0.1428 0.2857
Energy_null    0.3333 0.3333 0.0000 0.3333
Goal_double    0.2400 0.2400 0.2400 0.4400
Goal_half      0.2857 0.2857 0.2857 0.1428
Goal_null      0.3333 0.3333 0.3333 0.0000
"""


def printed_rows():
    rows = [line.split() for line in PRINTED_TABLE_1.strip().splitlines()]
    return {r[0]: [float(x) for x in r[1:]] for r in rows}


def test_table_1_is_the_printed_table():
    printed = printed_rows()
    assert list(arms.TABLE_1) == list(printed)  # 13 rows, the thesis's names and order
    assert len(arms.TABLE_1) == 13
    for name, row in printed.items():
        assert list(arms.TABLE_1[name]) == row, name
    # Ten rows sum to 1 to the table's 4 decimals; the thesis's Ball/Energy/Goal_double
    # rows (0.24 x 3 + 0.44) sum to 1.16 as printed (docs/experiments.md).
    for name, row in printed.items():
        expected = 1.16 if name in ("Ball_double", "Energy_double", "Goal_double") else 1.0
        assert abs(sum(row) - expected) <= 2e-4, (name, sum(row))
    # each component has its double/half/null row, with that component changed
    for i, comp in enumerate(arms.COMPONENTS):
        assert printed[f"{comp}_null"][i] == 0.0
        assert printed[f"{comp}_half"][i] < 0.25 < printed[f"{comp}_double"][i]


def test_the_sweeps_pass_table_1_and_the_taus_to_the_command_line():
    grid = {e.name: e for e in experiments.SWEEPS["soccer-grid"]}
    assert list(grid) == list(printed_rows()) + ["DyLam"]
    for name, row in printed_rows().items():
        args = grid[name].train_args()
        assert args[:2] == ["--weighting", "static"] and args[2] == "--weights"
        assert [float(x) for x in args[3].split(",")] == row
    assert grid["DyLam"].train_args() == ["--weighting", "dylam"]
    tau = {e.name: e.train_args() for e in experiments.SWEEPS["soccer-tau"]}
    assert tau == {"DyLam_tau0": ["--weighting", "dylam", "--tau", "0.0"],
                   "DyLam_smooth": ["--weighting", "dylam", "--tau", "0.99999"],
                   "DyLam_smooth_scaled": ["--weighting", "dylam", "--tau", "0.9999455"]}


def test_the_scaled_tau_forgets_over_the_same_share_of_the_run_as_table_2s():
    """Table 2's 0.99999 per gradient step over the thesis's ~8M steps (100k warm-up, 20
    steps per update) against the scaled tau over 300k steps of the soccer preset (10k
    warm-up, 4 steps per update): the time constants 1 / (1 - tau), in weight updates, are
    the same share of each run's updates, and so is what Rbar keeps of its first value."""
    thesis_updates = (8_000_000 - 100_000) / 20          # 395,000
    our_updates = (300_000 - 10_000) / 4                 # 72,500
    share = (1 / (1 - 0.99999)) / thesis_updates          # 100,000 / 395,000 = 0.253
    tau = arms.SMOOTH_TAU_SCALED
    assert (1 / (1 - tau)) / our_updates == pytest.approx(share, rel=1e-3)
    assert tau ** our_updates == pytest.approx(0.99999 ** thesis_updates, rel=2e-3)  # ~1.9%
    assert 0.99999 ** our_updates > 0.48  # the unscaled arm still keeps about half


def test_shifted_ranges_move_every_range_by_a_share_of_its_width():
    got = arms.shifted_ranges(0.25, [[-1.0, 0.0], [-0.8, -0.03], [-1.0, 1.0]])
    assert got == "-0.75:0.25,-0.6075:0.1625,-0.5:1.5"  # widths 1, 0.77 and 2, by hand


def test_a_range_arm_refuses_a_run_with_other_ranges():
    arm = next(e for e in experiments.SWEEPS["lunar-ranges"] if e.name == "dylam_shift+25")
    from dylam_np.runs.options import parse_ranges
    config = {"weighting": "dylam", "seed": 1001, "ranges": [list(r) for r in
                                                             parse_ranges(arm.ranges)]}
    assert arm.conflicts_with(config, 1001) is None
    config["ranges"][1][0] += 0.1
    assert arm.conflicts_with(config, 1001).startswith("ranges ")


def test_the_tuned_static_arms_are_the_best_of_their_searches_on_the_tuning_seeds():
    """arms.TUNED_STATIC is the random search's best candidate by the IQM of its final
    returns over the tuning seeds (the shipped facts), and SOCCER_TUNED_STATIC Table 1's best
    row by the goal score over the grid's two seeds; report seeds played no part."""
    import json
    from dylam_np.experiments import arms, sweeps
    from dylam_np.runs.run_dir import load_csv
    from dylam_np.experiments.stats import iqm
    root = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "docs", "data")
    finals = {}
    for e in sweeps.SWEEPS["lunar-static-search"]:
        runs = []
        for seed in arms.TUNING_SEEDS:
            with open(os.path.join(root, "lunar_static_search", f"{e.name}__{seed}",
                                   "facts.json")) as f:
                runs.append(json.load(f)["final_return"])
        finals[e.name] = runs
        assert e.weights == tuple(arms.static_candidates()[int(e.name[6:])].tolist())
    best = max(finals, key=lambda n: iqm(np.array(finals[n])))  # an independent argmax
    assert best == arms.TUNED_STATIC_NAME == arms.best_static(finals)
    assert arms.TUNED_STATIC == dict((e.name, e.weights) for e in sweeps.SWEEPS["lunar-static-search"])[best]
    assert ("static_tuned", arms.TUNED_STATIC) in [(e.name, e.weights) for e in sweeps.SWEEPS["lunar-compare"]]
    # plain PPO's search on Gymnasium's reward, by the same rule: its winner is RL Zoo's
    # settings, whose report-seed runs are lunar-compare's scalar_zoo (and dylam_zoo) arms
    compare = {e.name: e for e in sweeps.SWEEPS["lunar-compare"]}
    for search, group, chosen, arm in (
            ("lunar-ppo-search", "lunar_ppo_search", arms.TUNED_PPO_NAME, "scalar_zoo"),
            ("lunar-ppo-search-sum", "lunar_ppo_search_sum", arms.TUNED_PPO_SUM_NAME,
             "scalar_sum_zoo")):
        finals = {}
        for e in sweeps.SWEEPS[search]:
            finals[e.name] = []
            for seed in arms.TUNING_SEEDS:
                with open(os.path.join(root, group, f"{e.name}__{seed}", "facts.json")) as f:
                    finals[e.name].append(json.load(f)["final_return"])
            assert e.sets == arms.ppo_candidates()[int(e.name[3:])]
        best = max(finals, key=lambda n: iqm(np.array(finals[n])))
        assert best == chosen == arms.best_static(finals), search
        # the winner's report-seed runs are the lunar-compare arm with its settings
        assert compare[arm].sets == arms.ppo_candidates()[int(chosen[3:])]
    assert arms.TUNED_PPO == arms.PPO_ZOO == compare["dylam_zoo"].sets
    goal = {name: np.mean([load_csv(os.path.join(root, "soccer_grid", f"{name}__{s}",
                                                 "metrics.csv"))["goal"][-1] for s in (1, 2)])
            for name in arms.TABLE_1}
    assert max(goal, key=goal.get) == arms.SOCCER_TUNED_STATIC
    assert ("static_tuned", arms.TABLE_1[arms.SOCCER_TUNED_STATIC]) in [
        (e.name, e.weights) for e in sweeps.SWEEPS["vss-compare"]]


def test_the_static_candidates_are_points_of_the_simplex_drawn_once():
    from dylam_np.experiments.arms import static_candidates
    w = static_candidates()
    assert w.shape == (8, 10) and (w >= 0).all()
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=5 * 1e-4)  # rounded to 4 decimals
    np.testing.assert_array_equal(w, static_candidates())
    assert len({tuple(r) for r in w.tolist()}) == 8


def test_a_floor_arm_trains_with_its_floor_and_refuses_a_run_without_it():
    arm = next(e for e in experiments.SWEEPS["vss3v3-diagnosis"] if e.name == "DyLam_floor")
    from dylam_np.runs.run_config import resolve_config
    from dylam_np.runs.options import train_parser
    args = train_parser().parse_args(["soccer-vss", *arm.train_args(), "--seed", "1",
                                      "--out", "unused"])
    config = resolve_config(args)
    assert config["floor"] == 0.1 and config["weighting"] == "dylam"
    assert arm.conflicts_with(config, 1) is None
    assert arm.conflicts_with({**config, "floor": 0.0}, 1).startswith("floor ")


def test_an_arm_refuses_a_run_of_its_preset_on_another_environment():
    """soccer and soccer-vss share every DDPG setting; only the environment tells a run of the
    reduced field from one of the 3-against-3 setting, so a sweep given the wrong --out does
    not take one for the other."""
    arm = experiments.SWEEPS["soccer-grid"].experiments[0]
    config = {"weighting": arm.weighting, "weights": list(arm.weights), "seed": 1,
              "env": "dylam/VSSStrat-v0"}
    assert arm.conflicts_with(config, 1, "soccer") is None
    assert arm.conflicts_with(config, 1, "soccer-vss").startswith("env 'dylam/VSSStrat-v0'")


def test_the_ppo_search_starts_from_rl_zoo_and_draws_inside_its_space_once():
    cands = arms.ppo_candidates()
    assert cands == arms.ppo_candidates() and len(set(cands)) == len(cands)
    assert cands[0] == arms.PPO_ZOO
    space = arms.PPO_SPACE
    for sets in cands[1:]:
        c = dict(sets)
        assert c["num_envs"] == 16
        for key in ("gamma", "gae_lambda", "num_steps", "anneal_lr", "clip_vloss"):
            assert c[key] in space[key], (key, c[key])
        assert 16 * c["num_steps"] // c["num_minibatches"] in space["minibatch"]
        lo, hi = space["learning_rate"]
        assert lo <= c["learning_rate"] <= hi
    budget = len(cands) * len(arms.TUNING_SEEDS) * 1_000_000
    assert budget >= arms.PRESET_TUNING_STEPS  # at least what DyLam's preset cost


@pytest.mark.parametrize("sweep", ["lunar-ppo-search", "lunar-ppo-search-sum"])
def test_a_ppo_search_arm_reaches_the_run_s_hyperparameters(sweep):
    from dylam_np.runs.run_config import resolve_config
    from dylam_np.runs.options import train_parser
    arm = experiments.SWEEPS[sweep].experiments[3]
    config = resolve_config(train_parser().parse_args(
        ["lunar", *arm.train_args(), "--seed", "2", "--out", "unused"]))
    for key, value in arm.sets:
        assert config["algo_config"][key] == value, key
    assert config["algo_config"]["adv_norm"] == "weighted"  # plain PPO: Table 3's normalisation
    assert config["train_reward_names"] == [{"scalar": "original", "scalar_sum": "sum"}[
        arm.weighting]]
    assert arm.conflicts_with(config, 2, "lunar") is None
    other = dict(config, algo_config=dict(config["algo_config"], gamma=0.99 + 0.0001))
    assert arm.conflicts_with(other, 2, "lunar").startswith("not the lunar preset's gamma")


def test_the_mean_weights_control_is_dylam_s_shipped_mean():
    import glob
    runs = sorted(glob.glob(os.path.join(os.path.dirname(__file__), "..", "docs", "data",
                                         "lunar_compare", "dylam__*")))
    assert len(runs) == 10
    assert arms.mean_weights(runs) == arms.DYLAM_MEAN_WEIGHTS


def test_the_untuned_rivals_keep_no_floor_and_the_search_s_arms_get_theirs():
    """The lunar preset's floor of 0.02 reaches every method that takes a floor; the rivals'
    arms of lunar-compare say 0 so that they stay the papers' rules."""
    from dylam_np.runs.run_config import resolve_config
    from dylam_np.runs.options import train_parser

    def resolved(arm):
        return resolve_config(train_parser().parse_args(
            ["lunar", *arm.train_args(), "--seed", "1", "--out", "unused"]))
    compare = {e.name: e for e in experiments.SWEEPS["lunar-compare"]}
    assert resolved(compare["dwa"])["floor"] == resolved(compare["lagrangian"])["floor"] == 0.0
    assert resolved(compare["dylam"])["floor"] == 0.02
    search = {e.name: e for e in experiments.SWEEPS["lunar-rival-search"]}
    assert len(search) == 2 * len(arms.RIVAL_FLOORS) * len(arms.DWA_TEMPERATURES)
    config = resolved(search["lagrangian_lr0.2_floor0.02"])
    assert config["floor"] == 0.02 and config["params"] == {"lr": 0.2}
