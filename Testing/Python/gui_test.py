"""GUI test: the `paraview` client (not pvbatch) loads the plugin, runs the three filters on a
generated scene, shows the rendered image in its render view and saves a screenshot, which is
compared with Testing/Data/Baseline/gui.png; shows a pipeline made by the GUI's defaults only as
RTE Volume in a render view at three cameras, each frame against RTE Volume Render's image at that
camera and the first against Testing/Data/Baseline/gui_representation.png (check_representation);
then presses ParaView's abort button during each long stage (check_abort_button).

Run it through Testing/Python/gui_run.sh (ctest: Plugin.GUI), which starts

    xvfb-run -a paraview --dr --script=gui_test.py --exit

and then checks the status file this script writes. Inside the GUI a script gets no
arguments (sys.argv is [''], __file__ is unset) and an uncaught exception is printed but does
not change the client's exit status, so everything comes through the environment and the
result goes to a status file:

    RTE_PLUGIN           path of RadiativeTransfer.so (required)
    RTE_WORK             folder for the screenshot and the status file (default: .)
    RTE_BASELINE         the baseline PNG (required; gui_run.sh passes Testing/Data/Baseline/gui.png)
    RTE_STATUS           status file (default: RTE_WORK/gui_status.txt)
    RTE_UPDATE_BASELINE  1: write the baseline from this run's screenshot if it is missing

The status file's first line is "PASS ..." or "FAIL ..." with the measured difference; the
other lines are the individual checks. On failure the script also calls sys.exit(1), which
(unlike an exception) does end the client with that status.

Comparison: mean absolute difference per channel over the screenshot (8-bit RGB) at most
MAX_MEAN_DIFF grey levels. The renderer and the screenshot are deterministic on one machine
(measured 0.000); the tolerance allows for float differences between compilers and CPUs.
"""
import os
import sys
import traceback

MAX_MEAN_DIFF = 2.0      # grey levels, mean over all pixels and the three channels
RESOLUTION = [320, 240]  # the rendered image and the screenshot, pixel for pixel

CHECKS = []


def check(condition, what, measured, tolerance):
    line = "%s %s: measured %s, tolerance %s" % ("ok  " if condition else "FAIL", what, measured, tolerance)
    print(line)
    sys.stdout.flush()
    CHECKS.append((bool(condition), line))
    return bool(condition)


def read_png_rgb(path):
    import numpy as np
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOImage import vtkPNGReader
    rd = vtkPNGReader()
    if not rd.CanReadFile(path):
        raise AssertionError("cannot read PNG %s" % path)
    rd.SetFileName(path)
    rd.Update()
    img = rd.GetOutput()
    w, h, _ = img.GetDimensions()
    rgb = vtk_to_numpy(img.GetPointData().GetScalars()).reshape(h, w, -1)[..., :3]
    return rgb.astype(np.int32)


