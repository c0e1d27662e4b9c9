"""One run of the RTE Volume representation for Distributed.Representation: pvbatch on 1 rank,
mpirun -np N pvbatch, or pvpython connected to a pvserver (--port). Builds the cloud pipeline,
shows FCCIteration's output as "RTE Volume" in a render view and saves screenshots at four views
(a perspective camera, after an azimuth, in parallel projection, and over a grey background)
into --out, plus RTE Volume Render's image at the last perspective camera (Color, .npy) and a
JSON of what ran (ranks)."""
import argparse
import json
import os
import sys

import numpy as np
from paraview import servermanager
from paraview.simple import *  # noqa: F401,F403
from vtkmodules.util.numpy_support import vtk_to_numpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import rtetest  # noqa: E402 (pixel_view)

ap = argparse.ArgumentParser()
ap.add_argument("--plugin", required=True)
ap.add_argument("--out", required=True)
ap.add_argument("--port", type=int, default=0, help="connect to a pvserver on localhost")
args = ap.parse_args()
os.makedirs(args.out, exist_ok=True)
if args.port:
    Connect("localhost", args.port)
    LoadPlugin(args.plugin, remote=True, ns=globals())
LoadPlugin(args.plugin, remote=False, ns=globals())

W, H = 320, 240
scene, init, fcc = rtetest.cloud_solution(globals())
ranks_array = servermanager.Fetch(fcc).GetFieldData().GetArray("NumberOfRanks")
ranks = int(ranks_array.GetValue(0)) if ranks_array else 1

view = rtetest.pixel_view([W, H])
display = Show(fcc, view)
display.SetRepresentationType("RTE Volume")
display.RTEExposure = 800.0
Render(view)  # the first Render() resets the camera (paraview.simple)
view.CameraPosition = [120.0, -90.0, 70.0]
view.CameraFocalPoint = [23.5, 23.5, 11.5]
view.CameraViewUp = [0.0, 0.0, 1.0]
view.CameraViewAngle = 30.0
Render(view)


def shot(name):
    SaveScreenshot(os.path.join(args.out, name + ".png"), view, ImageResolution=[W, H],
                   TransparentBackground=0)


shot("perspective")
view.GetActiveCamera().Azimuth(50.0)
Render(view)
shot("azimuth")
cam = view.GetActiveCamera()
r = RTEVolumeRender(Input=fcc, CameraMode="Custom", CameraPosition=list(cam.GetPosition()),
                    CameraFocalPoint=list(cam.GetFocalPoint()), CameraViewUp=list(cam.GetViewUp()),
                    CameraViewAngle=cam.GetViewAngle(), ImageResolution=[W, H], Exposure=800.0)
r.UpdatePipeline()
img = servermanager.Fetch(r)
np.save(os.path.join(args.out, "volume_render_azimuth.npy"),
        vtk_to_numpy(img.GetPointData().GetArray("Color")).reshape(H, W, 3))
view.CameraParallelProjection = 1
view.CameraParallelScale = 22.0  # set, not left to each session's camera reset
Render(view)
shot("parallel")
view.CameraParallelProjection = 0
view.Background = [0.5, 0.5, 0.5]
Render(view)
shot("grey")
with open(os.path.join(args.out, "run.json"), "w") as f:
    json.dump({"ranks": ranks, "pvserver": bool(args.port)}, f)
print("REPRESENTATION RUN DONE ranks=%d" % ranks)
sys.stdout.flush()
