"""An ``MPLBACKEND`` matplotlib does not know is refused before any work, by every command
that draws (``runs.run_plots.check_backend``): one line naming it and the valid ones, exit
code 2, nothing written; a command that draws nothing does not care."""
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(*argv, backend="nonsense"):
    return subprocess.run([sys.executable, "-m", *argv], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, env=dict(os.environ, MPLBACKEND=backend))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("backend") / "run")
    proc = run("dylam_np.train", "lunar", "--total-steps", "512", "--quiet", "--out", out,
               backend="Agg")
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.mark.parametrize("argv", [
    ("train", "lunar", "--total-steps", "512", "--quiet", "--out", "{tmp}/new"),
    ("train", "lunar", "--dry-run"),
    ("evaluate", "{run}", "--episodes", "1", "--gif", "{tmp}/new.gif"),
    ("thesis_figures", "--out", "{tmp}/new", "docs/data/soccer"),
    ("explorer", "--out", "{tmp}/new.png"),
    ("diagram", "--out", "{tmp}/new.png"),
])
def test_an_unknown_backend_is_one_line_before_any_work(argv, run_dir, tmp_path):
    argv = [a.format(run=run_dir, tmp=tmp_path) for a in argv]
    proc = run(f"dylam_np.{argv[0]}", *argv[1:])
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith(f"python -m dylam_np.{argv[0]}: error: MPLBACKEND='nonsense' "
                                  "is not a matplotlib backend; valid: ")
    assert "agg" in proc.stderr and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert proc.stdout == "" and os.listdir(tmp_path) == []


def test_a_command_that_draws_nothing_does_not_care(run_dir, tmp_path):
    proc = run("dylam_np.evaluate", run_dir, "--episodes", "1", "--policy", "greedy")
    assert proc.returncode == 0, proc.stderr


def test_any_backend_matplotlib_knows_will_do(tmp_path):
    # the figures are drawn off-screen: a GUI backend without a display is no problem
    proc = run("dylam_np.diagram", "--out", str(tmp_path / "d.png"), backend="tkagg")
    assert proc.returncode == 0, proc.stderr
    assert os.path.getsize(tmp_path / "d.png") > 0
