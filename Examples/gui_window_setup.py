"""Run inside the paraview GUI client by Examples/gui_window_screenshot.sh (not by itself): the
README's picture of the whole window. The pipeline is made with the GUI's defaults only (what
a user gets by clicking RTE Scene, then each filter, and Apply), on a 64 x 64 x 32 cloud; FCC
Iteration's output is shown as RTE Volume beside an outline, FCC Iteration is the active source
(its properties in the panel). Then the script writes the file named by RTE_READY and returns,
so that the client's event loop paints the window before the grab.

Environment: RTE_PLUGIN (path of RadiativeTransfer.so), RTE_READY (file to write at the end).
"""
import os

from paraview.simple import (LoadPlugin, GetActiveViewOrCreate, Show, Render, Outline,
                             SetActiveSource, Hide)

LoadPlugin(os.environ["RTE_PLUGIN"], remote=False, ns=globals())
scene = RTEScene(Dimensions=[64, 64, 32])  # noqa: F821 (the plugin's function)
scene.UpdatePipeline()  # what Apply does: the next filter's defaults come from this output
init = RTEInitialApproximation(Input=scene)  # noqa: F821
init.UpdatePipeline()
fcc = RTEFCCIteration(Input=init)  # noqa: F821
fcc.UpdatePipeline()
view = GetActiveViewOrCreate("RenderView")
for proxy in (scene, init):
    Hide(proxy, view)
display = Show(fcc, view)
display.SetRepresentationType("RTE Volume")
outline = Show(Outline(Input=fcc), view)
outline.ColorArrayName = ["POINTS", ""]
Render(view)  # the first Render() resets the camera (paraview.simple)
view.CameraFocalPoint = [31.5, 31.5, 15.5]
view.CameraPosition = [31.5 - 1.0 * 60, 31.5 + 1.4 * 60, 15.5 - 0.9 * 60]
view.CameraViewUp = [0.0, 0.0, 1.0]
view.ResetCamera()
SetActiveSource(fcc)
Render(view)
with open(os.environ["RTE_READY"], "w") as f:
    f.write("ready\n")
