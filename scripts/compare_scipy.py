#!/usr/bin/env python3
"""SciPy's `solve_bvp` against beamopt on the paper's case study, side by side.

The case study is `examples/m-shape-design.json` (eight segments; tip force preload, then the
magnetic field in 15 steps, then the electric field in 15 steps). The script

1. asks beamopt for the reference tip with `"solver": {"preset": "accurate"}` (tip error about
   1e-12 L) and for the balanced preset's tip;
2. solves the same equilibrium with `scipy.integrate.solve_bvp`, formulated from docs/model.md
   independently of beamopt's code (below), along the same actuation path (continuation: every
   increment starts from the previous solution) and, for comparison, with fewer or no increments;
3. times SciPy (median of `--runs` runs of the whole path, `time.perf_counter`) and then beamopt
   (`beamopt bench solver --json`, the "case study (full)" row, balanced preset, one thread, the
   full path), one after the other, and prints a markdown table.

Set-up (SciPy in its own virtual environment) and run, from the repository root (about 10 s):

    python3 -m venv /tmp/scipy-venv && /tmp/scipy-venv/bin/pip install numpy scipy
    cargo build --release
    /tmp/scipy-venv/bin/python scripts/compare_scipy.py --beamopt target/release/beamopt

`python3 scripts/compare_scipy.py ...` also works: when numpy/scipy are missing it re-runs itself
with /tmp/scipy-venv/bin/python if that exists (another venv: `--venv DIR` or $SCIPY_VENV).
`--beamopt` defaults to target/release/beamopt; `--tols`, `--nodes`, `--runs` and `--check-tol`
change the SciPy settings (defaults: tol 1e-3 and 1e-4, 9 initial nodes per segment, 7 runs,
cross-check at tol 1e-7).

The BVP (docs/model.md, "Equilibrium"). On each segment, of constant section,

    θ' = K_e + m / EI,      m' = −t(θ) × V(s),      x' = cos θ,      z' = sin θ,

with t = (cos θ, sin θ), a × b = a_x b_z − a_z b_x, and V(s) = F (dead tip force) + Q (the
segment's magnetic field vector: q_m = t × Q = Σ w t_j B_r,j H sin(φ_H − θ − φ_M,j)) + g ∫_s^L ρA
(the weight outboard of s, if gravity is present). Boundary conditions: θ(0) = clamp angle,
x(0) = z(0) = 0, m(L) = M_tip. The bending moment m = EI (θ' − K_e) is a state, so it is continuous
across segment boundaries by construction, and θ' jumps there as EI and K_e change. The segments
are stacked: segment i has its own four states on τ ∈ [0, 1] (s = s_i + l_i τ), and 4 (N − 1)
continuity conditions tie each segment's end to the next one's start — 4N states, solved on one
common τ-mesh by `solve_bvp` with analytic Jacobians. Variables are scaled: s by L, m by EI_0 / L
(EI_0 of the first segment), x and z by L.

Section constants (EI, K_e, Q) are computed here from the document with docs/model.md's formulas.
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_VENV = Path("/tmp/scipy-venv")
CASE = ROOT / "examples" / "m-shape-design.json"
TIP_BOUND = 1e-6  # required tip accuracy, relative to L

try:
    import numpy as np
    from scipy.integrate import solve_bvp
except ImportError:  # re-run inside the venv
    venv = Path(os.environ.get("SCIPY_VENV", DEFAULT_VENV))
    if "--venv" in sys.argv[:-1]:
        venv = Path(sys.argv[sys.argv.index("--venv") + 1])
    venv_python = venv / "bin" / "python"
    if venv_python.exists() and Path(sys.prefix).resolve() != venv.resolve():
        os.execv(str(venv_python), [str(venv_python), str(Path(__file__).resolve()), *sys.argv[1:]])
    sys.exit(
        "numpy and scipy are needed: python3 -m venv /tmp/scipy-venv && "
        "/tmp/scipy-venv/bin/pip install numpy scipy"
    )


# ---------------------------------------------------------------------------------------------
# The model, from the document (docs/model.md, "Section properties", "Electrostriction")


def strain(law, field):
    """Electrostriction strain ε(E) (docs/model.md, "Electrostriction")."""
    if law is None:
        return 0.0
    e = abs(field)
    kind = law["law"]
    if kind == "quadratic":
        return law["coefficient"] * e * e
    if kind == "saturating":
        return law["strain_sat"] * math.tanh(e / law["field_sat"]) ** 2
    if kind == "table":
        from scipy.interpolate import PchipInterpolator

        pts = law["points"]
        return float(PchipInterpolator([p[0] for p in pts], [p[1] for p in pts])(e))
    raise ValueError(f"unknown electrostriction law {kind!r}")


class Model:
    """Section constants of every (non-empty) segment and the loads of the scene."""

    def __init__(self, doc):
        beam, scene = doc["beam"], doc["scene"]
        width = beam["width"]
        materials = beam["materials"]
        self.clamp = math.radians(beam.get("clamp_angle_deg", 0.0))
        self.lengths, self.ei, self.k_terms, self.moment, self.rho_a = [], [], [], [], []
        for seg in beam["segments"]:
            if seg["length"] == 0:
                continue
            layers = seg["layers"]
            bottom, centres = 0.0, []
            for layer in layers:
                centres.append(bottom + 0.5 * layer["thickness"])
                bottom += layer["thickness"]
            y = [materials[l["material"]]["youngs_modulus"] for l in layers]
            t = [l["thickness"] for l in layers]
            zc = sum(yj * tj * zj for yj, tj, zj in zip(y, t, centres)) / sum(
                yj * tj for yj, tj in zip(y, t))
            ei = width * sum(yj * (tj**3 / 12 + tj * (zj - zc) ** 2)
                             for yj, tj, zj in zip(y, t, centres))
            # K_e(E) = Σ coefficient_j ε_j(E), coefficient_j = −(w/EI) Y_j t_j (z̄_j − z_c)
            k_terms = [(-width / ei * yj * tj * (zj - zc), materials[l["material"]]["electrostriction"])
                       for l, yj, tj, zj in zip(layers, y, t, centres)
                       if materials[l["material"]].get("electrostriction")]
            # body-frame magnetic moment per length and per unit H: Σ w t B_r (cos φ_M, sin φ_M)
            mx = mz = 0.0
            for l in layers:
                mag = l.get("magnetization")
                if mag:
                    a = width * l["thickness"] * mag["remanence"]
                    mx += a * math.cos(math.radians(mag["angle_deg"]))
                    mz += a * math.sin(math.radians(mag["angle_deg"]))
            dens = [materials[l["material"]].get("density") for l in layers]
            rho_a = width * sum(d * tj for d, tj in zip(dens, t)) if None not in dens else None
            self.lengths.append(seg["length"])
            self.ei.append(ei)
            self.k_terms.append(k_terms)
            self.moment.append((mx, mz))
            self.rho_a.append(rho_a)
        self.n = len(self.lengths)
        self.length = sum(self.lengths)
        mag = scene.get("magnetic_field", {"strength": 0.0, "angle_deg": 0.0})
        self.h, self.phi_h = mag["strength"], math.radians(mag.get("angle_deg", 0.0))
        self.e_field = scene.get("electric_field", 0.0)
        self.force = scene.get("tip_force", [0.0, 0.0])
        self.tip_moment = scene.get("tip_moment", 0.0)
        self.gravity = scene.get("gravity", [0.0, 0.0])
        if self.gravity != [0.0, 0.0] and None in self.rho_a:
            raise ValueError("gravity needs the density of every layer")
        self.sequence = scene.get("sequence") or [
            {"ramp": ["tip_force", "tip_moment", "gravity"], "steps": 1},
            {"ramp": ["magnetic_field"], "steps": 15},
            {"ramp": ["electric_field"], "steps": 15},
        ]

    def coefficients(self, levels):
        """Scaled coefficients of the stacked BVP at input `levels` (name -> 0..1)."""
        L, ei0 = self.length, self.ei[0]
        lam = np.array(self.lengths) / L
        inv_ei = ei0 / np.array(self.ei)  # m/EI in scaled units
        k = np.array([sum(c * strain(law, levels["electric_field"] * self.e_field)
                          for c, law in terms) for terms in self.k_terms]) * L
        h = levels["magnetic_field"] * self.h
        ch, sh = math.cos(self.phi_h), math.sin(self.phi_h)
        # Q = H e^{iφ_H} conj(μ): q_m = t × Q = Σ w t B_r H sin(φ_H − θ − φ_M)
        q = np.array([[h * (ch * mx + sh * mz), h * (sh * mx - ch * mz)] for mx, mz in self.moment])
        v0 = q + levels["tip_force"] * np.array(self.force)[None, :]
        # weight outboard of s: g (beyond_i + ρA_i l_i (1 − τ)) on segment i
        grav = levels["gravity"] * np.array(self.gravity)
        beyond = np.zeros(self.n)
        slope = np.zeros(self.n)
        if grav.any():
            total = 0.0
            for i in reversed(range(self.n)):
                beyond[i] = total
                slope[i] = self.rho_a[i] * self.lengths[i]
                total += slope[i]
        scale = L * L / ei0  # m' in units of EI_0 / L per unit σ = s / L
        return dict(lam=lam[:, None], inv_ei=inv_ei[:, None], k=k[:, None],
                    vx0=(v0[:, 0] + grav[0] * beyond)[:, None] * scale,
                    vz0=(v0[:, 1] + grav[1] * beyond)[:, None] * scale,
                    vx1=(grav[0] * slope)[:, None] * scale, vz1=(grav[1] * slope)[:, None] * scale,
                    tip_moment=levels["tip_moment"] * self.tip_moment * L / ei0)


def make_bvp(model, c):
    """fun, bc and their Jacobians for solve_bvp; states y[4i:4i+4] = (θ, m, x, z) of segment i."""
    n = model.n
    lam, inv_ei, k = c["lam"], c["inv_ei"], c["k"]

    def loads(tau):
        return c["vx0"] + c["vx1"] * (1 - tau), c["vz0"] + c["vz1"] * (1 - tau)

    def fun(tau, y):
        th, m = y[0::4], y[1::4]
        ct, st = np.cos(th), np.sin(th)
        vx, vz = loads(tau)
        f = np.empty_like(y)
        f[0::4] = lam * (k + inv_ei * m)
        f[1::4] = -lam * (ct * vz - st * vx)
        f[2::4] = lam * ct
        f[3::4] = lam * st
        return f

    rows = 4 * np.arange(n)
    d_theta = (lam * inv_ei)  # ∂θ'/∂m, constant

    def fun_jac(tau, y):
        th = y[0::4]
        ct, st = np.cos(th), np.sin(th)
        vx, vz = loads(tau)
        jac = np.zeros((4 * n, 4 * n, y.shape[1]))
        jac[rows, rows + 1] = d_theta
        jac[rows + 1, rows] = lam * (st * vz + ct * vx)
        jac[rows + 2, rows] = -lam * st
        jac[rows + 3, rows] = lam * ct
        return jac

    def bc(ya, yb):
        res = np.empty(4 * n)
        res[0] = ya[0] - model.clamp
        res[1] = ya[2]
        res[2] = ya[3]
        res[3] = yb[4 * n - 3] - c["tip_moment"]
        res[4:] = ya[4:] - yb[:-4]
        return res

    bca = np.zeros((4 * n, 4 * n))
    bcb = np.zeros((4 * n, 4 * n))
    bca[0, 0] = bca[1, 2] = bca[2, 3] = 1.0
    bcb[3, 4 * n - 3] = 1.0
    bca[4:, 4:] = np.eye(4 * (n - 1))
    bcb[4:, :-4] = -np.eye(4 * (n - 1))

    def bc_jac(ya, yb):
        return bca, bcb

    return fun, bc, fun_jac, bc_jac


def straight(model, tau):
    """The unloaded straight beam as an initial guess."""
    y = np.zeros((4 * model.n, tau.size))
    start = 0.0
    for i, l in enumerate(model.lengths):
        sigma = (start + l * tau) / model.length
        y[4 * i] = model.clamp
        y[4 * i + 2] = sigma * math.cos(model.clamp)
        y[4 * i + 3] = sigma * math.sin(model.clamp)
        start += l
    return y


def path_levels(model, steps_per_stage):
    """Input levels after every increment of the sequence; `steps_per_stage` overrides each stage's
    number of steps (None: the document's; "direct": one solve at the final loads)."""
    names = ("tip_force", "tip_moment", "gravity", "magnetic_field", "electric_field")
    if steps_per_stage == "direct":  # every load at once, from the straight beam
        return [{name: 1.0 for name in names}]
    levels = {name: 0.0 for name in names}
    out = []
    for stage, default in zip(model.sequence, steps_per_stage or [None] * len(model.sequence)):
        steps = default if default is not None else stage["steps"]
        start = {name: levels[name] for name in stage["ramp"]}
        for j in range(1, steps + 1):
            for name in stage["ramp"]:
                levels[name] = start[name] + (1.0 - start[name]) * j / steps
            out.append(dict(levels))
    return out


def solve_scipy(model, tol, nodes, steps_per_stage=None, max_nodes=100000):
    """Solves along the path; returns (tip x, tip z in m, tip angle in rad, stats)."""
    tau = np.linspace(0.0, 1.0, nodes)
    y = straight(model, tau)
    solves = nfails = 0
    sol = None
    for levels in path_levels(model, steps_per_stage):
        c = model.coefficients(levels)
        fun, bc, fun_jac, bc_jac = make_bvp(model, c)
        sol = solve_bvp(fun, bc, tau, y, fun_jac=fun_jac, bc_jac=bc_jac, tol=tol,
                        max_nodes=max_nodes)
        solves += 1
        if sol.status != 0:
            nfails += 1
        tau, y = sol.x, sol.y
    n = model.n
    tip = y[4 * n - 4:, -1]
    return (tip[2] * model.length, tip[3] * model.length, tip[0],
            dict(solves=solves, failures=nfails, nodes=int(tau.size), status=int(sol.status)))


# ---------------------------------------------------------------------------------------------
# beamopt


def beamopt_simulate(binary, doc, preset):
    d = json.loads(json.dumps(doc))
    d["solver"] = {"preset": preset}
    out = subprocess.run([binary, "simulate", "--compact", "-"], input=json.dumps(d),
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def beamopt_bench(binary):
    out = subprocess.run([binary, "bench", "solver", "--json"], capture_output=True, text=True,
                         check=True).stdout
    return next(r for r in json.loads(out) if r["scene"] == "case study (full)")


def describe(steps, model):
    if steps == "direct":
        return "no continuation (all loads at once)"
    counts = steps or [st["steps"] for st in model.sequence]
    return "path " + "+".join(map(str, counts)) + " increments"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--beamopt", default=str(ROOT / "target" / "release" / "beamopt"))
    parser.add_argument("--venv", default=str(DEFAULT_VENV), help="virtual environment with scipy")
    parser.add_argument("--tols", default="1e-3,1e-4", help="solve_bvp tol of the timed rows")
    parser.add_argument("--nodes", type=int, default=9,
                        help="initial uniform τ-mesh nodes (shared by every segment)")
    parser.add_argument("--runs", type=int, default=7, help="timed SciPy runs per row (>= 5)")
    parser.add_argument("--check-tol", type=float, default=1e-7,
                        help="solve_bvp tol of the physics cross-check")
    args = parser.parse_args()
    tols = [float(t) for t in args.tols.split(",")]

    doc = json.loads(CASE.read_text())
    model = Model(doc)
    L = model.length
    ref = beamopt_simulate(args.beamopt, doc, "accurate")
    rx, rz, ra = ref["tip"]["x"], ref["tip"]["z"], math.radians(ref["tip"]["angle_deg"])
    bal = beamopt_simulate(args.beamopt, doc, "balanced")
    bal_err = math.hypot(bal["tip"]["x"] - rx, bal["tip"]["z"] - rz) / L

    def error(x, z):
        return math.hypot(x - rx, z - rz) / L

    print(f"case study: {CASE.relative_to(ROOT)}, {model.n} segments, L = {L:g} m; "
          f"scipy {__import__('scipy').__version__}, numpy {np.__version__}")
    print(f"beamopt accurate tip: x = {rx:.12g} m, z = {rz:.12g} m, "
          f"angle = {ref['tip']['angle_deg']:.10g}° (stable: {ref['diagnostics']['stable']})")

    # Physics cross-check: a tight solve along the document's path.
    x, z, a, st = solve_scipy(model, args.check_tol, args.nodes)
    print(f"physics cross-check, solve_bvp tol {args.check_tol:g} along the document's path "
          f"({st['nodes']} nodes): |tip − beamopt accurate| = {error(x, z):.2e} L, "
          f"angle difference {math.degrees(a - ra):.2e}°")

    # Does SciPy need continuation?  One solve at the final loads, and each stage in one step.
    print()
    print("| continuation (solve_bvp tol %g) | solves | tip angle | tip error / L | on beamopt's branch |"
          % tols[-1])
    print("|---|---:|---:|---:|---|")
    for steps in ["direct", [1] * len(model.sequence), None]:
        x, z, a, st = solve_scipy(model, tols[-1], args.nodes, steps)
        err = error(x, z)
        print(f"| {describe(steps, model)} | {st['solves']} | {math.degrees(a):.4f}° | {err:.2e} | "
              f"{'yes' if err < 1e-4 else 'no'} |")

    # The timed settings: the document's path, and the fewest equal increments per ramped stage
    # (k, searched upwards from 1) whose final tip meets the bound.
    settings = []
    for tol in tols:
        settings.append((tol, None))
        for k in range(1, 16):
            steps = [k if {"magnetic_field", "electric_field"} & set(stage["ramp"])
                     else stage["steps"] for stage in model.sequence]
            x, z, _, _ = solve_scipy(model, tol, args.nodes, steps)
            if error(x, z) <= TIP_BOUND:
                settings.append((tol, steps))
                break

    # Timing: SciPy, then beamopt, one after the other.
    rows = []
    for tol, steps in settings:
        times = []
        for _ in range(max(args.runs, 5)):
            t0 = time.perf_counter()
            x, z, a, st = solve_scipy(model, tol, args.nodes, steps)
            times.append(time.perf_counter() - t0)
        rows.append((f"scipy solve_bvp", f"tol {tol:g}, {args.nodes} initial nodes/segment "
                     f"(final {st['nodes']}), {describe(steps, model)}, {st['solves']} solves",
                     error(x, z), statistics.median(times), len(times), st["failures"]))
    bench = beamopt_bench(args.beamopt)
    if abs(bench["tip_error_over_length"] - bal_err) > 1e-9:
        print(f"warning: the bench's case study differs from {CASE.name} "
              f"({bench['tip_error_over_length']:.2e} vs {bal_err:.2e} L)")
    bo_time = bench["median_us"] * 1e-6
    rows.append(("beamopt", f"balanced preset ({bench['method']}, {bench['newton_iterations']} Newton "
                 f"iterations, {bench['increments']} increments), bench solver", bal_err, bo_time,
                 bench["runs"], 0))

    print()
    print(f"| method | setting | tip error / L | median time | ratio to beamopt |")
    print("|---|---|---:|---:|---:|")
    for method, setting, err, t, runs, fails in rows:
        flag = "" if err <= TIP_BOUND else " (above 1e-6!)"
        fail = f", {fails} solves unconverged" if fails else ""
        ms = f"{t * 1e3:.1f} ms" if t >= 1e-3 else f"{t * 1e6:.0f} µs"
        print(f"| {method} | {setting}{fail} | {err:.1e}{flag} | {ms} ({runs} runs) | "
              f"{t / bo_time:.0f}× |")
    print()
    print("tip error against beamopt's accurate preset. The shortened paths (equal increments k per "
          "field stage, k searched upwards from 1 until the tip met 1e-6 L) are known to reach the "
          "right state only by checking against beamopt's; the document's path is the fair match.")
    print(f"beamopt's time is its `bench solver` median of the solve alone (same design); "
          f"its own bench reports "
          f"{bench['tip_error_over_length']:.1e} L against its P3/512 reference; "
          f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