def run(ns, status):
    import numpy as np
    from paraview import servermanager
    from paraview.simple import (LoadPlugin, GetActiveViewOrCreate, Show, ColorBy, Render,
                                 SaveScreenshot)
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from paraview.modules.vtkRemotingCore import vtkProcessModule

    plugin = os.environ.get("RTE_PLUGIN", "")
    work = os.environ.get("RTE_WORK", ".")
    baseline = os.environ.get("RTE_BASELINE", "")
    if not plugin or not os.path.exists(plugin):
        raise AssertionError("plugin not found: set RTE_PLUGIN (got %r)" % plugin)
    if not baseline:
        raise AssertionError("RTE_BASELINE is not set")
    os.makedirs(work, exist_ok=True)

    exe = os.path.basename(os.path.realpath("/proc/self/exe"))
    ptype = vtkProcessModule.GetProcessType()
    check(exe == "paraview" and ptype == vtkProcessModule.PROCESS_CLIENT,
          "running in the paraview GUI client (executable, process type)", (exe, ptype),
          ("paraview", vtkProcessModule.PROCESS_CLIENT))

    LoadPlugin(plugin, remote=False, ns=ns)
    pdm = servermanager.ProxyManager().SMProxyManager.GetProxyDefinitionManager()
    for group, name in (("sources", "RTESceneSource"), ("filters", "RTEInitialApproximation"),
                        ("filters", "RTEFCCIteration"), ("filters", "RTEVolumeRender")):
        check(pdm.HasDefinition(group, name), "proxy definition %s/%s" % (group, name),
              "present" if pdm.HasDefinition(group, name) else "missing", "present")
    functions = ("RTEScene", "RTEInitialApproximation", "RTEFCCIteration", "RTEVolumeRender")
    missing = [f for f in functions if f not in ns]
    check(not missing, "paraview.simple functions in the script's namespace",
          "missing %s" % missing if missing else "all four", "all four")
    if missing:
        raise AssertionError("the plugin's filters are not available: %s" % missing)

    # the GUI's defaults for a filter made on an applied RTE Scene: the named arrays and the
    # scene's suggested light (Plugin/ServerManager's domains)
    probe_scene = ns["RTEScene"](Scene="Cloud", Dimensions=[24, 20, 16])
    probe_scene.UpdatePipeline()  # what Apply does
    fd = servermanager.Fetch(probe_scene).GetFieldData()
    suggested = list(fd.GetArray("SuggestedLightPosition").GetTuple3(0))
    probe = ns["RTEInitialApproximation"](Input=probe_scene)
    got = (list(probe.ExtinctionArray), int(probe.UseAlbedoArray), list(probe.AlbedoArray),
           int(probe.UseAnisotropyArray), list(probe.AnisotropyArray),
           [round(v, 9) for v in probe.LightPosition], probe.LightPower)
    want = (["POINTS", "Extinction"], 1, ["POINTS", "Albedo"], 1, ["POINTS", "Anisotropy"],
            [round(v, 9) for v in suggested], fd.GetArray("SuggestedLightPower").GetValue(0))
    check(got == want, "GUI defaults on RTE Scene: named arrays used, the suggested light", got, want)
    from paraview.simple import Delete
    Delete(probe)
    Delete(probe_scene)

    w, h = RESOLUTION
    scene = ns["RTEScene"](Scene="Cloud", Dimensions=[48, 48, 24])
    init = ns["RTEInitialApproximation"](Input=scene, ExtinctionArray=["POINTS", "Extinction"],
                                         UseAlbedoArray=1, AlbedoArray=["POINTS", "Albedo"],
                                         UseAnisotropyArray=1, AnisotropyArray=["POINTS", "Anisotropy"],
                                         LightPosition=[24.0, -12.0, 16.0], LightPower=50.0)
    fcc = ns["RTEFCCIteration"](Input=init, NumberOfIterations=20, Tolerance=0.0)
    render = ns["RTEVolumeRender"](Input=fcc, ImageResolution=[w, h], Exposure=800.0)
    render.UpdatePipeline()
    img = servermanager.Fetch(render)
    iw, ih, _ = img.GetDimensions()
    check((iw, ih) == (w, h), "rendered image size", (iw, ih), (w, h))
    color = vtk_to_numpy(img.GetPointData().GetArray("Color")).reshape(ih, iw, 3).astype(np.int32)
    lit = (color > 10).mean()
    check(color.max() > 100 and lit > 0.05, "rendered image is not empty",
          "max %d, lit fraction %.2f" % (color.max(), lit), "max > 100, lit > 5%")

    # show it in the GUI's render view, pixel for pixel (as Examples/demo.py does)
    view = GetActiveViewOrCreate("RenderView")
    view.OrientationAxesVisibility = 0
    view.UseFXAA = 0  # on by default (GUI and pvbatch): it would smooth the pixels
    view.Background = [0, 0, 0]
    try:
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    display = Show(render, view)
    display.Representation = "Slice"
    ColorBy(display, ("POINTS", "Color"))
    display.MapScalars = 0
    display.SetScalarBarVisibility(view, False)
    # the first Render() of a view resets its camera (paraview.simple), so render once first
    Render(view)
    view.CameraPosition = [0.5 * (w - 1), 0.5 * (h - 1), 10.0 * max(w, h)]
    view.CameraFocalPoint = [0.5 * (w - 1), 0.5 * (h - 1), 0.0]
    view.CameraViewUp = [0, 1, 0]
    view.CameraParallelProjection = 1
    view.CameraParallelScale = 0.5 * h
    Render(view)  # the view in the GUI window shows it too
    shot = os.path.join(work, "gui_screenshot.png")
    if os.path.exists(shot):
        os.remove(shot)
    SaveScreenshot(shot, view, ImageResolution=[w, h], TransparentBackground=0)
    shot_rgb = read_png_rgb(shot)
    check(shot_rgb.shape[:2] == (h, w), "screenshot size", shot_rgb.shape[1::-1], (w, h))
    # the screenshot must show the rendered image (not an empty or differently framed view)
    sdiff = np.abs(shot_rgb - color).mean() if shot_rgb.shape == color.shape else float("inf")
    check(sdiff < 3.0, "screenshot shows the rendered image (mean abs difference)", "%.3f" % sdiff, "3.0")

    check_representation(ns)
    check_abort_button(ns)

    if not os.path.exists(baseline):
        if os.environ.get("RTE_UPDATE_BASELINE") == "1" and all(c for c, _ in CHECKS):
            import shutil
            os.makedirs(os.path.dirname(os.path.abspath(baseline)), exist_ok=True)
            shutil.copyfile(shot, baseline)
            print("wrote baseline %s (review it before committing)" % baseline)
            status["note"] = "baseline written: %s" % baseline
        else:
            check(False, "baseline exists", "missing: %s" % baseline,
                  "present (RTE_UPDATE_BASELINE=1 writes it when the other checks pass)")
            return
    base = read_png_rgb(baseline)
    if base.shape != shot_rgb.shape:
        check(False, "baseline size", base.shape[1::-1], shot_rgb.shape[1::-1])
        return
    diff = float(np.abs(shot_rgb - base).mean())
    status["diff"] = diff
    check(diff <= MAX_MEAN_DIFF, "screenshot vs baseline %s: mean absolute difference per channel "
          "(grey levels)" % os.path.basename(baseline), "%.3f" % diff, "%.1f" % MAX_MEAN_DIFF)


