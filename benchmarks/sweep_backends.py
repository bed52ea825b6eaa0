"""The sweep's two backends side by side on this machine: wall time of Ray over local.

    python benchmarks/sweep_backends.py                          # 4 runs x 40k steps, 4 passes
    python benchmarks/sweep_backends.py --total-steps 20000 --out /tmp/backends

Runs the same small sweep (``soccer-grid --only Balanced,DyLam --seeds 2``: 4 runs, 2 at a
time) with the real command line, ``python -m dylam_np.sweep``, in four passes, each into a
fresh directory: local, ray, ray, local (``--workers 2``; ``--backend ray --workers 2``, a
local Ray instance of 2 CPUs that the sweep starts and stops). The order cancels a load
from other processes that rises or falls steadily during the benchmark. Each wall time is
measured around the whole command, so Ray's start-up and shut-down are in it; the runs'
own environment steps per second (``invocations.jsonl``) are printed beside it, to tell
start-up from training. Prints the ratio ray/local of the summed wall times (the target:
at most 1.15) and whether every run's CSVs are the same bytes on both backends. Needs Ray
(``pip install -r requirements-ray.txt``).
"""
import argparse
import os
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from dylam_np.runs.run_dir import read_invocations  # noqa: E402

CSVS = ("metrics.csv", "weights.csv", "losses.csv")


def run_backend(argv, out):
    """Wall time of one sweep command and the mean steps/s of its runs."""
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "dylam_np.sweep", *argv, "--out", out],
                          cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"{' '.join(argv)} failed ({proc.returncode}):\n{proc.stdout}{proc.stderr}")
    rates = [c["end_step"] / c["wall_s"] for name in sorted(os.listdir(out))
             for c in read_invocations(os.path.join(out, name))]
    return wall, sum(rates) / len(rates)


def same_bytes(a, b):
    names = sorted(os.listdir(a))
    if names != sorted(os.listdir(b)):
        return False
    for name in names:
        for csv in CSVS:
            with open(os.path.join(a, name, csv), "rb") as fa, \
                    open(os.path.join(b, name, csv), "rb") as fb:
                if fa.read() != fb.read():
                    return False
    return True


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--total-steps", type=int, default=40_000, help="steps per run (default 40k)")
    p.add_argument("--out", default=os.path.join(ROOT, "runs", "bench_sweep_backends"))
    args = p.parse_args()
    sweep = ["soccer-grid", "--only", "Balanced,DyLam", "--seeds", "2", "--total-steps",
             str(args.total_steps), "--workers", "2"]
    backends = {"local": [], "ray": ["--backend", "ray"]}
    print(f"4 runs of {args.total_steps:,} steps, 2 at a time, {os.cpu_count()} cores; passes "
          "local, ray, ray, local", flush=True)
    walls = {"local": [], "ray": []}
    for i, name in enumerate(("local", "ray", "ray", "local")):
        load = os.getloadavg()[0]
        wall, rate = run_backend(sweep + backends[name], os.path.join(args.out, f"{name}{i}"))
        walls[name].append(wall)
        print(f"{name:<6} {wall:6.1f} s wall, runs at {rate:,.0f} steps/s (load average "
              f"{load:.1f} before)", flush=True)
    identical = all(same_bytes(os.path.join(args.out, "local0"), os.path.join(args.out, d))
                    for d in ("ray1", "ray2", "local3"))
    print(f"wall time ray/local: {sum(walls['ray']) / sum(walls['local']):.3f} (target <= "
          f"1.15); CSVs identical on both backends: {'yes' if identical else 'NO'}; load "
          f"average now {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
