"""One run for test_upstream.py (mpirun -np N pvbatch dist_upstream.py --plugin P --work DIR
--tag T): the distributed filters behind upstreams other than RTE Scene: a .pvti written in 4
pieces (read with OpenDataFile) and ExtractSubset of a larger scene. Each asked for its slab as
an update extent (rtevtk::RequestSlab); the whole solution is gathered with
Examples/rte_fetch.py and saved as DIR/<label>_<T>.npy (TotalFluence) for the comparison."""
import argparse
import os
import sys

import numpy as np
from paraview.simple import *  # noqa: F401,F403
from vtkmodules.util.numpy_support import vtk_to_numpy

ap = argparse.ArgumentParser()
ap.add_argument("--plugin", required=True)
ap.add_argument("--work", required=True)
ap.add_argument("--tag", required=True)
args = ap.parse_args()
here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "..", "Examples"))
from rte_fetch import fetch_volume  # noqa: E402

LoadPlugin(args.plugin, remote=False, ns=globals())


def solve(src, label):
    init = RTEInitialApproximation(Input=src, ExtinctionArray=["POINTS", "Extinction"],
                                   UseAlbedoArray=1, AlbedoArray=["POINTS", "Albedo"],
                                   LightPosition=[10.0, -6.0, 11.0], LightPower=40.0, Backend="CPU")
    fcc = RTEFCCIteration(Input=init, NumberOfIterations=40, Tolerance=0.0, Backend="CPU")
    fcc.UpdatePipeline()
    whole = fetch_volume(fcc, ["TotalFluence"])
    np.save(os.path.join(args.work, "%s_%s.npy" % (label, args.tag)),
            vtk_to_numpy(whole.GetPointData().GetArray("TotalFluence")))
    ranks = fcc.GetDataInformation().GetFieldDataInformation().GetArrayInformation("NumberOfRanks")
    print("upstream %s: ranks %d, dims %s" % (label, int(ranks.GetComponentRange(0)[0]),
                                             "x".join(map(str, whole.GetDimensions()))), flush=True)
    Delete(fcc)
    Delete(init)


solve(OpenDataFile(os.path.join(args.work, "upstream_scene.pvti")), "pvti")
big = RTEScene(Scene="Cloud", Dimensions=[30, 30, 24])
solve(ExtractSubset(Input=big, VOI=[5, 24, 5, 24, 4, 19]), "subset")