def check_representation(ns):
    """The RTE Volume representation in a render view of the GUI, on a pipeline made with the
    GUI's defaults only (RTE Scene at a test-sized 48 x 48 x 24, then each filter with no property
    set: the named arrays and the scene's suggested light come from the data): picked for
    FCCIteration's output, the frame at the view's camera and after two rotations equals RTE
    Volume Render's image at that camera with its defaults (max abs difference <= 1 grey level),
    and the first frame equals the committed baseline (Testing/Data/Baseline/gui_representation.png,
    mean abs difference <= MAX_MEAN_DIFF grey levels)."""
    import numpy as np
    from paraview import servermanager
    from paraview.simple import CreateView, Show, Render, SaveScreenshot, Delete, AssignViewToLayout
    from vtkmodules.util.numpy_support import vtk_to_numpy
    work = os.environ.get("RTE_WORK", ".")
    w, h = RESOLUTION
    scene = ns["RTEScene"](Dimensions=[48, 48, 24])
    scene.UpdatePipeline()  # what Apply does: the next filter's defaults come from this output
    init = ns["RTEInitialApproximation"](Input=scene)
    init.UpdatePipeline()
    fcc = ns["RTEFCCIteration"](Input=init)
    fcc.UpdatePipeline()
    view = CreateView("RenderView")
    try:
        AssignViewToLayout(view)
    except Exception:  # noqa: B902 (already in a layout)
        pass
    view.OrientationAxesVisibility = 0
    view.UseFXAA = 0
    view.Background = [0, 0, 0]
    try:
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    display = Show(fcc, view)
    display.SetRepresentationType("RTE Volume")
    view.ResetCamera()
    Render(view)
    cam = view.GetActiveCamera()
    for step, (azimuth, elevation) in enumerate([(0.0, 0.0), (35.0, 0.0), (0.0, 25.0)]):
        cam.Azimuth(azimuth)
        cam.Elevation(elevation)
        cam.OrthogonalizeViewUp()
        Render(view)
        path = os.path.join(work, "gui_representation_%d.png" % step)
        SaveScreenshot(path, view, ImageResolution=[w, h], TransparentBackground=0)
        shot = read_png_rgb(path)
        r = ns["RTEVolumeRender"](Input=fcc, CameraMode="Custom", CameraPosition=list(cam.GetPosition()),
                                  CameraFocalPoint=list(cam.GetFocalPoint()),
                                  CameraViewUp=list(cam.GetViewUp()), CameraViewAngle=cam.GetViewAngle(),
                                  ImageResolution=[w, h])
        r.UpdatePipeline()
        img = servermanager.Fetch(r)
        color = vtk_to_numpy(img.GetPointData().GetArray("Color")).reshape(h, w, 3).astype(np.int32)
        Delete(r)
        diff = int(np.abs(shot - color).max()) if shot.shape == color.shape else 10 ** 6
        lit = float((color > 10).any(axis=2).mean())
        check(diff <= 1 and lit > 0.05, "RTE Volume representation in the GUI, camera %d (azimuth %g, "
              "elevation %g): frame against RTE Volume Render at that camera (max abs difference; "
              "lit fraction %.2f)" % (step, azimuth, elevation, lit), diff, 1)
        if step == 0:
            compare_baseline(path, os.path.join(os.path.dirname(os.environ["RTE_BASELINE"]),
                                                "gui_representation.png"),
                             "RTE Volume representation, camera 0")
    Delete(display)
    Delete(view)
    for proxy in (fcc, init, scene):
        Delete(proxy)


