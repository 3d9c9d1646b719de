#!/usr/bin/env bash
# The robust-design study of docs/robust-design.md, from fresh runs: the paper's M-shape problem
# (examples/m-shape.json) with 5 % normal scatter on the EAP and passive moduli and on the MAE
# remanence (one draw shared by the four patches).
#   1. the nominal front, and a front optimised for mean + 2·std of f_shape (first order);
#   2. every design of both fronts re-evaluated under scatter (SAMPLES Sobol' draws, the same
#      draws for every design): which nominal designs keep their place, which are knife-edge;
#   3. first order against 64, 256 and 1,024 draws on a few designs of the nominal front: the
#      error against a 4,096-draw reference, and the time per design.
# Prints the tables as Markdown and keeps every document and result under OUT.
#
#   scripts/robust-study.sh                      # release binary (cargo build --release)
#   BIN=path OUT=dir scripts/robust-study.sh     # another binary, another directory
#   GENERATIONS=50 scripts/robust-study.sh       # a shorter optimisation
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
BIN=${BIN:-$root/target/release/beamopt}
OUT=${OUT:-$root/target/robust-study}
GENERATIONS=${GENERATIONS:-200}
SAMPLES=${SAMPLES:-256}
if [ ! -x "$BIN" ]; then
  (cd "$root" && cargo build --release --bin beamopt)
fi
mkdir -p "$OUT"
export BIN OUT GENERATIONS SAMPLES ROOT="$root"

python3 - <<'PY'
import json, os, subprocess, time

BIN, OUT, ROOT = os.environ["BIN"], os.environ["OUT"], os.environ["ROOT"]
GENERATIONS, SAMPLES = int(os.environ["GENERATIONS"]), int(os.environ["SAMPLES"])
problem = json.load(open(f"{ROOT}/examples/m-shape.json"))
remanences = [f"/beam/segments/{s}/layers/2/magnetization/remanence" for s in (1, 3, 5, 7)]
lengths = [f"/beam/segments/{s}/length" for s in range(8)]


def scatter(method):
    return {
        "inputs": [
            {"name": "eap_modulus", "paths": ["/beam/materials/eap/youngs_modulus"],
             "distribution": "normal", "relative_std": 0.05},
            {"name": "passive_modulus", "paths": ["/beam/materials/passive/youngs_modulus"],
             "distribution": "normal", "relative_std": 0.05},
            {"name": "remanence", "paths": remanences, "distribution": "normal",
             "relative_std": 0.05},
        ],
        "method": method,
        "quantiles": [0.05, 0.95],
    }


def sobol(samples):
    return {"sampling": {"samples": samples, "seed": 1, "sequence": "sobol"}}


def run(args, document=None):
    started = time.perf_counter()
    text = subprocess.run([BIN, *args], input=None if document is None else json.dumps(document),
                          capture_output=True, text=True, check=True).stdout
    return json.loads(text), time.perf_counter() - started


def optimise(name, document):
    path = f"{OUT}/{name}-problem.json"
    json.dump(document, open(path, "w"), indent=1)
    result, seconds = run(["optimize", path, "--json", "--generations", str(GENERATIONS),
                           "--out", f"{OUT}/{name}"])
    print(f"{name} front: {len(result['front'])} designs, {result['evaluations']} evaluations, "
          f"{seconds:.1f} s")
    return result["front"]


def set_pointer(document, pointer, value):
    *parents, last = [int(p) if p.isdigit() else p for p in pointer.strip("/").split("/")]
    for p in parents:
        document = document[p]
    document[last] = value


def design_document(design, method):
    """The simulation document of a front design, with the scatter analysed by `method`."""
    document = json.loads(json.dumps(problem["base"]))
    values = design["variables"]
    for name, path in zip(("M2", "M4", "M6", "M8"), remanences):
        set_pointer(document, path, values[name])
    for length, path in zip(values["lengths"], lengths):
        set_pointer(document, path, length)
    document["objectives"] = [{k: v for k, v in o.items() if k != "statistic"}
                              for o in problem["objectives"]]
    document["uncertainty"] = scatter(method)
    return document


def analyse(design, method):
    result, seconds = run(["simulate", "--compact", "-"], design_document(design, method))
    return result, seconds


def dominates(a, b):
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def non_dominated(points):
    return [i for i, p in enumerate(points) if not any(dominates(q, p) for q in points)]


# 1. The two fronts.
nominal_front = optimise("nominal", problem)
robust_problem = json.loads(json.dumps(problem))
robust_problem["base"]["uncertainty"] = scatter("first_order")
robust_problem["objectives"][0]["statistic"] = {"mean_plus_std": 2}
robust_front = optimise("robust", robust_problem)

# 2. Every design of both fronts under the same SAMPLES draws.
rows = []
for label, front in (("nominal", nominal_front), ("robust", robust_front)):
    for k, design in enumerate(front):
        result, seconds = analyse(design, sobol(SAMPLES))
        u = result["uncertainty"]
        shape = u["objectives"]["shape"]
        rows.append({
            "front": label, "k": k, "nominal": result["objectives"],
            "shape_mean": shape["mean"], "shape_std": shape["std"],
            "robust_shape": shape["mean"] + 2 * shape["std"],
            "cost_mean": u["objectives"]["cost"]["mean"],
            "work_mean": u["objectives"]["work"]["mean"],
            "branch_change": u["branch_change_probability"], "failed": u["failed"],
            "seconds": seconds,
        })
