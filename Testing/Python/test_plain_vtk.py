"""Plugin.PlainVTK: the filters are VTK only (Filters/ depends on no ParaView module) and run
from plain VTK Python, on one rank and distributed.

  * plain VTK, 1 process: the pipeline runs, 40 iterations, and its images equal the plugin's
    (pvbatch, 1 rank) to 1e-6 relative L2: the same filters, reached two ways;
  * plain VTK under mpirun -np 2 (pieces through the streaming pipeline, a vtkMPIController):
    the images are composited by the filters' own "VTK gather" compositor and equal the 1-process
    images within 1e-5 (K = 1: the slabs' solution equals one rank's to 1e-5, as in
    Distributed.Slabs);
  * the plugin under mpirun -np 2 pvbatch composites through ParaView's IceT (registered by the
    plugin's Compositing module), and its images equal the gather compositor's to 1e-6.

    test_plain_vtk.py --rte-python DIR --plugin P --pvbatch PVBATCH --mpiexec MPIEXEC --work DIR
"""
import argparse
import json
import os
import subprocess
import sys

import numpy as np

ap = argparse.ArgumentParser()
ap.add_argument("--rte-python", required=True)
ap.add_argument("--plugin", required=True)
ap.add_argument("--pvbatch", required=True)
ap.add_argument("--mpiexec", required=True)
ap.add_argument("--work", required=True)
args = ap.parse_args()
here = os.path.dirname(os.path.abspath(__file__))
work = os.path.join(args.work, "plain_vtk")
from checks import FAILURES, check, finish, rel  # noqa: E402


def run(cmd, label):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=600)
    tail = "\n".join(p.stdout.strip().splitlines()[-6:])
    check(p.returncode == 0, "%s: exit status" % label, p.returncode, 0)
    if p.returncode != 0:
        print(p.stdout[-3000:])
    else:
        print("  " + tail.replace("\n", "\n  "))


def load(name):
    d = os.path.join(work, name)
    with open(os.path.join(d, "run.json")) as f:
        info = json.load(f)
    return info, [np.load(os.path.join(d, "image_%d.npy" % v)).astype(np.float64) for v in range(2)]


mpi = [args.mpiexec, "--oversubscribe", "-np", "2"]
plain = [sys.executable, os.path.join(here, "plain_vtk_run.py"), "--rte-python", args.rte_python]
run(plain + ["--out", os.path.join(work, "plain1")], "plain VTK, 1 process")
run(mpi + plain + ["--out", os.path.join(work, "plain2")], "plain VTK, mpirun -np 2")
pv = [args.pvbatch, os.path.join(here, "dist_run.py"), "--plugin", args.plugin]
run(pv + ["--out", os.path.join(work, "plugin1")], "plugin, pvbatch 1 rank")
run(mpi + pv + ["--out", os.path.join(work, "plugin2")], "plugin, mpirun -np 2 pvbatch")

if not FAILURES:
    i1, p1 = load("plain1")
    i2, p2 = load("plain2")
    j1, q1 = load("plugin1")
    j2, q2 = load("plugin2")
    check(i1["IterationsRun"] == 40 and i2["IterationsRun"] == 40, "plain VTK: iterations run",
          (i1["IterationsRun"], i2["IterationsRun"]), 40)
    check(i2["NumberOfRanks"] == 2, "plain VTK under mpirun: ranks", i2["NumberOfRanks"], 2)
    check(i2["ImageCompositor"] == "VTK gather", "plain VTK, 2 ranks: compositor", i2["ImageCompositor"],
          "VTK gather")
    check(j2.get("ImageCompositor") == "IceT", "plugin, 2 ranks: compositor", j2.get("ImageCompositor"), "IceT")
    for v in range(2):
        check(float(np.abs(p1[v]).max()) > 0, "view %d: a non-empty image" % v, float(np.abs(p1[v]).max()), "> 0")
        e = rel(p1[v], q1[v])
        check(e <= 1e-6, "view %d: plain VTK vs plugin, 1 rank (relative L2)" % v, "%.2e" % e, "1e-6")
        e = rel(p2[v], p1[v])
        check(e <= 1e-5, "view %d: plain VTK 2 ranks (gather) vs 1 (relative L2)" % v, "%.2e" % e, "1e-5")
        e = rel(q2[v], p2[v])
        check(e <= 1e-6, "view %d: IceT vs gather compositor, 2 ranks (relative L2)" % v, "%.2e" % e, "1e-6")

finish()