def compare_baseline(shot, baseline, what):
    """shot against a committed baseline PNG: mean absolute difference per channel at most
    MAX_MEAN_DIFF grey levels. A missing baseline fails, or is written from this run when
    RTE_UPDATE_BASELINE=1 and every other check so far passed (review it before committing)."""
    import numpy as np
    import shutil
    if not os.path.exists(baseline):
        if os.environ.get("RTE_UPDATE_BASELINE") == "1" and all(c for c, _ in CHECKS):
            shutil.copyfile(shot, baseline)
            print("wrote baseline %s (review it before committing)" % baseline)
            return
        check(False, "%s: baseline exists" % what, "missing: %s" % baseline,
              "present (RTE_UPDATE_BASELINE=1 writes it when the other checks pass)")
        return
    a, b = read_png_rgb(shot), read_png_rgb(baseline)
    if a.shape != b.shape:
        check(False, "%s: baseline size" % what, b.shape[1::-1], a.shape[1::-1])
        return
    diff = float(np.abs(a - b).mean())
    check(diff <= MAX_MEAN_DIFF, "%s against the baseline %s: mean absolute difference per channel "
          "(grey levels)" % (what, os.path.basename(baseline)), "%.3f" % diff, "%.1f" % MAX_MEAN_DIFF)


PRESS_AFTER = 1.0    # seconds into FCCIteration when the test hook presses the abort button
ABORT_LATENCY = 1.5  # seconds from the press to the stage's return (docs/Robustness.md: within 1 s)