json.dump(rows, open(f"{OUT}/scatter.json", "w"), indent=1)
nominal_rows = [r for r in rows if r["front"] == "nominal"]
robust_rows = [r for r in rows if r["front"] == "robust"]
# Place under scatter: non-dominated in (mean + 2 std of f_shape, mean cost, mean work) among
# the nominal front's own designs; and the ranking by f_shape, nominal against mean + 2 std.
kept = non_dominated([(r["robust_shape"], r["cost_mean"], r["work_mean"]) for r in nominal_rows])
print(f"\nnominal front under scatter ({SAMPLES} Sobol' draws): {len(kept)} of "
      f"{len(nominal_rows)} designs stay non-dominated in (f_shape mean+2std, cost, work)")
changed = [r for r in nominal_rows if r["branch_change"] > 0]
print(f"designs with a branch change in some draw: {len(changed)} of {len(nominal_rows)}")
by_nominal = sorted(nominal_rows, key=lambda r: r["nominal"]["shape"])
by_robust = sorted(nominal_rows, key=lambda r: r["robust_shape"])
for top in (5, 10, 20):
    same = {r["k"] for r in by_nominal[:top]} & {r["k"] for r in by_robust[:top]}
    print(f"of the {top} best designs by nominal f_shape, {len(same)} are among the {top} best "
          f"by mean+2std")
# Knife-edge: among the 20 best shapes, the largest rise of mean + 2 std over the nominal value.
for r in nominal_rows:
    r["rise"] = r["robust_shape"] / r["nominal"]["shape"] - 1
print("\n| design (nominal front) | rank by nominal f_shape | f_shape nominal | mean | std | mean+2std | rank by mean+2std | branch-change probability |")
print("|---|---:|---:|---:|---:|---:|---:|---:|")
for r in sorted(by_nominal[:20], key=lambda r: -r["rise"])[:6]:
    print(f"| {r['k']} | {by_nominal.index(r) + 1} | {r['nominal']['shape']:.4f} | {r['shape_mean']:.4f} | "
          f"{r['shape_std']:.4f} | {r['robust_shape']:.4f} | {by_robust.index(r) + 1} | "
          f"{r['branch_change']:.3f} |")


def best(rows_, key):
    return min(rows_, key=lambda r: r[key])


robust_first_order = {k: d["objectives"]["shape"] for k, d in enumerate(robust_front)}
print("\n| front | best nominal f_shape | its mean+2std (sampled) | best mean+2std (sampled) | that design's nominal f_shape | its cost | its work | its first-order mean+2std |")
print("|---|---:|---:|---:|---:|---:|---:|---:|")
for label, rs in (("nominal", nominal_rows), ("robust (mean+2std, first order)", robust_rows)):
    for r in rs:
        r["nominal_shape"] = r["nominal"]["shape"]
    a, b = best(rs, "nominal_shape"), best(rs, "robust_shape")
    first = f"{robust_first_order[b['k']]:.4f}" if rs is robust_rows else "—"
    print(f"| {label} | {a['nominal_shape']:.4f} | {a['robust_shape']:.4f} | {b['robust_shape']:.4f} | "
          f"{b['nominal_shape']:.4f} | {b['nominal']['cost']:.3f} | {b['nominal']['work']:.3e} | {first} |")

# 3. What accuracy costs: designs of rank 1, 5, 10, 25 and 50 by nominal f_shape, against a
# 4,096-draw reference.
by_shape = sorted(range(len(nominal_front)), key=lambda k: nominal_front[k]["objectives"]["shape"])
picks = [by_shape[rank] for rank in (0, 4, 9, 24, 49) if rank < len(by_shape)]
accuracy = []
print("\n| design (rank) | method | f_shape mean (relative error) | f_shape std (relative error) | tip angle std error (°) | time per design (s) |")
print("|---|---|---:|---:|---:|---:|")
for k in picks:
    design = nominal_front[k]
    reference, reference_seconds = analyse(design, sobol(4096))
    ref = reference["uncertainty"]
    ref_mean, ref_std = ref["objectives"]["shape"]["mean"], ref["objectives"]["shape"]["std"]
    rank = by_shape.index(k) + 1
    print(f"| {k} ({rank}) | 4,096 draws (reference) | {ref_mean:.5f} | {ref_std:.5f} | — | {reference_seconds:.3f} |")
    for name, method in (("first order", "first_order"), ("64 draws", sobol(64)),
                         ("256 draws", sobol(256)), ("1,024 draws", sobol(1024))):
        result, seconds = analyse(design, method)
        u = result["uncertainty"]
        mean_error = u["objectives"]["shape"]["mean"] / ref_mean - 1
        std_error = u["objectives"]["shape"]["std"] / ref_std - 1
        angle_error = u["tip"]["angle_deg"]["std"] - ref["tip"]["angle_deg"]["std"]
        accuracy.append({"k": k, "rank": rank, "method": name, "mean_error": mean_error,
                         "std_error": std_error, "angle_std_error": angle_error,
                         "seconds": seconds,
                         "reference_branch_change": ref["branch_change_probability"]})
        print(f"| {k} ({rank}) | {name} | {100 * mean_error:+.2f} % | {100 * std_error:+.2f} % | "
              f"{angle_error:+.3f} | {seconds:.3f} |")
json.dump(accuracy, open(f"{OUT}/accuracy.json", "w"), indent=1)
print("\n| method | mean abs. error of f_shape's mean | of its std | median time per design (s) |")
print("|---|---:|---:|---:|")
for name in ("first order", "64 draws", "256 draws", "1,024 draws"):
    rs = [a for a in accuracy if a["method"] == name]
    times = sorted(a["seconds"] for a in rs)
    print(f"| {name} | {100 * sum(abs(a['mean_error']) for a in rs) / len(rs):.2f} % | "
          f"{100 * sum(abs(a['std_error']) for a in rs) / len(rs):.2f} % | {times[len(times) // 2]:.3f} |")
print(f"\n(times are `beamopt simulate` wall clock per design, process start included; "
      f"{os.cpu_count()} cores)")
PY
