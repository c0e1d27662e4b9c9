"""Accelerated and plain FCC iteration converge to the same solution on the MCX scenes of the
accuracy suite (issue 14's check: relative L2 <= 1e-5).

For every scene of Testing/Reference/mcx_scenes.py the core's command-line solver (rte_solve)
runs twice from the same initial approximation: plain (--acceleration off) far past its
stopping test (relative residual 1e-9, the plain iteration's own distance from its fixed point
is then about 1e-9 x rho / (1 - rho), below 1e-6 at rho = 0.999), and with the diffusion
synthetic acceleration (--acceleration synthetic) to 1e-7, the floor of the accelerated residual
(rte/Acceleration.h). The total fluence of the two must agree to TOLERANCE in relative L2 over
the whole grid. Scenes where the acceleration does not apply (thin, forward scattering) run the
plain iteration both times (to the two tolerances); the script says so, and they must agree
to TOLERANCE as well.
Prints, per scene, the iteration counts, whether the acceleration ran, the difference and the
tolerance; exits 1 if any scene fails.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "Reference"))
import mcx_scenes  # noqa: E402

TOLERANCE = 1e-5


def run(solver, med, n, light, extra, work, tag):
    out = os.path.join(work, tag + ".f32")
    js = os.path.join(work, tag + ".json")
    cmd = [solver, "--dims", str(n), str(n), str(n), "--medium", med, "--light"] + \
        [repr(float(c)) for c in light] + ["--backend", "CPU", "--out", out, "--json", js] + extra
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError("%s failed (%d): %s %s" % (" ".join(cmd), p.returncode, p.stdout, p.stderr))
    with open(js) as f:
        info = json.load(f)
    return np.fromfile(out, dtype="<f4")[: n ** 3].astype(float), info


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--solver", required=True)
    ap.add_argument("--scenes", default=",".join(mcx_scenes.SCENES))
    a = ap.parse_args()
    failures = 0
    with tempfile.TemporaryDirectory() as work:
        for name in a.scenes.split(","):
            st, alb, g, light, desc = mcx_scenes.scene(name)
            n = st.shape[0]
            med = os.path.join(work, name + ".medium.f32")
            np.concatenate([st.ravel(), alb.ravel(), g.ravel()]).astype("<f4").tofile(med)
            plain, pi = run(a.solver, med, n, light, ["--acceleration", "off", "--tolerance", "1e-9",
                                                       "--iterations", "30000"], work, name + ".plain")
            fast, fi = run(a.solver, med, n, light, ["--acceleration", "synthetic", "--tolerance", "1e-7",
                                                      "--iterations", "30000"], work, name + ".fast")
            diff = float(np.linalg.norm(fast - plain) / np.linalg.norm(plain))
            on = fi["acceleration"] != "Off"
            ok = diff <= TOLERANCE and pi["stop"] == "Converged" and fi["stop"] == "Converged"
            failures += 0 if ok else 1
            print("%-16s plain %5d iterations (%s), accelerated %4d (%s, %s, %d corrections): "
                  "relative L2 difference %.2e (tolerance %.0e) %s%s"
                  % (name, pi["iterations"], pi["stop"], fi["iterations"], fi["stop"], fi["acceleration"],
                     fi["acceleration_solves"], diff, TOLERANCE, "ok" if ok else "FAIL",
                     "" if on else " (no point qualifies for the correction: plain both times, to 1e-9"
                     " and to 1e-7; %s)" % fi.get("acceleration_note", "")))
            sys.stdout.flush()
    print("%d scene(s) failed" % failures if failures else "all scenes agree")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
