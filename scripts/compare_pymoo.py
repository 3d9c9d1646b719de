#!/usr/bin/env python3
"""beamopt's NSGA-II against pymoo's, side by side, on ZDT1-4, ZDT6 and DTLZ2.

Creates (or reuses) the virtual environment .venv/ with pymoo from PyPI, builds
`cargo build --release`, runs `beamopt bench optimizer --json` and pymoo's NSGA2 with the same
population, generations and seeds, and prints a markdown table: median and spread (min-max) of the
final hypervolume (reference point 1.1 in every objective) and the time per generation excluding
evaluation.

    python3 scripts/compare_pymoo.py [--seeds 10] [--generations 250] [--population 100] [--problems zdt1,...]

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


def summary(runs, key):
    values = sorted(r[key] for r in runs)
    return statistics.median(values), values[0], values[-1]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--generations", type=int, default=250)
    parser.add_argument("--population", type=int, default=100)
    parser.add_argument("--problems", default=",".join(PROBLEMS))
    args = parser.parse_args()
    ensure_venv()
    subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
    import pymoo

    rows = []
    for name in args.problems.split(","):
        pymoo_name, n_var, n_obj = PROBLEMS[name]
        print(f"{name}: beamopt ...", file=sys.stderr)
        ours = run_beamopt(name, n_var, args)
        print(f"{name}: pymoo ...", file=sys.stderr)
        theirs = run_pymoo(pymoo_name, n_var, n_obj, args)
        rows.append((name, n_var, ours, theirs))

    print(f"NSGA-II, population {args.population}, {args.generations} generations, seeds 1-{args.seeds}; "
          f"pymoo {pymoo.__version__}. Hypervolume: median (min-max), reference 1.1 in every objective. "
          "Overhead: time per generation excluding evaluation, one core.\n")
    print("| problem | n | HV beamopt | HV pymoo | IGD beamopt | IGD pymoo | overhead beamopt | overhead pymoo | ratio |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, n_var, ours, theirs in rows:
        hv_o, hv_t = summary(ours, "hypervolume"), summary(theirs, "hypervolume")
        igd_o, igd_t = summary(ours, "igd")[0], summary(theirs, "igd")[0]
        ov_o, ov_t = summary(ours, "overhead_seconds_per_generation")[0], summary(theirs, "overhead_seconds_per_generation")[0]
        print(f"| {name} | {n_var} | {hv_o[0]:.4f} ({hv_o[1]:.4f}-{hv_o[2]:.4f}) "
              f"| {hv_t[0]:.4f} ({hv_t[1]:.4f}-{hv_t[2]:.4f}) | {igd_o:.4f} | {igd_t:.4f} "
              f"| {ov_o * 1e3:.3f} ms | {ov_t * 1e3:.2f} ms | 1/{ov_t / ov_o:.0f} |")


if __name__ == "__main__":
    main()
