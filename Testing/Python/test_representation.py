"""The "RTE Volume" representation of the render view (Plugin/Representation): the solution
rendered by the suite's renderer at the view's camera, every frame.

On a 48 x 48 x 24 cloud (per-point albedo and anisotropy), a 320 x 240 view with a black
background, fixed exposure:
- the screenshot at the view's first camera, after two rotations (azimuth 40, elevation 25) and
  in parallel projection equals RTE Volume Render's image at that camera: max absolute
  difference per channel at most MAX_DIFF grey levels (both come from the same renderer; the
  representation draws the image pixel for pixel, premultiplied over the background);
- a new frame is made only when the camera moved (a second render at the same camera reuses it);
- after FCCIteration runs again (3 iterations instead of 20) the frame shows the new solution;
- an interactive render (the camera being dragged) makes the image at half the pixels
  (InteractiveSubsample 2), the still render after it at every pixel;
- it coexists with another representation of the view (an outline of the same data): the
  outline's pixels show, every other pixel keeps the volume's colour;
- a grey background shows through the medium as 1 - opacity (premultiplied blending).
"""
import numpy as np
from paraview import servermanager
from paraview.simple import *  # noqa: F401,F403
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOImage import vtkPNGReader
import os
import rtetest

MAX_DIFF = 1       # grey levels (issue 17: "within 1 grey level")
W, H = 320, 240
EXPOSURE = 800.0

args = rtetest.parse_args()
rtetest.load_plugin(args.plugin, globals())

scene, init, fcc = rtetest.cloud_solution(globals())

view = rtetest.pixel_view([W, H])
display = Show(fcc, view)
rtetest.check("RTE Volume" in display.GetProperty("Representation").Available,
              "'RTE Volume' among the representations of FCCIteration's output",
              "present" if "RTE Volume" in display.GetProperty("Representation").Available else "missing",
              "present")
display.SetRepresentationType("RTE Volume")
display.RTEExposure = EXPOSURE
view.ResetCamera()
Render(view)


def screenshot(name):
    path = os.path.join(args.work, name)
    SaveScreenshot(path, view, ImageResolution=[W, H], TransparentBackground=0)
    rd = vtkPNGReader()
    rd.SetFileName(path)
    rd.Update()
    img = rd.GetOutput()
    w, h, _ = img.GetDimensions()
    return vtk_to_numpy(img.GetPointData().GetScalars()).reshape(h, w, -1)[..., :3].astype(np.int32)


def reference():
    """RTE Volume Render's image at the view's camera."""
    cam = view.GetActiveCamera()
    r = RTEVolumeRender(Input=fcc, CameraMode="Custom", CameraPosition=list(cam.GetPosition()),
                        CameraFocalPoint=list(cam.GetFocalPoint()), CameraViewUp=list(cam.GetViewUp()),
                        CameraViewAngle=cam.GetViewAngle(),
                        CameraParallelProjection=cam.GetParallelProjection(),
                        CameraParallelScale=cam.GetParallelScale(), ImageResolution=[W, H],
                        Exposure=EXPOSURE)
    r.UpdatePipeline()
    img = servermanager.Fetch(r)
    color = vtk_to_numpy(img.GetPointData().GetArray("Color")).reshape(H, W, 3).astype(np.int32)
    opacity = vtk_to_numpy(img.GetPointData().GetArray("Opacity")).reshape(H, W)
    Delete(r)
    return color, opacity


def frames():
    """(images made so far, seconds the last render spent making one), from the representation"""
    display.UpdatePropertyInformation()
    return (display.GetProperty("RTEFramesMade").GetData(),
            display.GetProperty("RTELastFrameSeconds").GetData())


def compare(label):
    shot = screenshot("representation_%s.png" % label.replace(" ", "_"))
    color, opacity = reference()
    diff = int(np.abs(shot - color).max()) if shot.shape == color.shape else 10 ** 6
    lit = float((color > 10).any(axis=2).mean())
    rtetest.check(diff <= MAX_DIFF and lit > 0.05,
                  "%s: the view's screenshot against RTE Volume Render at that camera "
                  "(max abs difference, grey levels; lit fraction %.2f)" % (label, lit),
                  diff, "<= %d, lit > 0.05" % MAX_DIFF)
    return shot, color, opacity


