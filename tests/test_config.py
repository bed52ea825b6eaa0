"""Every value is checked before anything is written, in one place (issue 17, item 4).

Each bad input goes through ``dylam_np.runs.train.main`` and must end with exit code 2, nothing
on stdout, one line on stderr naming the value and what is valid, and no run directory.
The environments with spaces the agents cannot take are made here, in the style of
``tests/toy_envs.py``.
"""
import dataclasses
import json
import os

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.envs.registration import register, registry

import tests.toy_envs  # noqa: F401  (registers ToyVec-v0, ToyCont-v0)
from dylam_np.runs import options, run_config as cli, train as train_cli
from dylam_np.core import fields
from dylam_np.runs import memory, presets
from dylam_np.core.ddpg import DDPGConfig, table2_preset
from dylam_np.core.ppo import PPOConfig

TOY = ["--env", "tests.toy_envs:ToyVec-v0", "--total-steps", "600"]
CONT = ["--env", "tests.toy_envs:ToyCont-v0", "--total-steps", "300"]
PREFIX = "python -m dylam_np.train: error: "


def refused(argv, tmp_path, capsys, out=True):
    """Run ``main(argv)``; assert exit 2, empty stdout, one stderr line and no run directory
    (``--out tmp_path/never`` is added unless ``out`` is False); return the message."""
    never = tmp_path / "never"
    code = train_cli.main(list(argv) + (["--out", str(never)] if out else []))
    captured = capsys.readouterr()
    assert code == 2, captured
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and captured.err.startswith(PREFIX), captured.err
    assert "Traceback" not in captured.err
    assert not never.exists()
    return captured.err[len(PREFIX):].rstrip("\n")


# --------------------------------------------------------------------------- the fields

PPO_BAD = [
    ("learning_rate=0", "learning_rate must be a finite number > 0, got 0.0"),
    ("learning_rate=-1", "learning_rate must be a finite number > 0, got -1.0"),
    ("adam_eps=0", "adam_eps must be a finite number > 0, got 0.0"),
    ("num_envs=0", "num_envs must be an integer >= 1, got 0"),
    ("num_steps=-3", "num_steps must be an integer >= 1, got -3"),
    ("num_steps=1.5", "--set num_steps: expected an integer, got '1.5'"),
    ("num_minibatches=0", "num_minibatches must be an integer >= 1, got 0"),
    ("update_epochs=0", "update_epochs must be an integer >= 1, got 0"),
    ("gamma=-1", "gamma must be in [0, 1], got -1.0"),
    ("gamma=1.5", "gamma must be in [0, 1], got 1.5"),
    ("gae_lambda=-0.1", "gae_lambda must be in [0, 1], got -0.1"),
    ("gae_lambda=2", "gae_lambda must be in [0, 1], got 2.0"),
    ("clip_coef=-1", "clip_coef must be in (0, inf], got -1.0"),
    ("clip_coef=0", "clip_coef must be in (0, inf], got 0.0"),
    ("ent_coef=-1", "ent_coef must be a finite number >= 0, got -1.0"),
    ("vf_coef=-1", "vf_coef must be a finite number >= 0, got -1.0"),
    ("max_grad_norm=0", "max_grad_norm must be a finite number > 0, got 0.0"),
    ("max_grad_norm=none", "--set max_grad_norm: expected a finite number, got 'none'"),
    ("learning_rate=inf", "learning_rate must be a finite number > 0, got inf"),
    ("hidden=", "--set hidden: expected comma-separated positive integers, got ''"),
    ("hidden=64,0", "--set hidden: expected comma-separated positive integers, got '64,0'"),
    ("anneal_lr=2", "--set anneal_lr: expected true or false, got '2'"),
    ("log_heads=yes", "--set log_heads: expected true or false, got 'yes'"),
    ("dtype=float16", "dtype must be one of ('float32', 'float64'), got 'float16'"),
    ("adv_norm=both", "adv_norm must be one of ('weighted', 'joint', 'none', 'component'), "
                      "got 'both'"),
    ("num_minibatches=300", "num_minibatches=300 splits a rollout of 512 transitions (num_envs "
                            "4 x num_steps 128) into minibatches of fewer than 2; use at most 256"),
]


@pytest.mark.parametrize("item, message", PPO_BAD)
def test_every_ppo_field_is_checked(item, message, tmp_path, capsys):
    assert refused(TOY + ["--set", item], tmp_path, capsys) == message


