"""A refused ``--out`` leaves nothing behind: a path too long for the filesystem (or a part
longer than a file name may be) is refused before any directory is made, and a directory
tree whose making fails partway is removed again (``runs.locking.make_dirs``)."""
import os
import subprocess
import sys

import pytest

from dylam_np.runs import locking

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cli(*argv):
    return subprocess.run([sys.executable, "-m", *argv], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, env=dict(os.environ, MPLBACKEND="Agg"))


@pytest.mark.parametrize("argv", [
    ("dylam_np.train", "lunar", "--total-steps", "512", "--quiet", "--out", "{out}"),
    ("dylam_np.train", "lunar", "--dry-run", "--out", "{out}"),
    ("dylam_np.sweep", "soccer-tau", "--only", "DyLam_tau0", "--seeds", "1", "--out", "{out}"),
    ("dylam_np.run_summary", "--out", "{out}", "docs/data/soccer/Balanced__1"),
])
@pytest.mark.parametrize("shape", ["long", "part"])
def test_a_refused_out_leaves_nothing_behind(tmp_path, argv, shape):
    out = str(tmp_path / ("/".join(["d" * 200] * 25) if shape == "long" else "x" * 300))
    proc = cli(*[a.format(out=out) for a in argv])
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
    want = "longer than a path may be here" if shape == "long" else \
        "longer than a file name may be here"
    assert want in proc.stderr, proc.stderr
    assert os.listdir(tmp_path) == []


def test_make_dirs_removes_what_it_made_when_it_fails_partway(tmp_path, monkeypatch):
    mkdir, calls = os.mkdir, []

    def failing(path, *args):
        calls.append(path)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        mkdir(path, *args)
    monkeypatch.setattr(os, "mkdir", failing)
    with pytest.raises(OSError, match="No space"):
        locking.make_dirs(tmp_path / "a" / "b" / "c" / "d")
    assert os.listdir(tmp_path) == []
    monkeypatch.setattr(os, "mkdir", mkdir)
    made = locking.make_dirs(tmp_path / "a" / "b")
    assert made == [str(tmp_path / "a"), str(tmp_path / "a" / "b")]
    assert locking.make_dirs(tmp_path / "a" / "b") == []  # already there: nothing made


def test_a_lock_that_cannot_be_taken_removes_the_directories_it_made(tmp_path, monkeypatch):
    def no_open(*args, **kwargs):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(os, "open", no_open)
    with pytest.raises(locking.UsageError, match="No space left on device"):
        locking.DirLock(tmp_path / "x" / "y").acquire()
    assert os.listdir(tmp_path) == []
