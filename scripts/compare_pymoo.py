#!/usr/bin/env python3
"""beamopt's NSGA-II against pymoo's, side by side, on ZDT1-4, ZDT6 and DTLZ2.

Creates (or reuses) the virtual environment .venv/ with pymoo from PyPI, builds
`cargo build --release`, runs `beamopt bench optimizer --json` and pymoo's NSGA2 with the same
population, generations and seeds, and prints a markdown table: median and spread (min-max) of the
final hypervolume (reference point 1.1 in every objective) and the time per generation excluding
evaluation.

    python3 scripts/compare_pymoo.py [--seeds 10] [--generations 250] [--population 100] [--problems zdt1,...]
                                     [--save runs.json] [--reuse-pymoo runs.json]

`--save` writes every run of both tools; `--reuse-pymoo` takes pymoo's runs from such a file
(same population and generations; pymoo is the slow side) instead of running pymoo again. The
table also gives the Mann-Whitney U test's two-sided p-value of the hypervolumes
(normal approximation), to tell a real difference from seed noise.

Overhead, both sides, is (total run time - time inside the problem's evaluation) / generations, on
one core: beamopt runs with one evaluation thread; pymoo's `_evaluate` is wrapped with a timer.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv"
VENV_PYTHON = VENV / "bin" / "python"

# name -> (pymoo name, number of variables, number of objectives)
PROBLEMS = {
    "zdt1": ("zdt1", 30, 2),
    "zdt2": ("zdt2", 30, 2),
    "zdt3": ("zdt3", 30, 2),
    "zdt4": ("zdt4", 10, 2),
    "zdt6": ("zdt6", 10, 2),
    "dtlz2": ("dtlz2", 12, 3),
}


def ensure_venv():
    """Re-runs this script inside .venv/ (creating it and installing pymoo when needed)."""
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    if not VENV_PYTHON.exists():
        print("creating .venv/ with pymoo ...", file=sys.stderr)
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
        subprocess.run(
            [str(VENV_PYTHON), "-m", "pip", "install", "-q", "-r", str(ROOT / "scripts" / "requirements.txt")],
            check=True,
        )
    os.execv(str(VENV_PYTHON), [str(VENV_PYTHON), str(Path(__file__).resolve()), *sys.argv[1:]])


def run_beamopt(name, n_var, args):
    binary = ROOT / "target" / "release" / "beamopt"
    out = subprocess.run(
        [str(binary), "bench", "optimizer", "--problem", name, "--variables", str(n_var),
         "--seeds", str(args.seeds), "--population", str(args.population),
         "--generations", str(args.generations), "--json"],
        check=True, capture_output=True, text=True,
    ).stdout
    return json.loads(out)["runs"]


def run_pymoo(name, n_var, n_obj, args):
    import numpy as np
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.indicators.hv import HV
    from pymoo.indicators.igd import IGD
    from pymoo.optimize import minimize
    from pymoo.problems import get_problem

    runs = []
    for seed in range(1, args.seeds + 1):
        kwargs = {"n_var": n_var}
        if name == "dtlz2":
            kwargs["n_obj"] = n_obj
        problem = get_problem(name, **kwargs)
        spent = [0.0]
        evaluate = problem._evaluate

        def timed(x, out, *a, **k):
            started = time.perf_counter()
            evaluate(x, out, *a, **k)
            spent[0] += time.perf_counter() - started

        problem._evaluate = timed  # the instance attribute shadows the method pymoo calls
        started = time.perf_counter()
        result = minimize(problem, NSGA2(pop_size=args.population), ("n_gen", args.generations),
                          seed=seed, verbose=False)
        seconds = time.perf_counter() - started
        front = np.atleast_2d(result.F)
        runs.append({
            "seed": seed,
            "hypervolume": float(HV(ref_point=np.full(n_obj, 1.1))(front)),
            "igd": float(IGD(problem.pareto_front())(front)),
            "evaluations": int(result.algorithm.evaluator.n_eval),
            "overhead_seconds_per_generation": (seconds - spent[0]) / args.generations,
        })
    return runs


def mann_whitney_p(a, b):
    """Two-sided p-value of the Mann-Whitney U test (normal approximation, ties averaged)."""
    pooled = sorted([(v, 0) for v in a] + [(v, 1) for v in b])
    ranks = [0.0] * len(pooled)
    i = 0
    while i < len(pooled):
        j = i
        while j + 1 < len(pooled) and pooled[j + 1][0] == pooled[i][0]:
            j += 1
        for k in range(i, j + 1):
            ranks[k] = (i + j) / 2 + 1
        i = j + 1
    n1, n2 = len(a), len(b)
    u = sum(r for r, (_, side) in zip(ranks, pooled) if side == 0) - n1 * (n1 + 1) / 2
    sigma = (n1 * n2 * (n1 + n2 + 1) / 12) ** 0.5
    z = (u - n1 * n2 / 2) / sigma if sigma > 0 else 0.0
    return statistics.NormalDist().cdf(-abs(z)) * 2


def summary(runs, key):
    values = sorted(r[key] for r in runs)
    return statistics.median(values), values[0], values[-1]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--generations", type=int, default=250)
    parser.add_argument("--population", type=int, default=100)
    parser.add_argument("--problems", default=",".join(PROBLEMS))
    parser.add_argument("--save", help="write every run of both tools to this JSON file")
    parser.add_argument("--reuse-pymoo", help="take pymoo's runs from a file written by --save")
    args = parser.parse_args()
    ensure_venv()
    subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
    import pymoo

    stored = {}
    if args.reuse_pymoo:
        saved = json.loads(Path(args.reuse_pymoo).read_text())
        if (saved["population"], saved["generations"]) != (args.population, args.generations):
            sys.exit(f"{args.reuse_pymoo}: population and generations differ from this run's")
        stored = {name: row["pymoo"] for name, row in saved["problems"].items()}

    rows = []
    for name in args.problems.split(","):
        pymoo_name, n_var, n_obj = PROBLEMS[name]
        print(f"{name}: beamopt ...", file=sys.stderr)
        ours = run_beamopt(name, n_var, args)
        theirs = [r for r in stored.get(name, []) if r["seed"] <= args.seeds]
        if len(theirs) < args.seeds:
            print(f"{name}: pymoo ...", file=sys.stderr)
            theirs = run_pymoo(pymoo_name, n_var, n_obj, args)
        rows.append((name, n_var, ours, theirs))
    if args.save:
        problems = {name: {"beamopt": ours, "pymoo": theirs} for name, _, ours, theirs in rows}
        Path(args.save).write_text(json.dumps({
            "pymoo_version": pymoo.__version__, "population": args.population,
            "generations": args.generations, "problems": problems,
        }, indent=1))

    print(f"NSGA-II, population {args.population}, {args.generations} generations, seeds 1-{args.seeds}; "
          f"pymoo {pymoo.__version__}. Hypervolume: median (min-max), reference 1.1 in every objective. "
          "Overhead: time per generation excluding evaluation, one core.\n")
    print("| problem | n | HV beamopt | HV pymoo | HV p-value | IGD beamopt | IGD pymoo | overhead beamopt | overhead pymoo | ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, n_var, ours, theirs in rows:
        hv_o, hv_t = summary(ours, "hypervolume"), summary(theirs, "hypervolume")
        igd_o, igd_t = summary(ours, "igd")[0], summary(theirs, "igd")[0]
        ov_o, ov_t = summary(ours, "overhead_seconds_per_generation")[0], summary(theirs, "overhead_seconds_per_generation")[0]
        print(f"| {name} | {n_var} | {hv_o[0]:.4f} ({hv_o[1]:.4f}-{hv_o[2]:.4f}) "
              f"| {hv_t[0]:.4f} ({hv_t[1]:.4f}-{hv_t[2]:.4f}) "
              f"| {mann_whitney_p([r['hypervolume'] for r in ours], [r['hypervolume'] for r in theirs]):.2f} "
              f"| {igd_o:.4f} | {igd_t:.4f} "
              f"| {ov_o * 1e3:.3f} ms | {ov_t * 1e3:.2f} ms | 1/{ov_t / ov_o:.0f} |")


if __name__ == "__main__":
    main()