DDPG_BAD = [
    (["actor_hidden=0"], "--set actor_hidden: expected comma-separated positive integers"),
    (["critic_hidden=-4"], "--set critic_hidden: expected comma-separated positive integers"),
    (["actor_lr=0"], "actor_lr must be a finite number > 0, got 0.0"),
    (["critic_lr=-1"], "critic_lr must be a finite number > 0, got -1.0"),
    (["adam_eps=0"], "adam_eps must be a finite number > 0, got 0.0"),
    (["gamma=2"], "gamma must be in [0, 1], got 2.0"),
    (["soft_update_rate=0"], "soft_update_rate must be in (0, 1], got 0.0"),
    (["soft_update_rate=1.5"], "soft_update_rate must be in (0, 1], got 1.5"),
    (["batch_size=0"], "batch_size must be an integer >= 1, got 0"),
    (["buffer_size=0"], "buffer_size must be an integer >= 1, got 0"),
    (["learning_starts=-1"], "learning_starts must be an integer >= 0, got -1"),
    (["env_steps_per_update=0"], "env_steps_per_update must be an integer >= 1, got 0"),
    (["vector_steps_per_iteration=0"], "vector_steps_per_iteration must be an integer >= 1"),
    (["num_envs=0"], "num_envs must be an integer >= 1, got 0"),
    (["noise_theta=0"], "noise_theta must be in (0, 1], got 0.0"),
    (["noise_theta=2"], "noise_theta must be in (0, 1], got 2.0"),
    (["noise_mu=nan"], "--set noise_mu: expected a finite number, got 'nan'"),
    (["noise_mu=1e308"], "noise_mu must be in [-1, 1], got 1e+308"),
    (["sigma_init=-1"], "sigma_init must be a finite number >= 0, got -1.0"),
    (["sigma_decay=0"], "sigma_decay must be in (0, 1], got 0.0"),
    (["sigma_decay=1.5"], "sigma_decay must be in (0, 1], got 1.5"),
    (["sigma_decay_every=0"], "sigma_decay_every must be an integer >= 1, got 0"),
    (["sigma_min=-1"], "sigma_min must be a finite number >= 0, got -1.0"),
    (["max_grad_norm=0"], "max_grad_norm must be a finite number > 0, or None, got 0.0"),
    (["actor_output_gain=-1"], "actor_output_gain must be a finite number >= 0, got -1.0"),
    (["critic_output_gain=-1"], "critic_output_gain must be a finite number >= 0, got -1.0"),
    (["hidden_gain=0"], "hidden_gain must be a finite number > 0, got 0.0"),
    (["dtype=float16"], "dtype must be one of ('float32', 'float64'), got 'float16'"),
    (["checkpoint_replay=x"], "--set checkpoint_replay: expected true or false, got 'x'"),
    # what relates two fields
    (["batch_size=1000", "buffer_size=500", "learning_starts=1000"],
     "batch_size (1000) must be at most buffer_size (500): a gradient step samples batch_size "
     "transitions from the replay buffer"),
    (["batch_size=32", "learning_starts=5"],
     "learning_starts (5) must be at least batch_size (32): the first gradient step samples "
     "batch_size transitions from those stored by then"),
    (["learning_starts=0"], "learning_starts (0) must be at least batch_size (256)"),
    (["sigma_min=0.9"], "sigma_min (0.9) must be at most sigma_init (0.8)"),
]


@pytest.mark.parametrize("items, message", DDPG_BAD)
def test_every_ddpg_field_is_checked(items, message, tmp_path, capsys):
    argv = CONT + [a for item in items for a in ("--set", item)]
    assert refused(argv, tmp_path, capsys).startswith(message)


@pytest.mark.parametrize("config_class", [PPOConfig, DDPGConfig])
def test_every_field_declares_what_is_valid(config_class):
    """One declaration per field (``fields.param``), read by the one validator."""
    for f in dataclasses.fields(config_class):
        assert {"valid", "choices", "none"} <= set(f.metadata), f.name
        assert fields.field_kind(f) is not None, f.name
        kind = fields.field_kind(f)
        if kind in (int, float):
            assert f.metadata["valid"], f.name
        if kind is str:
            assert f.default in f.metadata["choices"], f.name


