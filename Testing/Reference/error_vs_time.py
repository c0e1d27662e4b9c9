"""Error against time on the MCX reference scenes (issue 13's benchmark, not a test): MCX
(pmcx, CUDA) at 1e5, 1e6 and 1e7 photons against this project's solver (rte_solve) in its
media-term modes, on the same machine in the same run, each against the committed 1e8-photon
references (Testing/Data/MCX/), with the metrics of Testing/Python/check_mcx_scenes.py.

  PYTHONPATH=.site python3 Testing/Reference/error_vs_time.py --solver build/Kernels/bench/rte_solve \
      --backend CUDA --json error_vs_time.json

MCX's error at N photons is measured against a reference of 1e8 photons, whose own noise is
sqrt(N / 1e8) of MCX's at N (32 % of it at 1e7): at 1e7 the figure is an upper bound. MCX's time
is its pmcx.run wall time (the GPU kernel, and the Python call's copies); ours is rte_solve's
pipeline time (ray march, collided source, the diffusion solve and/or the iteration; the
backend is created before the clock starts).
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "Python"))
import mcx_scenes  # noqa: E402
import check_mcx_scenes as cms  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--solver", required=True)
    ap.add_argument("--backend", default="CUDA")
    ap.add_argument("--scenes", nargs="*", default=sorted(mcx_scenes.SCENES))
    ap.add_argument("--photons", nargs="*", type=float, default=[1e5, 1e6, 1e7])
    ap.add_argument("--modes", nargs="*", default=["diffusion", "iterated"])
    ap.add_argument("--json", required=True)
    a = ap.parse_args()
    import pmcx
    work = tempfile.mkdtemp(prefix="rte_evt_")
    out = {"machine": platform.node(), "backend": a.backend, "scenes": {}}
    try:
        out["gpu"] = subprocess.run(["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"],
                                    capture_output=True, text=True).stdout.strip()
    except OSError:
        out["gpu"] = "unknown"
    # warm the GPU and pmcx once (the first call pays for the context)
    mcx_scenes.run_mcx(pmcx, a.scenes[0], 1e4, seed=3)
    for name in a.scenes:
        st, alb, g, light, desc = mcx_scenes.scene(name)
        ref = np.load(os.path.join(HERE, "..", "Data", "MCX", name + ".npz"))
        fref = ref["fluence"].astype(float)
        rs = ref["rel_sem"].astype(float)
        rows = []
        for n in a.photons:
            flu, absorbed, sec = mcx_scenes.run_mcx(pmcx, name, n, seed=77)
            m = cms.metrics(flu, fref, rs, st, alb, light, absorbed, float(ref["absorbed"]))
            rows.append(dict(method="MCX %.0e photons" % n, seconds=sec, **m))
            print("%-16s %-22s %7.3f s  L2 %6.2f%%  mean %6.2f%%  absorbed %+6.2f%%" % (
                name, rows[-1]["method"], sec, 100 * m["l2"], 100 * m["mean_rel"], 100 * m["absorbed_rel"]),
                flush=True)
        for mode in a.modes:
            r = cms.run_scene(name, a.solver, a.backend, work, cms.MODES[mode])
            keep = {k: r[k] for k in ("l2", "mean_rel", "absorbed_rel", "seconds", "iterations")}
            rows.append(dict(method="RTE %s (%s)" % (mode, a.backend), **keep))
            print("%-16s %-22s %7.3f s  L2 %6.2f%%  mean %6.2f%%  absorbed %+6.2f%%" % (
                name, rows[-1]["method"], r["seconds"], 100 * r["l2"], 100 * r["mean_rel"],
                100 * r["absorbed_rel"]), flush=True)
        out["scenes"][name] = rows
    with open(a.json, "w") as f:
        json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
