"""Shell means of the total fluence against MCX, per media-term mode (issue 13): where in
radius each mode's error sits (near the light, the far field, the boundary).

  python3 Examples/analysis/mcx_shells.py --solver build/Kernels/bench/rte_solve \
      --scene albedo090 --out docs/accuracy/shells_albedo090.txt

For every shell r <= |x - light| < r + 1 it prints MCX's mean fluence and, per mode, the ratio
of the shell means and the RMS of the per-voxel relative errors in the shell.
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "Testing", "Reference"))
sys.path.insert(0, os.path.join(HERE, "..", "..", "Testing", "Python"))
import mcx_scenes  # noqa: E402
from check_mcx_scenes import MODES  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--solver", required=True)
    ap.add_argument("--scene", default="albedo090")
    ap.add_argument("--modes", nargs="+", default=["iterated", "diffusion", "bootstrap"])
    ap.add_argument("--out")
    a = ap.parse_args()
    st, alb, g, light, desc = mcx_scenes.scene(a.scene)
    ref = np.load(os.path.join(HERE, "..", "..", "Testing", "Data", "MCX", a.scene + ".npz"))["fluence"].astype(float)
    n = st.shape[0]
    work = tempfile.mkdtemp(prefix="rte_shells_")
    med = os.path.join(work, "medium.f32")
    np.concatenate([st.ravel(), alb.ravel(), g.ravel()]).astype("<f4").tofile(med)
    phis = {}
    for m in a.modes:
        out = os.path.join(work, m + ".f32")
        cmd = [a.solver, "--dims", str(n), str(n), str(n), "--medium", med, "--light"] + \
            [repr(float(c)) for c in light] + ["--iterations", "4000", "--tolerance", "1e-5", "--out", out] + MODES[m]
        subprocess.run(cmd, check=True, capture_output=True)
        phis[m] = np.fromfile(out, "<f4").astype(float)[: n ** 3].reshape(st.shape)
    z, y, x = np.indices(st.shape).astype(float)  # the arrays are x fastest: [z, y, x]
    r = np.sqrt((x - light[0]) ** 2 + (y - light[1]) ** 2 + (z - light[2]) ** 2)
    lines = ["scene %s: %s" % (a.scene, desc),
             "shell mean of the total fluence / MCX's, and the RMS per-voxel relative error in the shell",
             "%5s %10s  " % ("r", "MCX") + "  ".join("%-16s" % m for m in a.modes)]
    for r0 in [3, 4, 5, 6, 8, 10, 12, 15, 18, 22, 26, 30]:
        mask = (r >= r0) & (r < r0 + 1) & (st > 0)
        if not mask.any():
            continue
        row = "%5d %10.3e  " % (r0, ref[mask].mean())
        for m in a.modes:
            p = phis[m]
            row += "  %6.3f / %5.1f%%  " % (p[mask].mean() / ref[mask].mean(),
                                          100 * np.sqrt(np.mean((p[mask] / ref[mask] - 1) ** 2)))
        lines.append(row)
    text = "\n".join(lines)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
