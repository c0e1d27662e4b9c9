"""Does the error against Monte Carlo fall as the grid is refined? (issue 13, item 3)

Runs rte_solve on MCX scenes at the grid spacing h of the reference (1 mm) and refined 2 and 4
times per axis (rte_solve --refine F: the same box, F^3 points per MCX voxel, whose mean is
compared), each to convergence with the filters' defaults, and prints per scene and spacing the
L2 error of the total fluence, the mean per-voxel relative error over 6 decades and the absorbed
power against MCX (the metrics of Testing/Python/check_mcx_scenes.py), with the observed order
p = log2(e(h) / e(h/2)) between successive spacings. Not a test. Usage:
  /usr/bin/python3 Examples/analysis/mcx_refinement.py --solver build/Kernels/bench/rte_solve
      [--scenes albedo090 tissue_g09] [--refine 1 2 4] [--mode iterated] [--json F] [--markdown F]
"""
import argparse
import json
import math
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "Testing", "Python"))
import check_mcx_scenes as c  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--solver", required=True)
ap.add_argument("--backend", default="CPU")
ap.add_argument("--scenes", nargs="*", default=["albedo090", "tissue_g09"])
ap.add_argument("--refine", nargs="*", type=int, default=[1, 2, 4])
ap.add_argument("--mode", default="iterated", choices=sorted(c.MODES))
ap.add_argument("--json")
ap.add_argument("--markdown")
a = ap.parse_args()

work = tempfile.mkdtemp(prefix="rte_refine_")
results = {}
print("mode %s, backend %s; h = 1 mm (the MCX voxel), refined per axis" % (a.mode, a.backend))
print("%-12s %7s %8s %9s %9s %6s %8s" % ("scene", "h", "l2", "mean_rel", "absorbed", "its", "s"))
for name in a.scenes:
    rows = []
    for f in a.refine:
        extra = c.MODES[a.mode] + (["--refine", str(f)] if f > 1 else [])
        r = c.run_scene(name, a.solver, a.backend, work, extra)
        row = {"refine": f, "h_mm": 1.0 / f, "l2": r["l2"], "mean_rel": r["mean_rel"],
               "absorbed_rel": r["absorbed_rel"], "iterations": r["iterations"],
               "seconds": r["seconds"], "stop": r["stop"]}
        rows.append(row)
        print("%-12s %7s %7.2f%% %8.2f%% %+8.2f%% %6d %8.1f" % (
            name, "h/%d" % f if f > 1 else "h", 100 * r["l2"], 100 * r["mean_rel"],
            100 * r["absorbed_rel"], r["iterations"], r["seconds"]), flush=True)
    for prev, cur in zip(rows, rows[1:]):
        for k in ("l2", "mean_rel"):
            ratio = cur["refine"] / prev["refine"]
            cur["order_" + k] = (math.log(prev[k] / cur[k]) / math.log(ratio)
                                 if prev[k] > 0 and cur[k] > 0 else None)
    results[name] = rows
out = {"backend": a.backend, "mode": a.mode, "solver_args": c.MODES[a.mode], "scenes": results}
if a.json:
    with open(a.json, "w") as fh:
        json.dump(out, fh, indent=1)
lines = ["| scene | spacing | L2 | mean rel. (6 decades) | absorbed | order (L2 / mean rel.) | iterations | time |",
         "|---|---|---|---|---|---|---|---|"]
for name, rows in results.items():
    for r in rows:
        order = ("%.2f / %.2f" % (r["order_l2"], r["order_mean_rel"])
                 if r.get("order_l2") is not None and r.get("order_mean_rel") is not None else "-")
        lines.append("| %s | %s | %.2f%% | %.2f%% | %+.2f%% | %s | %d | %.1f s |" % (
            name, "h/%d" % r["refine"] if r["refine"] > 1 else "h = 1 mm", 100 * r["l2"],
            100 * r["mean_rel"], 100 * r["absorbed_rel"], order, r["iterations"], r["seconds"]))
table = "\n".join(lines)
print(table)
if a.markdown:
    with open(a.markdown, "w") as fh:
        fh.write(table + "\n")
