"""Evaluation of a trained run (dylam_np/runs/evaluate.py): greedy and sampled policies, DDPG's
actor, the GIF, bad input."""
import os

import numpy as np
import pytest

import tests.toy_envs  # noqa: F401  (registers ToyVec-v0, ToyCont-v0)
from dylam_np.runs import run_config as cli, evaluate
from dylam_np.core.nn import load_state
from dylam_np.runs.train import main as cli_main
from tests.test_train import TOY, _train


def test_evaluate_a_ddpg_run_uses_its_trained_actor(tmp_path, capsys):
    """A DDPG run trained with 4 envs evaluates with 1 (its noise state has 4 rows), and the
    evaluated policy is the checkpoint's actor, not a fresh one."""
    out = str(tmp_path / "cont")
    _train(["--env", "tests.toy_envs:ToyCont-v0", "--total-steps", "400", "--set",
            "learning_starts=100", "--set", "batch_size=32", "--out", out])
    config, agent = evaluate.load_policy(out)
    saved = load_state(os.path.join(out, "checkpoint.npz"))["actor"]
    for key, value in agent.actor.state_dict().items():
        assert np.array_equal(value, saved[key]), key
    obs = np.linspace(-1, 1, 2 * agent.obs_dim).reshape(2, -1)
    fresh = cli.build_agent(config, num_envs=1)
    assert not np.allclose(agent.act(obs), fresh.act(obs))
    assert evaluate.main([out, "--episodes", "2"]) == 0
    assert "greedy policy, 2 episodes" in capsys.readouterr().out


def test_save_gif_writes_the_rendered_frames(tmp_path):
    from PIL import Image
    from dylam_np.runs.evaluate import save_gif
    path = save_gif("dylam/VSSStrat-v0", lambda obs: np.ones((1, 2)), str(tmp_path / "a.gif"),
                    seed=0, max_frames=6)
    with Image.open(path) as gif:
        assert (gif.n_frames, gif.size) == (6, (760, 600))  # the reset frame and 5 steps


def test_evaluate_reports_return_and_success(tmp_path, capsys):
    out = str(tmp_path / "toy")
    _train(TOY + ["--out", out])
    assert evaluate.main([out, "--episodes", "3", "--policy", "greedy"]) == 0
    assert "greedy policy, 3 episodes: mean return" in capsys.readouterr().out
    assert evaluate.main([str(tmp_path), "--episodes", "3"]) == 2
    assert evaluate.main([out, "--episodes", "0"]) == 2


def test_best_checkpoint_is_the_best_100_episode_mean_and_evaluate_can_pick_it(tmp_path, capsys):
    out = str(tmp_path / "toy")
    assert cli_main(TOY[:-1] + ["4000", "--out", out]) == 0
    printed = capsys.readouterr().out
    best = load_state(os.path.join(out, "best.npz"))
    # the best 100-episode mean, recomputed from the CSVs: at the end of every iteration
    # (a losses.csv row), the mean of the last 100 episodes finished by then
    from dylam_np.runs.run_dir import load_csv
    m = load_csv(os.path.join(out, "metrics.csv"))
    iterations = load_csv(os.path.join(out, "losses.csv"))["step"]
    windows = [(m["original_return"][m["step"] <= s][-100:], s) for s in iterations]
    means = [(w.mean(), s) for w, s in windows if len(w) == 100]
    mean, step = max(means, key=lambda x: x[0])  # the first of equal maxima
    assert np.isclose(best["mean_return"], mean, rtol=1e-12) and best["step"] == step
    assert f"best:  100-episode mean return {mean:.1f} at step {int(step):,}" in printed
    assert "--checkpoint best" in printed
    assert evaluate.main([out, "--episodes", "2", "--checkpoint", "best"]) == 0
    config, agent = evaluate.load_policy(out, "best")
    for key, value in agent.actor.state_dict().items():
        assert np.array_equal(value, best["actor"][key]), key


def test_a_gif_that_cannot_be_written_is_one_line(tmp_path, capsys, monkeypatch):
    import errno
    from matplotlib import animation
    out = str(tmp_path / "lunar")
    assert cli_main(["lunar", "--total-steps", "2048", "--quiet", "--out", out]) == 0
    capsys.readouterr()

    def full(self, filename, *a, **k):
        with open(filename, "wb") as f:  # part of the GIF reached the disk
            f.write(b"GIF89a")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    monkeypatch.setattr(animation.Animation, "save", full)
    monkeypatch.setattr(evaluate, "check_backend", lambda: None)
    gif = str(tmp_path / "a.gif")
    assert evaluate.main([out, "--episodes", "1", "--gif", gif]) == 1
    err = capsys.readouterr().err
    assert err == (f"python -m dylam_np.evaluate: error: writing the GIF {gif!r} failed: "
                   "No space left on device; nothing written\n"), err
    assert sorted(os.listdir(tmp_path)) == ["lunar"]


def test_a_gif_of_an_env_that_does_not_render_is_refused_before_any_episode(tmp_path, capsys,
                                                                           monkeypatch):
    out = str(tmp_path / "toy")
    _train(TOY + ["--out", out])
    capsys.readouterr()
    monkeypatch.setattr(evaluate, "evaluate", lambda *a, **k: pytest.fail("an episode ran"))
    gif = str(tmp_path / "a.gif")
    assert evaluate.main([out, "--episodes", "1", "--gif", gif]) == 2
    err = capsys.readouterr().err
    assert err.startswith("python -m dylam_np.evaluate: error: --gif: environment 'tests.toy_envs:ToyVec-v0' "
                          "cannot render frames with render_mode='rgb_array' (TypeError: ")
    assert err.count("\n") == 1 and sorted(os.listdir(tmp_path)) == ["toy"]


def test_a_gif_of_an_env_that_renders_floats_is_refused():
    # an array that is not uint8 would make a GIF of garbage: refused before any episode
    import gymnasium as gym
    from dylam_np.runs.errors import UsageError

    class FloatFrames(gym.Env):
        metadata = {"render_modes": ["rgb_array"]}
        observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        action_space = gym.spaces.Discrete(2)

        def __init__(self, render_mode=None):
            self.render_mode = render_mode

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return np.zeros(1, np.float32), {}

        def render(self):
            return np.full((4, 4, 3), np.nan)

    gym.register("tests/FloatFrames-v0", entry_point=FloatFrames)
    try:
        with pytest.raises(UsageError, match="rendered an array of float64, not an RGB image of "
                                             "uint8"):
            evaluate.check_renders("tests/FloatFrames-v0", 0)
    finally:
        gym.registry.pop("tests/FloatFrames-v0")
