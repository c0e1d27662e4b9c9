"""The plugin loads in pvbatch, the three filters run in sequence on a generated scene, and the
rendered image matches the stored baseline.

Image comparison on the 8-bit Color output of RTE Volume Render (fixed exposure, so that the
comparison does not depend on the auto-exposure's percentile): mean absolute difference at
most 1.0 grey level and at most 0.5% of the pixels differing by more than 8 levels. The
renderer is deterministic on one machine (measured difference 0); the tolerance allows for
float differences between compilers and CPUs. The screenshot of a render view showing the
image (SaveScreenshot, what users do) must have the image's size and content.

--generate writes the baseline instead (review the image before committing it).
"""
import os

import numpy as np
from paraview.simple import *  # noqa: F401,F403
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOImage import vtkPNGReader, vtkPNGWriter
import rtetest


def extra(ap):
    ap.add_argument("--generate", action="store_true")


args = rtetest.parse_args(extra)
rtetest.load_plugin(args.plugin, globals())
rtetest.check("RTEInitialApproximation" in globals() and "RTEFCCIteration" in globals()
              and "RTEVolumeRender" in globals() and "RTEScene" in globals(),
              "plugin defines the RTE source and filters", "loaded", "all four present")

scene = RTEScene(Scene="Cloud", Dimensions=[48, 48, 24])
scene.UpdatePipeline()
init = RTEInitialApproximation(Input=scene, ExtinctionArray=["POINTS", "Extinction"],
                               UseAlbedoArray=1, AlbedoArray=["POINTS", "Albedo"],
                               UseAnisotropyArray=1, AnisotropyArray=["POINTS", "Anisotropy"],
                               LightPosition=[24.0, -12.0, 16.0], LightPower=50.0)
# Each stage runs once: updating a downstream filter must not re-run an upstream one that is
# up to date (an extent request with a new key, UPDATE_SPLIT_MODE, once made the executive re-run
# InitialApproximation for FCCIteration and FCCIteration for VolumeRender).
init.UpdatePipeline()
init_stamp = init.GetClientSideObject().GetOutputDataObject(0).GetMTime()
fcc = RTEFCCIteration(Input=init, NumberOfIterations=300, Tolerance=1e-5)
fcc.UpdatePipeline()
fcc_stamp = fcc.GetClientSideObject().GetOutputDataObject(0).GetMTime()
rtetest.check(init.GetClientSideObject().GetOutputDataObject(0).GetMTime() == init_stamp,
              "InitialApproximation not re-run by FCCIteration's update", "output modified" if
              init.GetClientSideObject().GetOutputDataObject(0).GetMTime() != init_stamp else "same output", "same output")
render = RTEVolumeRender(Input=fcc, ImageResolution=[160, 120], Exposure=2000.0)
render.UpdatePipeline()
rtetest.check(init.GetClientSideObject().GetOutputDataObject(0).GetMTime() == init_stamp and
              fcc.GetClientSideObject().GetOutputDataObject(0).GetMTime() == fcc_stamp,
              "neither upstream stage re-run by VolumeRender's update", "stamps %d %d -> %d %d" % (
                  init_stamp, fcc_stamp, init.GetClientSideObject().GetOutputDataObject(0).GetMTime(),
                  fcc.GetClientSideObject().GetOutputDataObject(0).GetMTime()), "unchanged")
img = rtetest.fetch(render)
w, h, _ = img.GetDimensions()
rtetest.check((w, h) == (160, 120), "rendered image size", (w, h), (160, 120))
color = vtk_to_numpy(img.GetPointData().GetArray("Color")).reshape(h, w, 3).astype(np.int32)
radiance = vtk_to_numpy(img.GetPointData().GetArray("Radiance"))
rtetest.check(np.isfinite(radiance).all() and radiance.min() >= 0, "radiance finite, non-negative",
              "min %.3g max %.3g" % (radiance.min(), radiance.max()), ">= 0")
rtetest.check(color.max() > 100 and (color > 10).mean() > 0.05, "image is not empty",
              "max %d, lit fraction %.2f" % (color.max(), (color > 10).mean()), "max > 100, lit > 5%")

baseline = os.path.join(args.data, "Baseline", "pipeline.png")
if args.generate:
    os.makedirs(os.path.dirname(baseline), exist_ok=True)
    img.GetPointData().SetActiveScalars("Color")
    wr = vtkPNGWriter()
    wr.SetInputData(img)
    wr.SetFileName(baseline)
    wr.Write()
    print("wrote baseline", baseline)
else:
    rd = vtkPNGReader()
    rd.SetFileName(baseline)
    rd.Update()
    base = vtk_to_numpy(rd.GetOutput().GetPointData().GetScalars())
    base = base.reshape(h, w, -1)[..., :3].astype(np.int32)
    diff = np.abs(color - base)
    rtetest.check(diff.mean() <= 1.0, "image vs baseline: mean absolute difference (grey levels)",
                  "%.3f" % diff.mean(), "1.0")
    frac = (diff.max(axis=2) > 8).mean()
    rtetest.check(frac <= 0.005, "image vs baseline: pixels off by more than 8 levels",
                  "%.4f" % frac, "0.005")

# SaveScreenshot of a render view showing the image, as a user would
view = CreateView("RenderView")
view.ViewSize = [w, h]
view.OrientationAxesVisibility = 0
view.Background = [0, 0, 0]
try:
    view.UseColorPaletteForBackground = 0
except AttributeError:
    pass
display = Show(render, view)
display.Representation = "Slice"
ColorBy(display, ("POINTS", "Color"))
display.MapScalars = 0
view.CameraPosition = [0.5 * (w - 1), 0.5 * (h - 1), 1000.0]
view.CameraFocalPoint = [0.5 * (w - 1), 0.5 * (h - 1), 0.0]
view.CameraViewUp = [0, 1, 0]
view.CameraParallelProjection = 1
view.CameraParallelScale = 0.5 * h
shot = os.path.join(args.work, "pipeline_screenshot.png")
SaveScreenshot(shot, view, ImageResolution=[w, h])
rd = vtkPNGReader()
rd.SetFileName(shot)
rd.Update()
sd = rd.GetOutput()
sw, sh, _ = sd.GetDimensions()
rtetest.check((sw, sh) == (w, h), "screenshot size", (sw, sh), (w, h))
shot_rgb = vtk_to_numpy(sd.GetPointData().GetScalars()).reshape(sh, sw, -1)[..., :3].astype(np.int32)
sdiff = np.abs(shot_rgb - color).mean()
rtetest.check(sdiff < 3.0, "screenshot shows the rendered image (mean abs difference)", "%.3f" % sdiff, "3.0")
rtetest.finish()