def test_library_users_get_the_same_value_error():
    with pytest.raises(ValueError, match=r"^gamma must be in \[0, 1\], got -1$"):
        PPOConfig(gamma=-1)
    with pytest.raises(ValueError, match=r"^num_envs must be an integer >= 1, got 4.0$"):
        PPOConfig(num_envs=4.0)
    with pytest.raises(ValueError, match=r"^hidden must be one or more positive integers"):
        PPOConfig(hidden=())
    with pytest.raises(ValueError, match=r"^anneal_lr must be true or false, got 1$"):
        PPOConfig(anneal_lr=1)
    with pytest.raises(ValueError, match=r"^batch_size \(256\) must be at most buffer_size"):
        table2_preset(buffer_size=100)
    assert DDPGConfig(max_grad_norm=None).max_grad_norm is None
    assert PPOConfig(hidden=[8, np.int64(4)]).hidden == (8, 4)  # normalised to a tuple of int
    assert PPOConfig().to_dict()["hidden"] == [64, 64]


# --------------------------------------------------------------------------- memory

def test_a_replay_buffer_larger_than_memory_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(memory, "physical_memory", lambda: 2 ** 30)
    message = refused(CONT + ["--set", "buffer_size=100_000_000"], tmp_path, capsys)
    # 1e8 rows x (4 x (2 x 3 + 1 + 2) + 1) bytes, twice with checkpoint_replay: 6.9 GiB
    assert message.startswith("this configuration needs about 6.9 GiB of memory, more than "
                              "this machine's 1.0 GiB: the replay buffer (buffer_size) 6.9 GiB")
    monkeypatch.setattr(memory, "physical_memory", lambda: 2 ** 34)
    argv = CONT + ["--set", "buffer_size=100_000_000", "--out", str(tmp_path / "fits")]
    assert cli.resolve_config(options.train_parser().parse_args(argv))["algo"] == "ddpg"


@pytest.mark.parametrize("argv, part", [
    (CONT + ["--set", "buffer_size=1_000_000_000_000"], "the replay buffer (buffer_size)"),
    (CONT + ["--set", "actor_hidden=1000000,1000000"],
     "the networks (actor_hidden, critic_hidden)"),
    (TOY + ["--set", "hidden=200000,200000"], "the networks (hidden)"),
    (TOY + ["--set", "num_steps=10_000_000_000"], "the rollout (num_envs x num_steps)"),
    (TOY + ["--num-envs", "1_000_000_000"], "the rollout (num_envs x num_steps)"),
])
def test_sizes_no_machine_has_are_refused_naming_the_part(argv, part, tmp_path, capsys):
    message = refused(argv, tmp_path, capsys)
    assert message.startswith("this configuration needs about ") and f": {part} " in message
    limit = memory.physical_memory() / 2 ** 30
    assert f"more than this machine's {limit:.1f} GiB" in message


def test_without_a_known_memory_size_nothing_is_refused_for_it(monkeypatch):
    def unknown(name):
        raise ValueError(name)
    monkeypatch.setattr(os, "sysconf", unknown)
    assert memory.physical_memory() is None
    memory.check_memory(DDPGConfig(buffer_size=10 ** 12, learning_starts=10 ** 4), 3, 1, 2)


def test_the_shipped_presets_fit_in_8_gib():
    for name in ("soccer", "soccer-table2"):
        cfg = DDPGConfig(**presets.preset_algo_config(name))
        memory.check_memory(cfg, 40, 2, 4, limit=8 * 2 ** 30)
    memory.check_memory(PPOConfig(), 8, 4, 10, limit=2 ** 30)


# --------------------------------------------------------------------------- the command line

def _users(option):
    """The methods that take ``option`` (or, for "auto_ranges", ``--ranges auto``), as the
    command line lists them: read from the registry, so that a new method changes no test."""
    from dylam_np.weighting import METHODS
    return ", ".join(sorted(n for n, m in METHODS.items()
                            if (m.auto_ranges if option == "auto_ranges" else option in m.options)))


