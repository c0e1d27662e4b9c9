"""The README's picture of the RTE Volume representation in a 3D render view:

    xvfb-run -a pvbatch Examples/representation_screenshot.py [--plugin PATH] [--out docs/images/representation.png]

The demo's cloud (128 x 128 x 64, FCC Iteration's defaults) shown as "RTE Volume" with an outline
of the same data, ParaView's default background, looking along RTE Volume Render's default view direction, 640 x 400.
"""
import argparse
import os
import sys

from paraview.simple import *  # noqa: F401,F403

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from demo import find_plugin  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--plugin", default=None)
ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..",
                                              "docs", "images", "representation.png"))
args = ap.parse_args()
LoadPlugin(find_plugin(args.plugin), remote=False, ns=globals())
scene = RTEScene(Scene="Cloud", Dimensions=[128, 128, 64])
scene.UpdatePipeline()
init = RTEInitialApproximation(Input=scene)
fcc = RTEFCCIteration(Input=init)
fcc.UpdatePipeline()
view = CreateRenderView()
view.ViewSize = [640, 400]
view.OrientationAxesVisibility = 1
display = Show(fcc, view)
display.SetRepresentationType("RTE Volume")
outline = Show(Outline(Input=fcc), view)
outline.ColorArrayName = ["POINTS", ""]
Render(view)  # the first Render() resets the camera (paraview.simple)
# looking along RTE Volume Render's default ViewDirection (1, -1.4, 0.9), z up
view.CameraFocalPoint = [63.5, 63.5, 31.5]
view.CameraPosition = [63.5 - 1.0 * 120, 63.5 + 1.4 * 120, 31.5 - 0.9 * 120]
view.CameraViewUp = [0.0, 0.0, 1.0]
view.ResetCamera()
Render(view)
SaveScreenshot(os.path.abspath(args.out), view, ImageResolution=[640, 400])
print("wrote", os.path.abspath(args.out))
