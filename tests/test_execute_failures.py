"""``notebooks/execute.py`` when a notebook cannot be run or written: a kernel that dies, a
cell that fails and a notebook that cannot be written back are each one line on stderr and
exit code 1 (the kernel's own log lines aside), with the notebook left as it was; a
notebook that cannot be written is refused before anything runs (exit 2, as all bad input)."""
import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.execute_script import load as load_execute_script

ROOT = Path(__file__).resolve().parents[1]
PROG = "python notebooks/execute.py"


def _execute():
    return load_execute_script("notebook_execute_failures")


def notebook(tmp_path, source, name="nb.ipynb"):
    path = tmp_path / name
    path.write_text(json.dumps({
        "cells": [{"cell_type": "code", "execution_count": None, "id": "a1", "metadata": {},
                   "outputs": [], "source": [source]}],
        "metadata": {}, "nbformat": 4, "nbformat_minor": 5}))
    return path


def program_lines(stderr):
    """stderr without the kernel's own log lines."""
    return [x for x in stderr.splitlines() if x.strip() and not x.startswith("[IPKernelApp]")]


@pytest.mark.parametrize("source, says", [
    ("import os; os._exit(1)", "the kernel died"),
    ("1 / 0", "a cell raised ZeroDivisionError"),
])
def test_a_dead_kernel_or_a_failing_cell_is_one_line_and_exit_1(tmp_path, source, says):
    path = notebook(tmp_path, source)
    before = path.read_bytes()
    proc = subprocess.run([sys.executable, str(ROOT / "notebooks" / "execute.py"), str(path)],
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    lines = program_lines(proc.stderr)
    assert len(lines) == 1 and lines[0].startswith(f"{PROG}: error: {path}: {says}"), lines
    assert lines[0].endswith("file left unchanged")
    assert path.read_bytes() == before and os.listdir(tmp_path) == ["nb.ipynb"]


def test_a_notebook_that_cannot_be_written_back_is_refused_before_it_runs(tmp_path, capsys,
                                                                          monkeypatch):
    execute = _execute()
    path = notebook(tmp_path, "print(1)")
    access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: (Path(p) != path) and access(p, mode))
    monkeypatch.setattr(execute, "run", lambda *a: pytest.fail("a notebook ran"))
    assert execute.main([str(path)]) == 2
    assert capsys.readouterr().err == (f"{PROG}: error: {path}: cannot be written back "
                                       "(permission denied on the file); nothing run\n")


def test_a_write_that_fails_after_the_run_is_one_line_and_leaves_the_notebook(tmp_path, capsys,
                                                                            monkeypatch):
    execute = _execute()
    path = notebook(tmp_path, "print(1)")
    before = path.read_bytes()
    monkeypatch.setattr(execute, "run", lambda nb, ksm, timeout: 0.0)  # as if it ran

    def full(src, dst):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(os, "replace", full)
    assert execute.main([str(path)]) == 1
    assert capsys.readouterr().err == (f"{PROG}: error: {path}: ran, but cannot be written "
                                       "(No space left on device); file left unchanged\n")
    assert path.read_bytes() == before and os.listdir(tmp_path) == ["nb.ipynb"]


def test_write_notebook_writes_what_nbformat_writes(tmp_path):
    import nbformat
    execute = _execute()
    path = notebook(tmp_path, "print(1)")
    nb = nbformat.read(path, as_version=4)
    nb.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text="1\n")]
    os.chmod(path, 0o640)
    execute.write_notebook(nb, path)
    nbformat.write(nb, tmp_path / "direct.ipynb")
    assert path.read_bytes() == (tmp_path / "direct.ipynb").read_bytes()
    assert path.stat().st_mode & 0o777 == 0o640


@pytest.mark.parametrize("delay", [0.3, 8])  # while the kernel starts; in the cell's sleep
def test_ctrl_c_in_a_running_cell_is_one_line_and_exit_130(tmp_path, delay):
    import signal
    import time
    path = notebook(tmp_path, "import time\nprint('started', flush=True)\ntime.sleep(120)")
    before = path.read_bytes()
    # as a terminal's Ctrl-C: SIGINT to the whole process group, the kernel included
    proc = subprocess.Popen([sys.executable, str(ROOT / "notebooks" / "execute.py"), str(path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        assert proc.stdout.readline().endswith(": running ...\n")
        time.sleep(delay)
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130 and "Traceback" not in err, err
    lines = program_lines(err)
    assert lines == [f"{PROG}: interrupted: {path} left unchanged"], lines
    assert path.read_bytes() == before and os.listdir(tmp_path) == ["nb.ipynb"]


@pytest.mark.parametrize("argv, delay", [(["--check"], 0.3), (["--check"], 1.0),
                                         (["--check"], 2.0), ([], 0.5)])
def test_ctrl_c_while_the_libraries_import_or_in_check_is_one_line_and_exit_130(tmp_path, argv,
                                                                              delay):
    import signal
    import time
    path = notebook(tmp_path, "print(1)")
    before = path.read_bytes()
    names = [str(path)]
    if argv == ["--check"]:  # enough notebooks to read that the check is still running at
        # the signal on any machine (each takes a millisecond or two to read and validate)
        many = tmp_path / "many"
        many.mkdir()
        for i in range(8000):
            (many / f"nb{i}.ipynb").write_bytes(before)
        names = sorted(str(p) for p in many.iterdir())
    proc = subprocess.Popen([sys.executable, str(ROOT / "notebooks" / "execute.py"), *argv,
                             *names], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    # while the libraries import nothing is running yet; a machine fast enough to have
    # started the kernel by then names the notebook it leaves as it was
    allowed = [[f"{PROG}: interrupted: nothing written"]]
    if not argv:
        allowed.append([f"{PROG}: interrupted: {path} left unchanged"])
    assert program_lines(err) in allowed, err
    assert path.read_bytes() == before
