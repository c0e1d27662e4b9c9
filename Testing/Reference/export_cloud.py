"""Export RTE Scene's Cloud (64 x 64 x 32) and its suggested light to an .npz for
mitsuba_images.py (the "cloud" image scene of image_scenes.py). Run with pvbatch:

  pvbatch Testing/Reference/export_cloud.py --plugin <RadiativeTransfer.so> --out cloud_medium.npz
"""
import argparse

import numpy as np
from paraview import servermanager
from paraview.simple import LoadPlugin
from vtkmodules.util.numpy_support import vtk_to_numpy

ap = argparse.ArgumentParser()
ap.add_argument("--plugin", required=True)
ap.add_argument("--out", required=True)
args = ap.parse_args()
LoadPlugin(args.plugin, remote=False, ns=globals())

scene = RTEScene(Scene="Cloud", Dimensions=[64, 64, 32])  # noqa: F821 (from the plugin)
data = servermanager.Fetch(scene)
nx, ny, nz = data.GetDimensions()


def point(name):
    a = data.GetPointData().GetArray(name)
    return vtk_to_numpy(a).astype(np.float32).reshape(nz, ny, nx)


def field(name):
    a = data.GetFieldData().GetArray(name)
    return np.array([a.GetValue(i) for i in range(a.GetNumberOfTuples() * a.GetNumberOfComponents())])


np.savez_compressed(args.out, sigma_t=point("Extinction"), albedo=point("Albedo"), anisotropy=point("Anisotropy"),
                    spacing=np.array(data.GetSpacing()), origin=np.array(data.GetOrigin()),
                    light=field("SuggestedLightPosition"), power=float(field("SuggestedLightPower")[0]))
print("cloud medium: %d x %d x %d, spacing %s, light %s, power %g -> %s" % (
    nx, ny, nz, data.GetSpacing(), field("SuggestedLightPosition"), field("SuggestedLightPower")[0], args.out))