@pytest.mark.parametrize("argv, message", [
    (TOY + ["--seed", "-1"], "argument --seed: expected an integer >= 0, got '-1'"),
    (TOY + ["--seed", "1.5"], "argument --seed: expected an integer >= 0, got '1.5'"),
    (["--env", ""], "argument --env: expected a name, got ''"),
    (["--env", "  "], "argument --env: expected a name, got '  '"),
    (TOY + ["--queue-len", str(10 ** 20)],
     "argument --queue-len: expected a positive integer up to 9223372036854775807, got "
     "'100000000000000000000'"),
    (TOY + ["--weighting", "static", "--weights", "0,0"],
     "--weights: one weight at least must be > 0 (all zero train on nothing), got [0.0, 0.0]"),
    (TOY + ["--weighting", "static", "--weights=-1,2"],
     "--weights: weights must be >= 0 (a negative weight has the actor maximise that "
     "component's penalty), got [-1.0, 2.0]"),
    (TOY + ["--weighting", "static", "--weights", "inf,1"],
     "--weights: weights must be finite, got [inf, 1.0]"),
    (TOY + ["--weighting", "static", "--weights", "1,1", "--ranges=0:1,-1:0"],
     f"--ranges 0:1,-1:0 is only used with --weighting {_users('ranges')}, not 'static'"),
    (TOY + ["--weighting", "scalar", "--ranges", "auto"],
     f"--ranges auto is only used with --weighting {_users('auto_ranges')}, not 'scalar'"),
    (TOY + ["--weighting", "scalar", "--queue-len", "5"],
     f"--queue-len is only used with --weighting {_users('queue_len')}, not 'scalar'"),
    (CONT + ["--adv-norm", "joint"], "--adv-norm is PPO's; 'tests.toy_envs:ToyCont-v0' has a "
                                     "continuous action space, so it trains with DDPG"),
    (TOY + ["--num-envs", "2", "--set", "num_envs=2"],
     "--num-envs 2 and --set num_envs=2 both set num_envs; give one"),
    (TOY + ["--adv-norm", "joint", "--set", "adv_norm=none"],
     "--adv-norm joint and --set adv_norm=none both set adv_norm; give one"),
    (TOY + ["--set", "gamma=0.9", "--set", "gamma=0.8"],
     "--set gamma is given twice (again as 'gamma=0.8'); give it once"),
    (TOY[:2] + ["--total-steps", "0"], "argument --total-steps: expected a positive integer up to 2**62, got '0'"),
    (TOY + ["--checkpoint-every", "0"],
     "argument --checkpoint-every: expected a positive integer up to 2**62, got '0'"),
    (TOY + ["--num-envs", "-1"], "argument --num-envs: expected a positive integer up to 2**62, got '-1'"),
])
def test_bad_options_are_one_line(argv, message, tmp_path, capsys):
    assert refused(argv, tmp_path, capsys) == message


@pytest.mark.parametrize("argv, message", [
    (TOY + ["--out", ""], "argument --out: expected a name, got ''"),
    (TOY + ["--resume", ""], "argument --resume: expected a name, got ''"),
    (["lunar", "--resume", " "], "argument --resume: expected a name, got ' '"),
])
def test_a_blank_out_or_resume_is_refused(argv, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a blank --out used to mean runs/<name> in the cwd
    assert refused(argv, tmp_path, capsys, out=False) == message
    assert os.listdir(tmp_path) == []


def test_large_seeds_are_valid(tmp_path):
    for seed in (2 ** 32, 10 ** 30):
        argv = TOY + ["--seed", str(seed), "--out", str(tmp_path / "x")]
        assert cli.resolve_config(options.train_parser().parse_args(argv))["seed"] == seed


# --------------------------------------------------------------------------- --resume

@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("resume") / "run")
    assert train_cli.main(TOY + ["--out", out, "--quiet"]) == 0
    return out


def _snapshot(run):
    return {name: os.path.getmtime(os.path.join(run, name)) for name in sorted(os.listdir(run))}


@pytest.mark.parametrize("extra, what", [
    (["--seed", "2"], "--seed"), (["--weighting", "dylam"], "--weighting"),
    (["--weights", "1,1"], "--weights"), (["--ranges=0:1,0:1"], "--ranges"),
    (["--ranges", "auto"], "--ranges"), (["--tau", "0.1"], "--tau"),
    (["--queue-len", "5"], "--queue-len"), (["--floor", "0.1"], "--floor"),
    (["--adv-norm", "none"], "--adv-norm"), (["--num-envs", "2"], "--num-envs"),
    (["--env", "tests.toy_envs:ToyVec-v0"], "--env"), (["--out", "@other"], "--out"),
    (["lunar"], "the preset 'lunar'"), (["--set", "gamma=0.5"], "--set"),
])
def test_resume_refuses_every_option_it_would_ignore(extra, what, saved_run, tmp_path, capsys):
    before = _snapshot(saved_run)
    other = tmp_path / "other"
    extra = [str(other) if a == "@other" else a for a in extra]
    message = refused(["--resume", saved_run] + extra, tmp_path, capsys, out=False)
    assert message == (f"{what} cannot change a saved run; --resume continues it as it was "
                       "configured")
    assert _snapshot(saved_run) == before and not other.exists()


