"""The run directory (dylam_np/runs/run_dir.py): rows dropped on resume, the run states, reading
a checkpoint's step without loading it."""
import json
import os

import numpy as np
import pytest

from dylam_np.runs import run_dir
from dylam_np.core.nn import save_state
from dylam_np.runs.run_dir import load_csv
from dylam_np.runs.run_writer import RunWriter
from tests.test_plots import _fake_run


def _config(run_dir, total_steps, **extra):
    os.makedirs(run_dir, exist_ok=True)
    with open(os.path.join(run_dir, "config.json"), "w") as f:
        json.dump({"total_steps": total_steps, **extra}, f)


def _soccer_config(run_dir, total_steps, **extra):
    """A ``config.json`` as a run of the soccer presets writes it: with its environment,
    which a sweep's arm checks against its preset's."""
    _config(run_dir, total_steps, **{"env": "dylam/VSSStrat-v0", **extra})


def test_run_state_of_fabricated_directories(tmp_path):
    assert run_dir.run_state(str(tmp_path / "missing")) == ("fresh", None, None)
    os.makedirs(tmp_path / "empty")
    assert run_dir.run_state(str(tmp_path / "empty")) == ("fresh", None, None)

    broken = str(tmp_path / "broken")
    _config(broken, 1000)
    assert run_dir.run_state(broken) == ("broken", None, None)

    # both agents keep global_step at the top level of their state
    ppo = str(tmp_path / "ppo")
    _config(ppo, 1000)
    save_state(os.path.join(ppo, "checkpoint.npz"), {"global_step": 500, "w": np.ones(3)})
    assert run_dir.run_state(ppo) == ("interrupted", 500, 1000)

    for step, state in ((999, "interrupted"), (1000, "finished"), (1200, "finished")):
        ddpg = str(tmp_path / f"ddpg{step}")
        _config(ddpg, 1000)
        save_state(os.path.join(ddpg, "checkpoint.npz"),
                   {"global_step": step, "counters": {"n_updates": 7},
                    "replay": {"obs": np.zeros((4, 3), dtype=np.float32)}})
        assert run_dir.run_state(ddpg) == (state, step, 1000)

    orphan = str(tmp_path / "orphan")  # a checkpoint without its config: not ours to judge
    os.makedirs(orphan)
    save_state(os.path.join(orphan, "checkpoint.npz"), {"global_step": 5})
    with pytest.raises(ValueError):
        run_dir.run_state(orphan)


def test_resumed_run_drops_rows_written_after_the_checkpoint(tmp_path):
    d = _fake_run(tmp_path / "r", 0)
    run = RunWriter(d, {}, ["a", "b"], ["loss"], success_key="landed", resume_step=1500)
    run.log_weights(1600, [0.1, 0.2])
    run.close()
    w = load_csv(os.path.join(d, "weights.csv"))
    assert w["step"].tolist() == [100.0 * k for k in range(1, 16)] + [1600.0]
    assert load_csv(os.path.join(d, "metrics.csv"))["step"].max() == 1500
