"""Ctrl-C (SIGINT) in every command is one line, ``PROG: interrupted``, and exit code 130
(``dylam_np/runs/errors.py``'s ``ctrl_c``, around each entry point's imports and ``main``):
while the libraries load, mid-episode in ``evaluate`` and ``run_summary --evaluate``."""
import os
import signal
import subprocess
import sys
import time

import pytest

from dylam_np.runs.errors import ctrl_c

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = dict(os.environ, MPLBACKEND="Agg")
ENTRIES = ("train", "evaluate", "sweep", "compare", "run_summary", "thesis_figures", "explorer",
           "diagram", "check_env")


def spawn(*argv):
    # a Ctrl-C's default disposition, even under a shell that ignores SIGINT for its
    # background jobs (Python then installs no KeyboardInterrupt handler at all)
    return subprocess.Popen([sys.executable, "-m", *argv], cwd=ROOT, env=ENV, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def loaded(p, what, timeout=60):
    """Wait until process ``p`` has mapped a shared library whose path holds ``what``."""
    t = time.time()
    while time.time() < t + timeout and p.poll() is None:
        try:
            with open(f"/proc/{p.pid}/maps") as f:
                if what in f.read():
                    return
        except OSError:
            pass
        time.sleep(0.01)
    raise AssertionError(f"{what} never loaded (exit {p.poll()})")


def interrupted(p, prog):
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert (p.returncode, err) == (130, f"python -m dylam_np.{prog}: interrupted\n")


def test_ctrl_c_turns_a_keyboard_interrupt_into_one_line_and_130(capsys):
    with pytest.raises(SystemExit) as e:
        with ctrl_c("python -m dylam_np.x"):
            raise KeyboardInterrupt
    assert e.value.code == 130
    assert capsys.readouterr().err == "python -m dylam_np.x: interrupted\n"


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="reads /proc/PID/maps")
@pytest.mark.parametrize("entry", ENTRIES)
def test_ctrl_c_while_the_libraries_load(entry, tmp_path):
    p = spawn(f"dylam_np.{entry}", "--help")
    loaded(p, "numpy")  # numpy is being imported: the entry point's own imports have begun
    interrupted(p, entry)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A PPO Lunar Lander run of 12,000 steps: more than 100 episodes, for run_summary."""
    out = str(tmp_path_factory.mktemp("interrupt") / "run")
    subprocess.run([sys.executable, "-m", "dylam_np.train", "lunar", "--total-steps", "12000",
                    "--checkpoint-every", "4096", "--quiet", "--out", out], cwd=ROOT, env=ENV,
                   check=True, timeout=300)
    return out


@pytest.mark.parametrize("argv", [
    ("evaluate", "{run}", "--episodes", "100000"),
    ("run_summary", "--out", "{tmp}/sum", "--evaluate", "100000", "{run}"),
])
def test_ctrl_c_mid_episode(argv, run_dir, tmp_path):
    argv = [a.format(run=run_dir, tmp=tmp_path) for a in argv]
    p = spawn(f"dylam_np.{argv[0]}", *argv[1:])
    loaded(p, "Box2D")  # the environment is made: its episodes are about to be played
    time.sleep(0.5)
    interrupted(p, argv[0])
    assert not os.path.exists(tmp_path / "sum")  # run_summary writes once the episodes are done