first, _, _ = compare("first camera")
# the same camera again: the frame is reused, not made again
made = frames()[0]
Render(view)
rtetest.check(frames()[0] == made, "a render at an unchanged camera reuses the frame (images made)",
              frames()[0] - made, 0)
cam = view.GetActiveCamera()
cam.Azimuth(40.0)
Render(view)
rtetest.check(frames()[0] == made + 1, "the camera moved: the frame is made again (images made)",
              frames()[0] - made, 1)
second, _, _ = compare("azimuth 40")
cam.Elevation(25.0)
cam.OrthogonalizeViewUp()
third, _, _ = compare("elevation 25")
moved = float(np.abs(second - first).mean())
rtetest.check(moved > 1.0, "the image follows the camera (mean difference between two frames)",
              "%.2f" % moved, "> 1")
view.CameraParallelProjection = 1
Render(view)
compare("parallel projection")
view.CameraParallelProjection = 0

# an interactive frame (the camera being dragged) is made at half the pixels, the still frame
# after it at every pixel again
cam = view.GetActiveCamera()
cam.Azimuth(10.0)
view.SMProxy.InteractiveRender()
display.UpdatePropertyInformation()
size = list(display.GetProperty("RTELastImageSize").GetData())
rtetest.check(size == [W // 2, H // 2], "an interactive frame is made at 1/InteractiveSubsample "
              "(2) of the view's pixels (image size)", size, [W // 2, H // 2])
Render(view)
display.UpdatePropertyInformation()
size = list(display.GetProperty("RTELastImageSize").GetData())
rtetest.check(size == [W, H], "the still frame after it has every pixel (image size)", size, [W, H])
compare("still frame after an interactive one")

# a new solution (FCCIteration runs again): the frame reads it (the kept solution is dropped)
fcc.NumberOfIterations = 3
Render(view)
compare("after FCCIteration changed")
fcc.NumberOfIterations = 20
Render(view)

# coexistence: an outline of the same data in the same view
view.ResetCamera()
cam = view.GetActiveCamera()
cam.Azimuth(-30.0)
cam.Elevation(20.0)
cam.OrthogonalizeViewUp()
Render(view)
alone, _, _ = compare("before the outline")
outline = Outline(Input=fcc)
od = Show(outline, view)
od.ColorArrayName = ["POINTS", ""]
od.AmbientColor = [0.0, 1.0, 0.0]
od.DiffuseColor = [0.0, 1.0, 0.0]
Render(view)
both = screenshot("representation_outline.png")
changed = np.abs(both - alone).max(axis=2) > MAX_DIFF
greenish = (both[..., 1] > both[..., 0] + 30) & (both[..., 1] > both[..., 2] + 30)
rtetest.check(0.002 < changed.mean() < 0.05 and greenish[changed].mean() > 0.5,
              "an outline of the same data shows beside the volume (fraction of pixels changed; "
              "of those, green-dominated %.2f)" % (greenish[changed].mean() if changed.any() else 0.0),
              "%.4f" % changed.mean(), "in (0.002, 0.05), green > 0.5")
Hide(outline, view)

# a grey background seen through the medium: colour + (1 - opacity) x background
view.Background = [0.5, 0.5, 0.5]
Render(view)
grey = screenshot("representation_grey.png")
color, opacity = reference()
expected = np.clip(np.rint(color + (1.0 - opacity[..., None]) * 127.5), 0, 255)
gdiff = float(np.abs(grey - expected).max())
rtetest.check(gdiff <= 2.0, "over a grey background: colour + (1 - opacity) x background "
              "(max abs difference, grey levels)", gdiff, "<= 2 (8-bit opacity)")

rtetest.finish()
