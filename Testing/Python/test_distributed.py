"""Distributed runs (mpirun -np 1, 2, 4 pvbatch; oversubscribed on a 2-core machine) against the
one-rank result:

  * K = 1 (exchange every iteration): the N-rank fields equal the 1-rank fields within 1e-5
    relative (L2) after the same iterations, and the IceT-composited images equal the 1-rank
    images within 1e-5 from two view directions (one looking down through the slabs, one up);
  * thin slabs (16 layers on 4 ranks: 4 each; 6 layers on 4 ranks: 1-2 each) and more ranks
    than layers (3 layers on 4 ranks: one rank owns nothing) give the same answer and finish;
  * K > 1 converges to the same solution: run to a residual of 1e-7 and compare (1e-4);
  * with TransportCorrection On (decided alike on every rank), 2 ranks equal 1 rank (1e-5).

Run with /usr/bin/python3 (numpy and ParaView's VTK), not under MPI itself:
    python3 test_distributed.py --plugin P --pvbatch pvbatch --mpiexec mpiexec --work DIR
"""
import argparse
import glob
import json
import os
import subprocess
import time

import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLImageDataReader

ap = argparse.ArgumentParser()
ap.add_argument("--plugin", required=True)
ap.add_argument("--pvbatch", default="pvbatch")
ap.add_argument("--mpiexec", default="mpiexec")
ap.add_argument("--work", default=".")
args = ap.parse_args()
here = os.path.dirname(os.path.abspath(__file__))
from checks import check, finish, rel  # noqa: E402


def run(ranks, tag, expect_errors=False, **kw):
    out = os.path.join(args.work, "dist_%s_np%d" % (tag, ranks))
    cmd = [args.mpiexec, "--oversubscribe", "--bind-to", "none", "-np", str(ranks), args.pvbatch,
           os.path.join(here, "dist_run.py"), "--plugin", args.plugin, "--out", out]
    for k, v in kw.items():
        if v is True:
            cmd += ["--" + k]
        else:
            cmd += ["--" + k] + ([str(x) for x in v] if isinstance(v, (list, tuple)) else [str(v)])
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    started = time.time()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    log = r.stdout + r.stderr
    errors = [l for l in log.splitlines() if "ERR|" in l]
    if expect_errors:
        return r, errors, log, time.time() - started
    if r.returncode != 0 or errors:
        print(r.stdout[-3000:], r.stderr[-3000:])
    check(r.returncode == 0 and not errors, "mpirun -np %d (%s) finished without errors" % (ranks, tag),
          "rc %d, %d error lines" % (r.returncode, len(errors)), "rc 0, no errors")
    return out


def assemble(out, name):
    """The whole grid's array from the ranks' pieces (owned points only, by the ghost array)."""
    pieces = sorted(glob.glob(os.path.join(out, "solution", "*.vti")))
    full = None
    for p in pieces:
        rd = vtkXMLImageDataReader()
        rd.SetFileName(p)
        rd.Update()
        img = rd.GetOutput()
        ext = img.GetExtent()
        if ext[5] < ext[4] or img.GetNumberOfPoints() == 0:
            continue
        arr = vtk_to_numpy(img.GetPointData().GetArray(name)).astype(np.float64)
        comps = arr.shape[1] if arr.ndim == 2 else 1
        nx, ny, nz = ext[1] - ext[0] + 1, ext[3] - ext[2] + 1, ext[5] - ext[4] + 1
        arr = arr.reshape(nz, ny, nx, comps)
        ghost = img.GetPointData().GetArray("vtkGhostType")
        owned = np.ones(nz, dtype=bool) if ghost is None else \
            (vtk_to_numpy(ghost).reshape(nz, ny, nx)[:, 0, 0] == 0)
        if full is None:
            full = {}
        for k in range(nz):
            if owned[k]:
                full[ext[4] + k] = arr[k]
    layers = sorted(full)
    return np.stack([full[k] for k in layers]), layers


def compare(ref, out, label, tol, images=True):
    for name in ("TotalFluence", "MediaRadiance", "DirectFluence"):
        a, la = assemble(ref, name)
        b, lb = assemble(out, name)
        check(la == lb, "%s: every layer owned exactly once" % label, "%d layers" % len(lb), "%d layers" % len(la))
        if la == lb:
            e = rel(b, a)
            check(e <= tol, "%s: %s vs 1 rank (relative L2)" % (label, name), "%.2e" % e, "%.0e" % tol)
    if images:
        for v in range(2):
            a = np.load(os.path.join(ref, "image_%d.npy" % v)).astype(np.float64)
            b = np.load(os.path.join(out, "image_%d.npy" % v)).astype(np.float64)
            e = rel(b, a)
            check(e <= tol, "%s: image %d vs 1 rank (relative L2, IceT composited)" % (label, v),
                  "%.2e" % e, "%.0e" % tol)


# K = 1, fixed iterations: equality with the one-rank run
ref = run(1, "k1", iterations=40)
for n in (2, 4):
    compare(ref, run(n, "k1", iterations=40), "np %d, K 1" % n, 1e-5)
# the transport correction on every rank (TransportCorrection On: the Cloud's g 0.6), K = 1
ref_tc = run(1, "tc", iterations=40, **{"transport-correction": "On"})
out_tc = run(2, "tc", iterations=40, **{"transport-correction": "On"})
flags = [json.load(open(os.path.join(o, "run.json"))).get("TransportCorrection") for o in (ref_tc, out_tc)]
check(flags == [1.0, 1.0], "TransportCorrection On: applied on 1 and 2 ranks (FCCIteration's field data)", flags,
      [1.0, 1.0])
compare(ref_tc, out_tc, "np 2, K 1, transport correction", 1e-5)
# thin slabs and more ranks than layers
for dims, label in (([16, 14, 6], "6 layers"), ([16, 14, 3], "3 layers")):
    r1 = run(1, label.replace(" ", ""), dims=dims, iterations=30)
    compare(r1, run(4, label.replace(" ", ""), dims=dims, iterations=30), "np 4, %s" % label, 1e-5)
# K > 1 converges to the same solution
conv = run(1, "conv", iterations=3000, tolerance=1e-7)
for n, k in ((2, 4), (4, 8)):
    out = run(n, "conv", iterations=3000, tolerance=1e-7, period=k)
    info = json.load(open(os.path.join(out, "run.json")))
    info1 = json.load(open(os.path.join(conv, "run.json")))
    print("  np %d, K %d: %d iterations (1 rank: %d)" % (n, k, info["IterationsRun"], info1["IterationsRun"]))
    compare(conv, out, "np %d, K %d converged" % (n, k), 1e-4, images=False)

# a failure on one rank: every rank fails together, nobody waits (the run's timeout is 600 s)
r, errors, log, seconds = run(2, "poison", expect_errors=True, poison=True)
# (the upper half is rank 1's slab: both ranks report rank 1's own message, gathered, so that
# rank 0, whose errors a pvserver client sees, names the value too)
named = [l for l in errors if "rank 1 of 2:" in l and "xtinction" in l and "inf" in l]
others = [l for l in errors if "another rank failed" in l]
check(r.returncode == 0 and seconds < 120, "np 2 with bad input on one rank: finishes",
      "rc %d in %.1f s" % (r.returncode, seconds), "rc 0, < 120 s")
check(len(named) >= 2 and not others,
      "np 2 with bad input on one rank: both ranks report rank 1's message naming the value",
      "%d lines naming rank 1 and the value, %d 'another rank failed'" % (len(named), len(others)),
      ">= 2 and 0")
check("output points 0" in log, "np 2 with bad input on one rank: no output", "output points 0" in log, True)

finish()