def test_resume_applies_total_steps_and_checkpoint_every(saved_run, monkeypatch):
    from dylam_np.runs.run_writer import RunWriter
    saves = []
    original = RunWriter.save_checkpoint

    def spy(self, state):
        saves.append(state["global_step"])
        original(self, state)

    monkeypatch.setattr(RunWriter, "save_checkpoint", spy)
    argv = ["--resume", saved_run, "--total-steps", "1800", "--checkpoint-every", "300",
            "--quiet"]
    assert train_cli.main(argv) == 0
    with open(os.path.join(saved_run, "config.json")) as f:
        config = json.load(f)
    assert (config["total_steps"], config["checkpoint_every"]) == (1800, 300)
    # one checkpoint after each iteration (of ~490 steps) and the last; with the saved run's
    # checkpoint_every of 100000, only the last
    assert len(saves) >= 3 and saves[0] < 1800 <= saves[-1], saves


# --------------------------------------------------------------------------- spaces

class Spaces(gym.Env):
    """A two-component vector reward (``ToyWalk``'s layout) on the observation and action
    spaces named by ``obs`` and ``act``; ``fail`` makes ``step`` raise."""

    metadata = {"render_modes": []}
    OBS = {"box": lambda: spaces.Box(-1.0, 1.0, (3,), np.float32),
           "box2d": lambda: spaces.Box(-1.0, 1.0, (2, 3), np.float32),
           "empty": lambda: spaces.Box(-1.0, 1.0, (0,), np.float32),
           "discrete": lambda: spaces.Discrete(5),
           "multibinary": lambda: spaces.MultiBinary(3),
           "tuple": lambda: spaces.Tuple((spaces.Discrete(2), spaces.Box(-1, 1, (2,)))),
           "dict": lambda: spaces.Dict({"a": spaces.Box(-1, 1, (2,))}),
           "text": lambda: spaces.Text(5),
           "graph": lambda: spaces.Graph(spaces.Box(-1, 1, (2,)), None)}
    ACT = {"discrete": lambda: spaces.Discrete(2),
           "one": lambda: spaces.Discrete(1),
           "from1": lambda: spaces.Discrete(2, start=1),
           "box": lambda: spaces.Box(-1.0, 1.0, (1,), np.float32),
           "inf": lambda: spaces.Box(-np.inf, np.inf, (1,), np.float32),
           "halfinf": lambda: spaces.Box(np.array([-1.0], np.float32),
                                         np.array([np.inf], np.float32)),
           "int": lambda: spaces.Box(-3, 3, (1,), np.int64),
           "box2d": lambda: spaces.Box(-1.0, 1.0, (1, 2), np.float32),
           "multidiscrete": lambda: spaces.MultiDiscrete([2, 2]),
           "multibinary": lambda: spaces.MultiBinary(2),
           "tuple": lambda: spaces.Tuple((spaces.Discrete(2),)),
           "dict": lambda: spaces.Dict({"a": spaces.Discrete(2)})}

    def __init__(self, obs="box", act="discrete", fail=False):
        self.reward_dim, self.reward_names = 2, ("progress", "cost")
        self.reward_space = spaces.Box(-1.0, 1.0, (2,), np.float64)
        self.reward_ranges = np.array([[0.0, 1.0], [-1.0, 0.0]])
        self.observation_space, self.action_space = self.OBS[obs](), self.ACT[act]()
        self.fail, self.t = fail, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.observation_space.seed(seed)
        self.t = 0
        return self.observation_space.sample(), {}

    def step(self, action):
        if self.fail:
            raise RuntimeError("the simulator lost its state")
        self.t += 1
        return self.observation_space.sample(), np.array([0.01, -0.01]), False, self.t >= 20, {}


def _space_env(obs, act, **kwargs):
    name = f"Spaces-{obs}-{act}{'-fail' if kwargs else ''}-v0"
    if name not in registry:
        register(id=name, entry_point=Spaces, kwargs=dict(obs=obs, act=act, **kwargs),
                 disable_env_checker=True)
    return name


