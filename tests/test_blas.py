"""One BLAS setting however a run starts (``dylam_np/core/blas.py``).

A run's floats depend on the BLAS thread count, so the loops fix it at run time. The test
that matters is the last: the same short run, started by the command line with one BLAS
thread and started in a process that imported numpy first with two (what a notebook does),
writes the same bytes. Planted bug, checked: without ``@one_blas_thread`` the second process
trains with two threads and its CSVs differ from the first's (both presets).
"""
import filecmp
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from dylam_np.core import blas

ROOT = Path(__file__).resolve().parents[1]


def _threads():
    return blas.blas_config()["threads"]


def test_the_limit_holds_inside_and_is_lifted_after():
    with threadpool_limits(limits=2, user_api="blas"):
        seen = []

        @blas.one_blas_thread
        def inner():
            seen.append(_threads())

        @blas.one_blas_thread
        def outer():
            seen.append(_threads())
            inner()
            seen.append(_threads())  # the nested call did not lift the limit

        outer()
        assert seen == [blas.BLAS_THREADS] * 3
        assert _threads() == 2


def test_an_exception_lifts_the_limit_too():
    with threadpool_limits(limits=2, user_api="blas"):
        @blas.one_blas_thread
        def fails():
            raise RuntimeError("boom")

        with pytest.raises(RuntimeError):
            fails()
        assert _threads() == 2


def test_blas_config_names_the_library_and_its_kernel():
    cfg = blas.blas_config()
    assert cfg["blas"] and cfg["kernel"] and cfg["threads"] >= 1


#: A notebook's way of starting a run: numpy imported first, two BLAS threads, then train().
IN_PROCESS = """
import sys, numpy as np
from threadpoolctl import threadpool_limits
threadpool_limits(limits=2, user_api="blas")
from dylam_np.runs import options, run_config as cli, train
config = cli.resolve_config(options.train_parser().parse_args(sys.argv[1:]))
assert train.train(config, quiet=True)
"""


@pytest.mark.parametrize("preset,steps", [("soccer", 10_600), ("lunar", 6_000)])
def test_command_line_and_a_process_with_two_blas_threads_write_the_same_bytes(
        tmp_path, preset, steps):
    args = [preset, "--total-steps", str(steps), "--seed", "3", "--quiet",
            "--checkpoint-every", str(steps)]
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT))
    cli_dir, lib_dir = tmp_path / "cli", tmp_path / "lib"
    subprocess.run([sys.executable, "-m", "dylam_np.train", *args, "--out", str(cli_dir)],
                   check=True, cwd=ROOT, env=dict(env, OPENBLAS_NUM_THREADS="1"),
                   capture_output=True)
    subprocess.run([sys.executable, "-c", IN_PROCESS, *args, "--out", str(lib_dir)],
                   check=True, cwd=ROOT, env=env, capture_output=True)
    for name in ("metrics.csv", "weights.csv", "losses.csv"):
        assert filecmp.cmp(cli_dir / name, lib_dir / name, shallow=False), name
    a, b = np.load(cli_dir / "checkpoint.npz"), np.load(lib_dir / "checkpoint.npz")
    weights = [k for k in a.files if a[k].dtype.kind == "f"]
    assert weights and all(np.array_equal(a[k], b[k]) for k in weights)
