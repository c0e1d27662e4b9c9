"""Does the FCC iteration's stopping test converge the far field? (issue 13, item 5)

Runs rte_solve twice per MCX scene, from the diffusion solve's guess and from the analytic guess
of eqs. 8-9, each to the default stopping test (relative L1 residual 1e-5), and prints, per decade
of fluence below the peak (voxels >= 3 from the light), the mean and the largest relative
difference between the two converged answers: what the stopping test leaves unconverged there.
Not a test. Usage (writes its table to stdout and, with --json, the numbers):
  /usr/bin/python3 Examples/analysis/stopping_test.py --solver build/Kernels/bench/rte_solve [--json F]
      [--solver-args="--stopping decades"]   (more rte_solve arguments, for both runs)
"""
import argparse
import json
import os
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "Testing", "Python"))
sys.path.insert(0, os.path.join(HERE, "..", "..", "Testing", "Reference"))
import check_mcx_scenes as c  # noqa: E402
import mcx_scenes  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--solver", required=True)
ap.add_argument("--scenes", nargs="*", default=sorted(mcx_scenes.SCENES))
ap.add_argument("--json")
ap.add_argument("--solver-args", default="", help="more rte_solve arguments, for both runs")
a = ap.parse_args()
work = tempfile.mkdtemp(prefix="rte_stop_")
n = mcx_scenes.N
out = {}
print("| scene | iterations (diffusion guess / analytic guess) | " +
      " | ".join("decade %d: mean / max" % d for d in range(1, 7)) + " |")
print("|---|---|" + "---|" * 6)
for name in a.scenes:
    phis, its = [], []
    for extra in (a.solver_args.split(), a.solver_args.split() + ["--guess", "analytic"]):
        r = c.run_scene(name, a.solver, "CPU", work, extra)
        its.append(r["iterations"])
        phis.append(np.fromfile(os.path.join(work, name + ".out.f32"), "<f4").astype(float)[: n ** 3]
                    .reshape(n, n, n))
    st, alb, g, light, _ = mcx_scenes.scene(name)
    z, y, x = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    rr = np.sqrt((x - light[0]) ** 2 + (y - light[1]) ** 2 + (z - light[2]) ** 2)
    p, q = phis
    m = (rr >= 3) & (st > 0) & (p > 0)
    peak = p[m].max()
    decades = []
    for d in range(1, 7):
        md = m & (p <= peak * 10.0 ** (1 - d)) & (p > peak * 10.0 ** (-d))
        if md.sum() == 0:
            decades.append(None)
            continue
        rel = np.abs(q[md] - p[md]) / p[md]
        decades.append((float(rel.mean()), float(rel.max()), int(md.sum())))
    out[name] = {"iterations": its, "decades": decades}
    cells = ["-" if v is None else "%.1e / %.1e" % (v[0], v[1]) for v in decades]
    print("| %s | %d / %d | %s |" % (name, its[0], its[1], " | ".join(cells)), flush=True)
if a.json:
    with open(a.json, "w") as f:
        json.dump({"solver_args": a.solver_args or "default (tolerance 1e-5)", "scenes": out}, f, indent=1)
