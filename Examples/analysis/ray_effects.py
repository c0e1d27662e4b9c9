"""Where the converged FCC iteration's error sits around the light, by direction (issue 13).

For each MCX scene asked for, it runs the core's solver (rte_solve, as check_mcx_scenes.py does)
per media-term mode and prints the total fluence over MCX's at distances r from the light along
an axis (1, 0, 0), a lattice direction (1, 1, 0) (one of the 12 FCC directions), the diagonal
(1, 1, 1) and (2, 1, 0) (between the lattice directions), and the spread over each shell: the
ratio of the largest to the smallest voxel ratio among the voxels of the shell r <= d < r + 1.
A ray effect shows as the (1, 1, 0) column far above the others, growing with r; a spatial
(thick-step) error as all columns drifting together.

  python3 Examples/analysis/ray_effects.py --solver build/Kernels/bench/rte_solve \
      --scenes albedo050 albedo090 tissue_g09 thin_albedo090 --modes no_near_light iterated diffusion \
      --json docs/accuracy/ray_effects.json
  python3 Examples/analysis/ray_effects.py --markdown docs/accuracy/ray_effects.json   # the table of docs/Accuracy.md
"""
import argparse
import json
import os
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "Testing", "Reference"))
sys.path.insert(0, os.path.join(HERE, "..", "..", "Testing", "Python"))
import mcx_scenes  # noqa: E402
from check_mcx_scenes import MODES, run_scene  # noqa: E402

DIRECTIONS = {"axis (1,0,0)": (1, 0, 0), "lattice (1,1,0)": (1, 1, 0), "diagonal (1,1,1)": (1, 1, 1),
              "between (2,1,0)": (2, 1, 0)}
RADII = (3, 4, 5, 6, 8, 10, 12, 15)


def profile(phi, ref, light):
    n = ref.shape[0]
    L = np.array(light, float)
    z, y, x = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    d = np.sqrt((x - L[0]) ** 2 + (y - L[1]) ** 2 + (z - L[2]) ** 2)
    rows = []
    for r in RADII:
        row = {"r": r}
        for label, v in DIRECTIONS.items():
            u = np.array(v, float) / np.linalg.norm(v)
            i, j, k = np.rint(L + r * u).astype(int)
            row[label] = float(phi[k, j, i] / ref[k, j, i]) if 0 <= min(i, j, k) and max(i, j, k) < n else None
        shell = (d >= r) & (d < r + 1) & (ref > 0)
        q = phi[shell] / ref[shell]
        row["shell mean"] = float(phi[shell].mean() / ref[shell].mean())
        row["shell max/min"] = float(q.max() / q.min())
        rows.append(row)
    return rows


def markdown(path, scenes=("albedo050", "tissue_g09", "thin_albedo090"), radii=(3, 5, 8, 12)):
    """Per scene and r: the axis, lattice and between columns of each mode (ratios to MCX)."""
    with open(path) as f:
        data = json.load(f)["scenes"]
    cols = [("no_near_light", "axis (1,0,0)", "no near-light, axis"),
            ("no_near_light", "lattice (1,1,0)", "no near-light, lattice dir."),
            ("no_near_light", "between (2,1,0)", "no near-light, between"),
            ("iterated", "lattice (1,1,0)", "NearLightCells 0, lattice dir."),
            ("iterated", "between (2,1,0)", "NearLightCells 0, between"),
            ("diffusion", "lattice (1,1,0)", "diffusion alone, lattice dir.")]
    print("| scene | r | " + " | ".join(c[2] for c in cols) + " |")
    print("|---|---|" + "---|" * len(cols))
    for name in scenes:
        for r in radii:
            cells = []
            for mode, key, _ in cols:
                row = [x for x in data[name][mode]["profile"] if x["r"] == r][0]
                cells.append("-" if row[key] is None else "%.2f" % row[key])
            print("| %s | %d | %s |" % (name, r, " | ".join(cells)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--markdown", help="print the table of docs/Accuracy.md from this JSON and stop")
    ap.add_argument("--solver")
    ap.add_argument("--backend", default="CPU")
    ap.add_argument("--scenes", nargs="+", default=["albedo050", "albedo090"])
    ap.add_argument("--modes", nargs="+", default=["iterated", "diffusion"])
    ap.add_argument("--json")
    args = ap.parse_args()
    if args.markdown:
        markdown(args.markdown)
        return
    if not args.solver:
        ap.error("--solver is needed (or --markdown)")
    out = {"solver": "rte_solve", "backend": args.backend, "scenes": {}}
    for name in args.scenes:
        st, alb, g, light, desc = mcx_scenes.scene(name)
        ref = np.load(os.path.join(HERE, "..", "..", "Testing", "Data", "MCX", name + ".npz"))["fluence"].astype(float)
        out["scenes"][name] = {"description": desc}
        for mode in args.modes:
            with tempfile.TemporaryDirectory() as work:
                m = run_scene(name, args.solver, args.backend, work, MODES[mode])
                n = st.shape[0]
                phi = np.fromfile(os.path.join(work, name + ".out.f32"), dtype="<f4")[: n ** 3]
                phi = phi.reshape(st.shape).astype(float)
            rows = profile(phi, ref, light)
            out["scenes"][name][mode] = {"l2": m["l2"], "mean_rel": m["mean_rel"], "profile": rows}
            print("%s, %s (L2 %.1f%%): total fluence / MCX along each direction, and over the shell"
                  % (name, mode, 100 * m["l2"]))
            cols = list(DIRECTIONS) + ["shell mean", "shell max/min"]
            print("   r  " + "".join("%18s" % c for c in cols))
            for row in rows:
                print("  %2d  " % row["r"] + "".join(
                    "%18s" % ("-" if row[c] is None else "%.3f" % row[c]) for c in cols))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
