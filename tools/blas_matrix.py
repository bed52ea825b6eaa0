"""Run the tests under several BLAS kernels and thread counts: what another CPU would see.

OpenBLAS picks its kernels from the CPU, or from ``OPENBLAS_CORETYPE`` (Haswell, SkylakeX,
Sandybridge, Prescott, ...), and its thread count from ``OPENBLAS_NUM_THREADS``. A number that
moves between two of these settings depends on the CPU and may not be compared exactly
(``tests/test_notebooks.py``, the ``cpu-dependent`` tag). Usage::

    python tools/blas_matrix.py                                  # the matrix, whole suite each
    python tools/blas_matrix.py --combos Sandybridge:2           # one combination (CI's second)
    python tools/blas_matrix.py --combos default:1,Prescott:2 -- tests/test_notebooks.py -x

A combination is ``KERNEL:THREADS``; ``default`` leaves ``OPENBLAS_CORETYPE`` unset (this CPU's
own choice). A kernel that needs instructions this CPU lacks (SkylakeX without AVX-512) dies
of SIGILL at its first matrix product; it is reported as not runnable here and not counted as
a failure. Exit code 1 if any runnable combination failed, 2 on bad input.
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_COMBOS = ("default:1", "default:2", "Haswell:2", "SkylakeX:2", "Sandybridge:1",
                  "Sandybridge:2", "Prescott:1", "Prescott:2")
#: What a fresh interpreter reports of its BLAS after one product (``dylam_np.core.blas``).
PROBE = ("import json, numpy as np\n"
         "np.ones((64, 64)) @ np.ones((64, 64))\n"
         "from dylam_np.core.blas import blas_config\n"
         "print(json.dumps(blas_config()))")


def parse_combos(text):
    """``[(kernel or None, threads)]`` from ``"default:1,Sandybridge:2"``; ValueError naming
    the bad item."""
    combos = []
    for item in text.split(","):
        kernel, sep, threads = item.strip().partition(":")
        if not sep or not kernel or not threads.isdigit() or int(threads) < 1:
            raise ValueError(f"combination {item.strip()!r} is not KERNEL:THREADS "
                             "(e.g. Sandybridge:2, default:1)")
        combos.append((None if kernel == "default" else kernel, int(threads)))
    return combos


def environment(kernel, threads):
    """This process's environment with the combination's two variables set."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS=str(threads), MPLBACKEND="Agg")
    env.pop("OPENBLAS_CORETYPE", None)
    if kernel:
        env["OPENBLAS_CORETYPE"] = kernel
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    return env


def probe(env):
    """The BLAS a fresh interpreter gets under ``env`` (``blas_config()``), or None if this CPU
    cannot run the kernel (the interpreter died of a signal such as SIGILL)."""
    done = subprocess.run([sys.executable, "-c", PROBE], cwd=ROOT, env=env,
                          capture_output=True, text=True)
    if done.returncode < 0 or done.returncode == 128 + signal.SIGILL:
        return None
    done.check_returncode()
    return json.loads(done.stdout)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python tools/blas_matrix.py",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--combos", default=",".join(DEFAULT_COMBOS),
                        help="KERNEL:THREADS,... (default: %(default)s)")
    parser.add_argument("pytest_args", nargs="*",
                        help="after --: what pytest runs (default: the whole suite, -q)")
    args = parser.parse_args(argv)
    try:
        combos = parse_combos(args.combos)
    except ValueError as e:
        parser.error(str(e))
    rows, failed = [], False
    for kernel, threads in combos:
        name = f"{kernel or 'default'}:{threads}"
        env = environment(kernel, threads)
        blas = probe(env)
        if blas is None:
            rows.append((name, "-", "not runnable on this CPU (SIGILL)", "-"))
            print(f"== {name}: not runnable on this CPU (the kernel's instructions are missing)",
                  flush=True)
            continue
        print(f"== {name}: {blas['blas']} {blas['version']}, kernel {blas['kernel']}, "
              f"{blas['threads']} threads", flush=True)
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                               *(args.pytest_args or [])], cwd=ROOT, env=env,
                              capture_output=True, text=True)
        minutes = (time.perf_counter() - start) / 60
        lines = done.stdout.strip().splitlines()
        summary = lines[-1].strip("= ") if lines else "(no output)"
        if done.returncode != 0:
            failed = True
            print("\n".join(lines[-60:]), flush=True)
        print(f"   {summary} ({minutes:.1f} min)", flush=True)
        rows.append((name, blas["kernel"], summary, f"{minutes:.1f} min"))
    print("\n| combination | kernel used | tests | time |\n|---|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