@pytest.mark.parametrize("obs, act, message", [
    ("tuple", "discrete", "has the observation space Tuple(Discrete(2), Box(-1.0, 1.0, (2,), "
                          "float32)); PPO reads an array of one number or more "
                          "(gymnasium.wrappers.FlattenObservation flattens Tuple, Dict and Box)"),
    ("dict", "discrete", "has the observation space Dict('a': Box(-1.0, 1.0, (2,), float32)); "
                         "PPO reads an array of one number or more"),
    ("text", "discrete", "has the observation space Text("),
    ("graph", "discrete", "has the observation space Graph("),
    ("empty", "discrete", "has the observation space Box([], [], (0,), float32); PPO reads an "
                          "array of one number or more"),
    ("discrete", "box", "has the observation space Discrete(5); DDPG reads a 1-D array"),
    ("box2d", "box", "has the observation space Box(-1.0, 1.0, (2, 3), float32); DDPG reads a "
                     "1-D array"),
    ("box", "one", "has the action space Discrete(1): one action leaves PPO nothing to learn"),
    ("box", "from1", "has the action space Discrete(2, start=1), which starts at 1; PPO's "
                     "actions are 0, ..., n - 1"),
    ("box", "inf", "has the action space Box(-inf, inf, (1,), float32); DDPG needs finite "
                   "bounds to scale its tanh output to"),
    ("box", "halfinf", "has the action space Box(-1.0, inf, (1,), float32); DDPG needs finite"),
    ("box", "int", "has the action space Box(-3, 3, (1,), int64); DDPG's actions are real numbers"),
    ("box", "box2d", "has the action space Box(-1.0, 1.0, (1, 2), float32), which this project "
                     "does not train (need Discrete for PPO or a 1-D Box for DDPG)"),
    ("box", "multidiscrete", "has the action space MultiDiscrete([2 2]), which this project "
                             "does not train"),
    ("box", "multibinary", "has the action space MultiBinary(2), which this project does not"),
    ("box", "tuple", "has the action space Tuple(Discrete(2)), which this project does not"),
    ("box", "dict", "has the action space Dict('a': Discrete(2)), which this project does not"),
])
def test_spaces_the_agents_cannot_take_are_refused(obs, act, message, tmp_path, capsys):
    env = _space_env(obs, act)
    assert refused(["--env", env, "--total-steps", "300"], tmp_path, capsys).startswith(
        f"environment {env!r} {message}")


def test_an_environment_that_fails_its_first_step_is_one_line(tmp_path, capsys):
    env = _space_env("box", "discrete", fail=True)
    assert refused(["--env", env], tmp_path, capsys) == (
        f"environment {env!r} failed its first reset and step: RuntimeError: the simulator "
        "lost its state")


@pytest.mark.parametrize("obs, act, algo", [
    ("discrete", "discrete", "ppo"),     # the index as one number: dylam/GridWorld-v0
    ("multibinary", "discrete", "ppo"),  # 0/1 features, read as they are
    ("multibinary", "box", "ddpg"),
    ("box2d", "discrete", "ppo"),        # PPO flattens its observations
])
def test_spaces_the_agents_read_as_arrays_are_accepted(obs, act, algo, tmp_path):
    argv = ["--env", _space_env(obs, act), "--out", str(tmp_path / "x")]
    assert cli.resolve_config(options.train_parser().parse_args(argv))["algo"] == algo


def test_infinity_is_valid_only_where_a_range_says_inf():
    """clip_coef's range is (0, inf]: inf means no clipping (Chapter 2 compares the two);
    every other float field stays finite."""
    from dylam_np.core.ppo import PPOConfig
    assert PPOConfig(clip_coef=float("inf")).clip_coef == float("inf")
    with pytest.raises(ValueError, match=r"learning_rate must be a finite number > 0, got inf"):
        PPOConfig(learning_rate=float("inf"))
    with pytest.raises(ValueError, match=r"clip_coef must be in \(0, inf\], got nan"):
        PPOConfig(clip_coef=float("nan"))


def test_a_count_int64_could_not_hold_is_refused(capsys, tmp_path):
    out = tmp_path / "run"
    assert train_cli.main(["lunar", "--total-steps", "9" * 30, "--out", str(out)]) == 2
    assert "expected a positive integer up to 2**62, got '" + "9" * 30 in capsys.readouterr().err
    assert not out.exists()
