"""Summaries of LunarLanderStrat run directories for docs/lunar_study.md.

    python studies/lunar_study.py table runs/base_1m_s*          # first 200, peak, final, landed
    python studies/lunar_study.py detail runs/base_2m_s1 --every 100000

``table``: per run, the step at which the 100-episode mean original return first reaches
200, its peak, its final value and the final 100-episode landing rate, then per group of
runs (the name without ``_s<seed>``) the count of seeds reaching 200 and the medians.
``detail``: windows of the run: mean original return, landing rate, episode length, each
component's mean return and mean weight, entropy, approx KL, learning rate and (with
``log_heads``) each head's explained variance and advantage std.
"""
import argparse
import os
import re
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from dylam_np.runs.run_dir import load_csv  # noqa: E402
from dylam_np.experiments.measures import episode_facts  # noqa: E402

SHORT = ["X", "Y", "SpX", "SpY", "Ang", "PwX", "PwY", "LgL", "LgR", "Land"]


def summarise(run_dir, target=200.0, window=100):
    f = episode_facts(load_csv(os.path.join(run_dir, "metrics.csv")), window, (target,))
    return {"first_200": f["first_reach"][f"{target:g}"], "peak": f["peak_return"],
            "peak_step": f["peak_step"], "final": f["final_return"],
            "landed": f["final_success"], "steps": f["last_step"]}


def table(dirs):
    groups = {}
    print(f"{'run':<28}{'first>=200':>11}{'peak':>8}{'final':>8}{'landed':>7}")
    for d in dirs:
        r = summarise(d)
        name = os.path.basename(d.rstrip("/"))
        groups.setdefault(re.sub(r"_s\d+$", "", name), []).append(r)
        first = f"{r['first_200']:,}" if r["first_200"] is not None else "never"
        print(f"{name:<28}{first:>11}{r['peak']:8.1f}{r['final']:8.1f}{r['landed']:7.2f}")
    print()
    for g, rows in groups.items():
        firsts = np.array([r["first_200"] if r["first_200"] is not None else np.inf for r in rows])
        n_hit = int(np.isfinite(firsts).sum())
        med = np.median(firsts)
        med_s = f"{int(med):,}" if np.isfinite(med) else "never"
        print(f"{g:<24} reached 200: {n_hit}/{len(rows)}, median first {med_s}, median peak "
              f"{np.median([r['peak'] for r in rows]):.1f}, median final "
              f"{np.median([r['final'] for r in rows]):.1f}, median landed "
              f"{np.median([r['landed'] for r in rows]):.2f}")


def detail(run_dir, every):
    m = load_csv(os.path.join(run_dir, "metrics.csv"))
    w = load_csv(os.path.join(run_dir, "weights.csv"))
    lo = load_csv(os.path.join(run_dir, "losses.csv"))
    comps = [k for k in m if k.startswith("return_")]
    lams = [k for k in w if k.startswith("lambda_")]
    edges = np.arange(0, m["step"][-1] + every, every)
    print(f"{run_dir}: windows of {every:,} steps; component returns (mean) | weights (mean)")
    head = (f"{'to step':>9}{'ret':>7}{'land':>5}{'len':>5} | " + "".join(f"{s:>6}" for s in SHORT)
            + " | " + "".join(f"{s:>5}" for s in SHORT) + " |   ent    kl     lr")
    print(head)
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (m["step"] > a) & (m["step"] <= b)
        ws = (w["step"] > a) & (w["step"] <= b)
        ls = (lo["step"] > a) & (lo["step"] <= b)
        if not sel.any():
            continue
        line = (f"{b:>9,}{m['original_return'][sel].mean():7.1f}{m['landed'][sel].mean():5.2f}"
                f"{m['length'][sel].mean():5.0f} | "
                + "".join(f"{m[c][sel].mean():6.2f}" for c in comps) + " | "
                + "".join(f"{w[c][ws].mean():5.2f}" for c in lams)
                + f" | {lo['entropy'][ls].mean():5.3f} {lo['approx_kl'][ls].mean():.4f} "
                  f"{lo['learning_rate'][ls].mean():.1e}")
        print(line)
    if "ev_0" in lo:
        n = len(comps)
        print("\nper-head critic: explained variance | advantage std | lambda_i * astd_i share (%)")
        print(f"{'to step':>9} | " + "".join(f"{s:>6}" for s in SHORT) + " | "
              + "".join(f"{s:>7}" for s in SHORT) + " | " + "".join(f"{s:>5}" for s in SHORT))
        wl = np.array([w[c] for c in lams]).T
        for a, b in zip(edges[:-1], edges[1:]):
            ls = (lo["step"] > a) & (lo["step"] <= b)
            ws = (w["step"] > a) & (w["step"] <= b)
            if not ls.any():
                continue
            ev = [np.nanmean(lo[f"ev_{i}"][ls]) for i in range(n)]
            astd = np.array([lo[f"astd_{i}"][ls] for i in range(n)]).T
            k = min(len(astd), ws.sum())
            contrib = (wl[ws][:k] * astd[:k]).mean(axis=0)
            share = 100 * contrib / max(contrib.sum(), 1e-12)
            print(f"{b:>9,} | " + "".join(f"{x:6.2f}" for x in ev) + " | "
                  + "".join(f"{x:7.4f}" for x in astd.mean(axis=0)) + " | "
                  + "".join(f"{x:5.0f}" for x in share))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("what", choices=("table", "detail"))
    p.add_argument("dirs", nargs="+")
    p.add_argument("--every", type=int, default=100_000)
    args = p.parse_args()
    if args.what == "table":
        table(args.dirs)
    else:
        for d in args.dirs:
            detail(d, args.every)


if __name__ == "__main__":
    main()


def annulment(run_dir, thresh=0.005, tail=200_000):
    """For each component: share of weight updates with lambda < thresh, the first step
    after which lambda stays below it for 100k steps, and the mean episode return in the
    100k steps after that step against the last ``tail`` steps of the run."""
    m = load_csv(os.path.join(run_dir, "metrics.csv"))
    w = load_csv(os.path.join(run_dir, "weights.csv"))
    names = [k[len("lambda_"):] for k in w if k.startswith("lambda_")]
    end = m["step"][-1]
    rows = []
    for n in names:
        lam, st = w[f"lambda_{n}"], w["step"]
        low = lam < thresh
        start = None
        for i in np.flatnonzero(low):
            j = (st >= st[i]) & (st <= st[i] + 100_000)
            if low[j].all() and st[i] + 100_000 <= end:
                start = st[i]
                break
        ret = m[f"return_{n}"]
        after = ret[(m["step"] > start) & (m["step"] <= start + 100_000)].mean() if start else np.nan
        last = ret[m["step"] > end - tail].mean()
        rows.append((n, low.mean(), start, after, last))
    return rows
