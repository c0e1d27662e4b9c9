"""Distributed.Upstream: the distributed filters behind upstreams other than RTE Scene (issue 18:
readers of pieces and extract-subset upstream, under mpirun at 2 and 4 ranks).

  * a .pvti written in 4 pieces, read with OpenDataFile, and ExtractSubset (VOI 20 x 20 x 16 of
    a 30 x 30 x 24 cloud), each followed by RTE Initial Approximation and 40 FCC iterations at
    K = 1: on 2 and 4 ranks the gathered TotalFluence (Examples/rte_fetch.py) equals the one-rank
    run's to 1e-6 relative L2 (measured: 0, identical), the run finishes (timeout 120 s) and
    reports the ranks it ran on.

ResampleToImage upstream is not tested: ParaView 5.11's vtkPResampleToImage crashes under MPI for
any explicit per-rank extent request, with or without this plugin (docs/Distributed.md).

    python3 test_upstream.py --plugin P --pvbatch PVBATCH --mpiexec MPIEXEC --work DIR
"""
import argparse
import os
import re
import subprocess

import numpy as np

ap = argparse.ArgumentParser()
ap.add_argument("--plugin", required=True)
ap.add_argument("--pvbatch", required=True)
ap.add_argument("--mpiexec", required=True)
ap.add_argument("--work", required=True)
args = ap.parse_args()
here = os.path.dirname(os.path.abspath(__file__))
from checks import check, finish, rel  # noqa: E402

work = os.path.join(args.work, "upstream")
os.makedirs(work, exist_ok=True)
writer = os.path.join(work, "write_pvti.py")
with open(writer, "w") as f:
    f.write("""
from paraview.simple import *
from paraview import servermanager
from vtkmodules.vtkIOParallelXML import vtkXMLPImageDataWriter
LoadPlugin(%r, remote=False, ns=globals())
s = RTEScene(Scene="Cloud", Dimensions=[20, 20, 16])
w = vtkXMLPImageDataWriter()
w.SetInputData(servermanager.Fetch(s))
w.SetFileName(%r)
w.SetNumberOfPieces(4); w.SetStartPiece(0); w.SetEndPiece(3)
w.Write()
""" % (args.plugin, os.path.join(work, "upstream_scene.pvti")))
p = subprocess.run([args.pvbatch, writer], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=120)
check(p.returncode == 0 and os.path.exists(os.path.join(work, "upstream_scene_3.vti")),
      "the .pvti in 4 pieces is written", p.returncode, 0)


for ranks in (1, 2, 4):
    tag = "np%d" % ranks
    cmd = [args.pvbatch, os.path.join(here, "dist_upstream.py"), "--plugin", args.plugin,
           "--work", work, "--tag", tag]
    if ranks > 1:
        cmd = [args.mpiexec, "--oversubscribe", "--bind-to", "none", "-np", str(ranks)] + cmd
    try:
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=120)
        out, rc = p.stdout, p.returncode
    except subprocess.TimeoutExpired:
        out, rc = "", "timeout"
    check(rc == 0, "np %d: finishes" % ranks, rc, 0)
    if rc != 0:
        print(out[-3000:])
        continue
    for label, r, dims in re.findall(r"upstream (\w+): ranks (\d+), dims (\S+)", out):
        check(int(r) == ranks and dims == "20x20x16", "np %d, %s upstream: ranks and grid" % (ranks, label),
              (int(r), dims), (ranks, "20x20x16"))
    if ranks > 1:
        for label in ("pvti", "subset"):
            ref = np.load(os.path.join(work, "%s_np1.npy" % label)).astype(np.float64)
            got = np.load(os.path.join(work, "%s_%s.npy" % (label, tag))).astype(np.float64)
            e = rel(got, ref)
            check(e <= 1e-6, "np %d, %s upstream: TotalFluence vs 1 rank (relative L2)" % (ranks, label),
                  "%.2e" % e, "1e-6")
finish()
