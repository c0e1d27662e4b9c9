"""One distributed run of the pipeline, for test_distributed.py:

    mpirun -np N pvbatch dist_run.py --plugin P --out DIR [--dims X Y Z] [--period K]
           [--iterations I] [--tolerance T] [--views "x y z;x y z"]

Writes DIR/solution.pvti (each rank its slab, with the ghost array), DIR/image_<v>.npy (the
rendered radiance for each view, composited by IceT on rank 0) and DIR/run.json.
"""
import argparse
import json
import os

import numpy as np
from paraview import servermanager
from paraview.simple import *  # noqa: F401,F403
from vtkmodules.util.numpy_support import vtk_to_numpy

ap = argparse.ArgumentParser()
ap.add_argument("--plugin", required=True)
ap.add_argument("--out", required=True)
ap.add_argument("--dims", type=int, nargs=3, default=[20, 20, 16])
ap.add_argument("--period", type=int, default=1)
ap.add_argument("--iterations", type=int, default=40)
ap.add_argument("--tolerance", type=float, default=0.0)
ap.add_argument("--views", default="1 -1.4 0.9;0.3 0.4 -1")
ap.add_argument("--backend", default="CPU")
ap.add_argument("--near-light-cells", type=int, default=0)
ap.add_argument("--transport-correction", default="Auto", choices=("Auto", "Off", "On"),
                help="InitialApproximation's TransportCorrection (the Cloud's g 0.6: Auto leaves it off)")
ap.add_argument("--poison", action="store_true",
                help="make the extinction infinite in the upper half (only the upper ranks see it)")
ap.add_argument("--expect-failure", action="store_true",
                help="FCCIteration is expected to fail (RTE_FAULT_INJECTION set): report its output, then "
                     "run a 1-iteration FCCIteration on the same input and report that one's")
args = ap.parse_args()
LoadPlugin(args.plugin, remote=False, ns=globals())
os.makedirs(args.out, exist_ok=True)

nx, ny, nz = args.dims
scene = RTEScene(Scene="Cloud", Dimensions=args.dims)
if args.poison:
    scene = ProgrammableFilter(Input=scene, Script="""
import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy, numpy_to_vtk
inp = self.GetInputDataObject(0, 0)
out = self.GetOutputDataObject(0)
out.ShallowCopy(inp)
e = inp.GetExtent()
if e[5] >= e[4]:
    nx, ny, nz = e[1] - e[0] + 1, e[3] - e[2] + 1, e[5] - e[4] + 1
    z = np.repeat(np.arange(nz) + e[4], nx * ny)
    x = vtk_to_numpy(inp.GetPointData().GetArray("Extinction")).astype(np.float32)
    x[z >= %d] = np.inf
    a = numpy_to_vtk(x, deep=1)
    a.SetName("Extinction")
    out.GetPointData().AddArray(a)
""" % (nz // 2 + 1))
init = RTEInitialApproximation(Input=scene, ExtinctionArray=["POINTS", "Extinction"],
                               UseAlbedoArray=1, AlbedoArray=["POINTS", "Albedo"],
                               UseAnisotropyArray=1, AnisotropyArray=["POINTS", "Anisotropy"],
                               LightPosition=[0.4 * nx, -0.3 * ny, 0.7 * nz], LightPower=40.0,
                               AdditionalLights=[0.6 * nx, 0.5 * ny, 0.45 * nz, 5.0],
                               TransportCorrection=args.transport_correction, Backend=args.backend,
                               NearLightCells=args.near_light_cells)
fcc = RTEFCCIteration(Input=init, NumberOfIterations=args.iterations, Tolerance=args.tolerance,
                      HaloExchangePeriod=args.period, Backend=args.backend)
fcc.UpdatePipeline()
if args.poison:
    print("dist_run poisoned: output points", fcc.GetDataInformation().GetNumberOfPoints())
elif args.expect_failure:
    print("dist_run failed run: output points", fcc.GetDataInformation().GetNumberOfPoints())
    again = RTEFCCIteration(Input=init, NumberOfIterations=1, Tolerance=0.0, HaloExchangePeriod=args.period,
                            Backend=args.backend)
    again.UpdatePipeline()
    print("dist_run rerun: output points", again.GetDataInformation().GetNumberOfPoints())
else:
    # every rank writes the slab it holds (ParaView's parallel writer re-splits the image by its
    # own pieces, which is not what is being tested)
    os.makedirs(os.path.join(args.out, "solution"), exist_ok=True)
    writer = ProgrammableFilter(Input=fcc, Script="""
from vtkmodules.vtkIOXML import vtkXMLImageDataWriter
from vtkmodules.vtkParallelCore import vtkMultiProcessController
import os
inp = self.GetInputDataObject(0, 0)
self.GetOutputDataObject(0).ShallowCopy(inp)
c = vtkMultiProcessController.GetGlobalController()
rank = c.GetLocalProcessId() if c else 0
w = vtkXMLImageDataWriter()
w.SetInputData(inp)
w.SetDataModeToBinary()
w.SetFileName(os.path.join(%r, "solution", "piece_%%d.vti" %% rank))
w.Write()
""" % args.out)
    writer.UpdatePipeline()
    Delete(writer)
    info = {}
    fd = fcc.GetDataInformation().GetFieldDataInformation()
    for name in ("IterationsRun", "FinalResidual", "NumberOfRanks", "CommunicationSeconds", "FCCIterationSeconds",
                 "TransportCorrection"):
        a = fd.GetArrayInformation(name)
        info[name] = a.GetComponentRange(0)[0] if a else None
    for v, view in enumerate(args.views.split(";")):
        render = RTEVolumeRender(Input=fcc, ImageResolution=[48, 40], ViewDirection=[float(c) for c in view.split()],
                                 Backend=args.backend)
        img = servermanager.Fetch(render)
        c = img.GetFieldData().GetAbstractArray("ImageCompositor")
        info["ImageCompositor"] = c.GetValue(0) if c is not None else None
        np.save(os.path.join(args.out, "image_%d.npy" % v), vtk_to_numpy(img.GetPointData().GetArray("Radiance")))
        Delete(render)
    with open(os.path.join(args.out, "run.json"), "w") as f:
        json.dump(info, f)
    print("dist_run done", info)
