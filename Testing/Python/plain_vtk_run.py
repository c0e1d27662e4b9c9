"""The three filters from plain VTK Python (vtkmodules and the rtevtk package the build makes,
no paraview.simple, no plugin), for test_plain_vtk.py:

    [mpirun -np N] python3 plain_vtk_run.py --rte-python BUILD/lib/rte-python --out DIR

The same pipeline as dist_run.py (20 x 20 x 16 cloud, two lights, albedo and anisotropy arrays,
40 iterations, K 1), through the streaming pipeline's pieces (UpdatePiece(rank, N, 0)) under a
vtkMPIController. Writes DIR/image_<v>.npy (the rendered radiance for each view, composited on
rank 0) and DIR/run.json (the compositor and the solve's field data).
"""
import argparse
import json
import os
import sys

import numpy as np

ap = argparse.ArgumentParser()
ap.add_argument("--rte-python", required=True)
ap.add_argument("--out", required=True)
ap.add_argument("--dims", type=int, nargs=3, default=[20, 20, 16])
ap.add_argument("--iterations", type=int, default=40)
ap.add_argument("--views", default="1 -1.4 0.9;0.3 0.4 -1")
args = ap.parse_args()
sys.path.insert(0, args.rte_python)

from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: E402
from vtkmodules.vtkCommonDataModel import vtkDataObject  # noqa: E402
from vtkmodules.vtkParallelCore import vtkMultiProcessController  # noqa: E402
from rtevtk.RadiativeTransferFilters import (  # noqa: E402
    vtkRTEFCCIteration, vtkRTEInitialApproximation, vtkRTESceneSource, vtkRTEVolumeRender)

rank, size = 0, 1
if "OMPI_COMM_WORLD_SIZE" in os.environ:
    # VTK's Python vtkMPIController.Initialize() expects MPI to be initialised already
    from mpi4py import MPI  # noqa: F401
    from vtkmodules.vtkParallelMPI import vtkMPIController
    controller = vtkMPIController()
    controller.Initialize()
    vtkMultiProcessController.SetGlobalController(controller)
    rank, size = controller.GetLocalProcessId(), controller.GetNumberOfProcesses()
os.makedirs(args.out, exist_ok=True)

nx, ny, nz = args.dims
scene = vtkRTESceneSource()
scene.SetScene(0)  # Cloud
scene.SetDimensions(*args.dims)
init = vtkRTEInitialApproximation()
init.SetInputConnection(scene.GetOutputPort())
points = vtkDataObject.FIELD_ASSOCIATION_POINTS
init.SetInputArrayToProcess(0, 0, 0, points, "Extinction")
init.SetInputArrayToProcess(1, 0, 0, points, "Albedo")
init.SetInputArrayToProcess(2, 0, 0, points, "Anisotropy")
init.SetUseAlbedoArray(True)
init.SetUseAnisotropyArray(True)
init.SetLightPosition(0.4 * nx, -0.3 * ny, 0.7 * nz)
init.SetLightPower(40.0)
init.AddAdditionalLight(0.6 * nx, 0.5 * ny, 0.45 * nz, 5.0)
init.SetBackend(1)  # CPU
fcc = vtkRTEFCCIteration()
fcc.SetInputConnection(init.GetOutputPort())
fcc.SetNumberOfIterations(args.iterations)
fcc.SetTolerance(0.0)
fcc.SetHaloExchangePeriod(1)
fcc.SetBackend(1)
info = {"ranks": size}
for v, view in enumerate(args.views.split(";")):
    render = vtkRTEVolumeRender()
    render.SetInputConnection(fcc.GetOutputPort())
    render.SetImageResolution(48, 40)
    render.SetViewDirection(*[float(c) for c in view.split()])
    render.SetBackend(1)
    render.UpdatePiece(rank, size, 0)
    if rank == 0:
        img = render.GetOutput()
        np.save(os.path.join(args.out, "image_%d.npy" % v),
                vtk_to_numpy(img.GetPointData().GetArray("Radiance")))
        c = img.GetFieldData().GetAbstractArray("ImageCompositor")
        info["ImageCompositor"] = c.GetValue(0) if c is not None else None
fd = fcc.GetOutput().GetFieldData()
for name in ("IterationsRun", "NumberOfRanks"):
    a = fd.GetArray(name)
    info[name] = a.GetValue(0) if a is not None else None
if rank == 0:
    with open(os.path.join(args.out, "run.json"), "w") as f:
        json.dump(info, f)
    print("plain_vtk_run done", info)