def check_abort_button(ns):
    """ParaView's abort button stops each running stage (Plugin/Abort/pqRTEAbortButton): the
    plugin's test hook posts a mouse press and release to the button PRESS_AFTER seconds into a
    long stage, the way a user's click arrives; it does nothing unless the plugin enabled the
    button and processes the GUI's events while the stage runs. Each stage is made long (tens of
    seconds unless stopped; TimeLimit bounds a failing FCCIteration), then made cheap to show that
    it runs again."""
    import time
    from paraview.simple import Delete
    dims = [64, 64, 48]
    nx, ny, nz = dims
    scene = ns["RTEScene"](Scene="Cloud", Dimensions=dims)
    scene.UpdatePipeline()
    light = dict(LightPosition=[0.5 * nx, -0.3 * ny, 0.6 * nz], LightPower=100.0)
    init = ns["RTEInitialApproximation"](Input=scene, **light)
    fcc = ns["RTEFCCIteration"](Input=init, NumberOfIterations=20, Tolerance=0.0)
    fcc.UpdatePipeline()
    stages = [
        ("InitialApproximation", lambda: ns["RTEInitialApproximation"](
            Input=scene, RayMarchStep=0.05,
            AdditionalLights=[0.2 * nx, 0.5 * ny, 0.5 * nz, 10.0, 0.8 * nx, 0.5 * ny, 0.5 * nz, 10.0],
            **light),
         dict(RayMarchStep=0.5, AdditionalLights=[]), nx * ny * nz),
        ("FCCIteration", lambda: ns["RTEFCCIteration"](
            Input=init, NumberOfIterations=100000, Tolerance=0.0, TimeLimit=20.0),
         dict(NumberOfIterations=5, TimeLimit=0.0), nx * ny * nz),
        ("VolumeRender", lambda: ns["RTEVolumeRender"](
            Input=fcc, ImageResolution=[1600, 1200], SampleDistance=0.02),
         dict(ImageResolution=[160, 120], SampleDistance=0.5), 160 * 120),
    ]
    for stage, make, cheap, rerun_points in stages:
        proxy = make()
        os.environ["RTE_TEST_PRESS_ABORT_AFTER"] = str(PRESS_AFTER)
        try:
            started = time.time()
            proxy.UpdatePipeline()
            seconds = time.time() - started
        finally:
            del os.environ["RTE_TEST_PRESS_ABORT_AFTER"]
        # the output of the aborted update, without updating again
        points = proxy.GetDataInformation().GetNumberOfPoints()
        check(seconds <= PRESS_AFTER + ABORT_LATENCY,
              "abort button pressed %.1f s into %s: the stage returned after (s)" % (PRESS_AFTER, stage),
              "%.2f" % seconds, "%.1f" % (PRESS_AFTER + ABORT_LATENCY))
        check(points == 0, "the aborted %s has no output (points)" % stage, points, 0)
        # the pipeline works on: the stage runs again once a property changes
        for name, value in cheap.items():
            setattr(proxy, name, value)
        proxy.UpdatePipeline()
        points = proxy.GetDataInformation().GetNumberOfPoints()
        check(points == rerun_points, "%s runs again after the abort (points)" % stage, points,
              rerun_points)
        Delete(proxy)
    for proxy in (fcc, init, scene):
        Delete(proxy)

def main(ns):
    work = os.environ.get("RTE_WORK", ".")
    status_file = os.environ.get("RTE_STATUS", os.path.join(work, "gui_status.txt"))
    status = {}
    error = None
    try:
        run(ns, status)
    except BaseException:  # noqa: B902 (anything at all must end as FAIL)
        error = traceback.format_exc()
        print(error)
    ok = error is None and CHECKS and all(c for c, _ in CHECKS)
    diff = status.get("diff")
    head = "%s mean_abs_diff=%s threshold=%.1f" % (
        "PASS" if ok else "FAIL", "%.3f" % diff if diff is not None else "none", MAX_MEAN_DIFF)
    lines = [head] + [line for _, line in CHECKS]
    if "note" in status:
        lines.append(status["note"])
    if error:
        lines.append("exception:")
        lines.append(error)
    with open(status_file, "w") as f:
        f.write("\n".join(lines) + "\n")
    print(head)
    sys.stdout.flush()
    if not ok:
        sys.exit(1)


main(globals())
