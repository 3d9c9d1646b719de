#!/usr/bin/env python3
"""Reruns the optimisations of docs/paper-study.md over several seeds and reports, per problem,
the median and range of the best f_shape and f_work and of each of the paper's trend checks.

    cargo build --release
    python3 scripts/seeds.py                       # 10 seeds, all three problems, one thread each
    python3 scripts/seeds.py --seeds 3 --problems m-shape --out out/seeds

Each run is `beamopt optimize PROBLEM --seed S --json --threads T`; the result documents are kept
in --out (one JSON per run, reused when present, so an interrupted sweep continues). The report is
Markdown on standard output. Standard library only.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PROBLEMS = {
    "m-shape": "examples/m-shape.json",
    "ramp": "examples/ramp.json",
    "ramp-seeded": "examples/ramp-seeded.json",
}
PATCHES = ["M2", "M4", "M6", "M8"]
# The parameter study's best f_shape (docs/paper-study.md, section 1).
SWEEP_BEST_SHAPE = 0.103


def run(binary, problem, seed, threads, out_dir):
    path = os.path.join(out_dir, f"{problem}-seed{seed}.json")
    if os.path.exists(path):
        with open(path) as f:
            return json.load(f)
    started = time.monotonic()
    command = [binary, "optimize", os.path.join(ROOT, PROBLEMS[problem]), "--seed", str(seed),
               "--json", "--threads", str(threads)]
    output = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    result = json.loads(output)
    result.pop("checkpoint", None)
    result["wall_seconds"] = time.monotonic() - started
    with open(path, "w") as f:
        json.dump(result, f)
    return result


def best(front, kind):
    return min(front, key=lambda d: d["objectives"][kind])


def checks(problem, result):
    """The numbers a run contributes to the report (the paper's trend checks included)."""
    front = [d for d in result["front"] if "failure" not in d]
    shape, work = best(front, "shape"), best(front, "work")
    row = {
        "best f_shape": shape["objectives"]["shape"],
        "best -f_work (1e-4 J)": -work["objectives"]["work"] * 1e4,
        "front designs": len(front),
        "wall time (s)": result["wall_seconds"],
    }
    if problem == "m-shape":
        weakest = [min(PATCHES, key=lambda p: d["variables"][p]) for d in front]
        for patch in PATCHES:
            row[f"designs with {patch} weakest (%)"] = 100.0 * weakest.count(patch) / len(front)
        row["M8 weakest in most designs (1 = yes)"] = float(
            max(PATCHES, key=weakest.count) == "M8")
        strongest = max(PATCHES, key=lambda p: work["variables"][p])
        row["M4 highest in the best-work design (1 = yes)"] = float(strongest == "M4")
        m = [shape["variables"][p] for p in PATCHES]
        row["best-shape design: weakest / strongest patch"] = min(m) / max(m)
        row["beats the parameter study (1 = yes)"] = float(
            shape["objectives"]["shape"] < SWEEP_BEST_SHAPE)
    return row


def describe(values):
    values = sorted(values)
    return f"{statistics.median(values):.4g} [{values[0]:.4g}, {values[-1]:.4g}]"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds 1..N (default 10)")
    parser.add_argument("--problems", nargs="+", default=list(PROBLEMS), choices=list(PROBLEMS))
    parser.add_argument("--binary", default=os.path.join(ROOT, "target/release/beamopt"))
    parser.add_argument("--threads", type=int, default=1, help="threads per run (default 1)")
    parser.add_argument("--out", default=os.path.join(ROOT, "out/seeds"))
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    seeds = list(range(1, args.seeds + 1))
    rows = {}
    for problem in args.problems:
        rows[problem] = []
        for seed in seeds:
            result = run(args.binary, problem, seed, args.threads, args.out)
            rows[problem].append(checks(problem, result))
            print(f"{problem} seed {seed}: best f_shape {rows[problem][-1]['best f_shape']:.4g}",
                  file=sys.stderr)
    print(f"Seeds {seeds[0]}–{seeds[-1]}, {args.threads} thread(s) per run; "
          "median [min, max] over the seeds.\n")
    for problem in args.problems:
        print(f"### {problem} (`{PROBLEMS[problem]}`)\n")
        print("| | median [min, max] | per seed |")
        print("|---|---|---|")
        for key in rows[problem][0]:
            values = [r[key] for r in rows[problem]]
            per_seed = ", ".join(f"{v:.3g}" for v in values)
            print(f"| {key} | {describe(values)} | {per_seed} |")
        print()
    if "ramp" in rows and "ramp-seeded" in rows:
        pairs = zip(rows["ramp"], rows["ramp-seeded"])
        better = sum(1 for u, s in pairs if s["best f_shape"] < u["best f_shape"])
        print(f"Seeding the ramp lowered the best f_shape in {better} of {len(seeds)} seeds.\n")


if __name__ == "__main__":
    main()
