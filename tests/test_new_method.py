"""A new weighting method is one file and its test.

A toy variant of DyLam (a softmax of the inverse scores, with a temperature) is written as one
new module into a copy of the package, and nothing else is edited: ``train`` runs it with its
own ``--param``, ``--resume`` continues it, ``--dry-run`` and ``--help`` show it. The weights the
run wrote are recomputed here from its episodes, with the toy's rule at the given temperature,
so a method whose parameter did not reach it (or whose rule never ran) fails. In process, the
registry refuses a class that would silently drop a parameter, and ``--ranges auto`` keeps a
variant's own rule.
"""
import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dylam_np.weighting import METHODS, DyLam, register
from dylam_np.weighting.dylam import AutoRanges, with_auto_ranges

ROOT = Path(__file__).resolve().parents[1]

TOY = '''"""A toy variant of DyLam: the weights are a softmax of the inverse scores."""
import numpy as np

from .dylam import DyLam
from .registry import register


@register
class SoftmaxDyLam(DyLam):
    """DyLam whose Eq. 4.7 is replaced by ``softmax(zeta / temperature)``."""

    name = "softmax_dylam"
    about = "DyLam with a softmax of the inverse scores (a toy)"
    params = {"temperature": (0.5, 0.0, 100.0)}

    def __init__(self, r_min, r_max, temperature=0.5, **kwargs):
        super().__init__(r_min, r_max, **kwargs)
        self.temperature = float(temperature)

    def weights_from_scores(self, zeta):
        e = np.exp(zeta / self.temperature)
        return e / e.sum()
'''


@pytest.fixture(scope="module")
def copy(tmp_path_factory):
    """The repository's package and environments, with the toy's one file added."""
    where = tmp_path_factory.mktemp("new_method")
    for folder in ("dylam_np", "envs"):
        shutil.copytree(ROOT / folder, where / folder,
                        ignore=shutil.ignore_patterns("__pycache__"))
    (where / "dylam_np" / "weighting" / "softmax_dylam.py").write_text(TOY)
    return where


def run(copy, *args):
    env = dict(os.environ, PYTHONPATH=str(copy), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "dylam_np.train", *args], cwd=copy, env=env,
                          capture_output=True, text=True)


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def expected_weights(run_dir, temperature):
    """The toy's weights at each update, recomputed from the run's own episodes: DyLam's queue
    (the last E episodes before the update, tau 0 in the lunar preset), Eq. 4.6, then the
    softmax at ``temperature`` and the preset's floor."""
    config = json.loads((run_dir / "config.json").read_text())
    names = config["reward_names"]
    r_min, r_max = (np.array(r) for r in config["ranges"])
    floor, E = config["floor"], config["queue_len"]
    episodes = rows(run_dir / "metrics.csv")
    out = []
    for row in rows(run_dir / "weights.csv"):
        done = [e for e in episodes if int(e["step"]) <= int(row["step"])]
        if len(done) < E:
            out.append(np.full(len(names), 1 / len(names)))
            continue
        r = np.mean([[float(e[f"return_{n}"]) for n in names] for e in done[-E:]], axis=0)
        zeta = np.clip((r_max - r) / (r_max - r_min), 0, 1)
        w = np.exp(zeta / temperature) / np.exp(zeta / temperature).sum()
        out.append((1 - len(names) * floor) * w + floor)
    return np.array(out)


def test_the_toy_method_trains_with_its_own_parameter_and_resumes(copy):
    out = copy / "runs" / "toy"
    done = run(copy, "lunar", "--weighting", "softmax_dylam", "--param", "temperature=0.3",
               "--total-steps", "4000", "--out", str(out), "--quiet")
    assert done.returncode == 0, done.stderr
    assert json.loads((out / "config.json").read_text())["params"] == {"temperature": 0.3}
    logged = np.array([[float(v) for k, v in r.items() if k.startswith("lambda_")]
                       for r in rows(out / "weights.csv")])
    np.testing.assert_allclose(logged, expected_weights(out, 0.3), rtol=0, atol=1e-6)
    assert not np.allclose(logged, expected_weights(out, 0.5), rtol=0, atol=1e-6)
    done = run(copy, "--resume", str(out), "--total-steps", "6000", "--quiet")
    assert done.returncode == 0, done.stderr
    logged = np.array([[float(v) for k, v in r.items() if k.startswith("lambda_")]
                       for r in rows(out / "weights.csv")])
    assert int(rows(out / "weights.csv")[-1]["step"]) > 4000
    np.testing.assert_allclose(logged, expected_weights(out, 0.3), rtol=0, atol=1e-6)


def test_the_toy_method_is_in_the_dry_run_and_the_help(copy):
    done = run(copy, "lunar", "--weighting", "softmax_dylam", "--param", "temperature=0.3",
               "--dry-run")
    assert done.returncode == 0, done.stderr
    assert "DyLam with a softmax of the inverse scores (a toy)" in done.stdout
    assert "temperature 0.3" in done.stdout
    done = run(copy, "--help")
    assert done.returncode == 0 and "softmax_dylam" in done.stdout
    done = run(copy, "lunar", "--weighting", "softmax_dylam", "--param", "temperature=-1")
    assert done.returncode == 2 and "softmax_dylam's temperature must be in (0, 100]" in done.stderr


@pytest.fixture
def registered():
    """Names registered by a test, removed from the registry after it."""
    names = []
    yield names
    for name in names:
        METHODS.pop(name, None)


def test_the_registry_refuses_a_parameter_that_init_would_drop(registered):
    class Dropping(DyLam):
        name, about = "dropping_toy", "a toy whose __init__ takes no temperature"
        params = {"temperature": (0.5, 0.0, 1.0)}

        def __init__(self, r_min, r_max, queue_len=10, tau=0.995, eps=1e-4, keep_history=True,
                     floor=0.0):
            super().__init__(r_min, r_max, queue_len, tau, eps, keep_history, floor)
    registered.append("dropping_toy")
    with pytest.raises(TypeError, match="declares the parameter 'temperature', but "
                                        "Dropping.__init__ takes no such argument"):
        register(Dropping)


def test_auto_ranges_keep_a_variant_s_own_rule_and_parameter(registered):
    @register
    class Halved(DyLam):
        name, about = "halved_toy", "Eq. 4.7 scaled by a factor (a toy)"
        params = {"factor": (0.5, 0.0, 1.0)}

        def __init__(self, r_min, r_max, factor=0.5, **kwargs):
            super().__init__(r_min, r_max, **kwargs)
            self.factor = factor

        def weights_from_scores(self, zeta):
            return self.factor * super().weights_from_scores(zeta)
    registered.append("halved_toy")
    config = {"ranges": "auto", "reward_names": ["a", "b"], "queue_len": 2, "tau": 0.0,
              "floor": 0.0, "params": {"factor": 0.25}}
    w = METHODS["halved_toy"].from_config(config)
    assert isinstance(w, Halved) and isinstance(w, AutoRanges) and w.factor == 0.25
    assert type(w) is with_auto_ranges(Halved)
    plain = METHODS["dylam"].from_config(dict(config, params={}))
    rng = np.random.default_rng(0)
    for episode in rng.uniform(0, 1, size=(150, 2)):
        for weighter in (w, plain):
            weighter.add_episode(episode)
        lam, lam_plain = w.update(), plain.update()
    np.testing.assert_allclose(lam, 0.25 * lam_plain, rtol=1e-12)
    assert np.all(lam_plain > 0)
