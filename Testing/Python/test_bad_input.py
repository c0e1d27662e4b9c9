"""Bad input through pvbatch, one group at a time (--group): every case must fail with a clear
error naming the array or property and the value, give no output, and leave the session
working (a good pipeline run after the errors still succeeds). Also: a requested backend that
is not available gives a warning and falls back. See bad_input_cases.py."""
import os
import sys

from paraview.simple import *  # noqa: F401,F403
import rtetest
import bad_input_cases


def extra(ap):
    ap.add_argument("--group", required=True)


args = rtetest.parse_args(extra)
rtetest.load_plugin(args.plugin, globals())
ns = globals()
run_captured = rtetest.run_captured
if args.group == "resources":
    os.environ["RTE_MAX_MEMORY"] = "1e6"

for group, name, build, expected in bad_input_cases.CASES:
    if group != args.group:
        continue
    def make():
        p = build(ns)
        p.UpdatePipeline()
        return p
    proxy, text = run_captured(make)
    points = proxy.GetDataInformation().GetNumberOfPoints()
    missing = [e for e in expected if e not in text]
    shown = next((l for l in text.splitlines() if ("vtkRTE" in l or "required" in l) and "ERR" in l),
                 text.strip()[:200])
    rtetest.check(not missing and "ERR" in text, "%s: the error names it" % name,
                  shown[shown.find("ERR"):][:260] if "ERR" in shown else shown, "contains %s" % expected)
    rtetest.check(points == 0, "%s: no output" % name, points, 0)
    Delete(proxy)
    if args.group == "resources":
        os.environ["RTE_MAX_MEMORY"] = "1e6"  # a case may have set its own

if args.group == "resources":
    os.environ.pop("RTE_MAX_MEMORY")
    # a backend that is not there: a warning naming it, and the CPU or OpenCL takes over
    def make_cuda():
        scene = RTEScene(Dimensions=[12, 12, 8])
        p = RTEInitialApproximation(Input=scene, ExtinctionArray=["POINTS", "Extinction"],
                                    LightPosition=[6.0, 6.0, 4.0], Backend="CUDA")
        p.UpdatePipeline()
        return p
    init, text = run_captured(make_cuda)
    used = rtetest.fetch(init).GetFieldData().GetAbstractArray("InitialApproximationBackend").GetValue(0)
    from paraview import servermanager  # noqa: F401
    if "CUDA" in used:
        print("a CUDA device is available here: the fallback case does not apply")
    else:
        rtetest.check("requested backend CUDA is not available" in text and "falling back" in text,
                      "unavailable backend: warning", text.strip().splitlines()[0][:200] if text else "", "warning")
        rtetest.check(init.GetDataInformation().GetNumberOfPoints() > 0, "unavailable backend: falls back and runs",
                      used, "a result")

if args.group == "values":
    # VTK runs a failed filter again whenever its unchanged output is asked for (UpdatePipeline,
    # Fetch, a representation, the data information: in the GUI one Apply printed the error
    # three times): the message comes once per change of the filter or its input, however often
    # it is asked
    def ask_often(proxy, times):
        def fn():
            proxy.UpdatePipeline()
            for _ in range(times):
                rtetest.fetch(proxy)
        return run_captured(fn)[1]
    scene = RTEScene(Dimensions=[12, 12, 8])
    init = RTEInitialApproximation(Input=scene, ExtinctionArray=["POINTS", "Extinction"],
                                   LightPosition=[6.0, 6.0, 4.0], Albedo=1.5)
    text = ask_often(init, 3)
    requests = text.count("returned failure")
    rtetest.check(requests >= 3, "repeated requests of a failed filter: VTK runs it again", requests, ">= 3")
    rtetest.check(text.count("Albedo is 1.5") == 1, "an unchanged failure asked %d times: reported once" % requests,
                  text.count("Albedo is 1.5"), 1)
    init.Albedo = 2.0
    text = ask_often(init, 2)
    rtetest.check(text.count("Albedo is 2") == 1, "a changed property: its new error, once", text.count("Albedo is 2"), 1)
    init.Albedo = 1.5
    text = ask_often(init, 1)
    rtetest.check(text.count("Albedo is 1.5") == 1, "back to the first value: reported again", text.count("Albedo is 1.5"), 1)
    scene.Dimensions = [12, 12, 9]
    text = ask_often(init, 1)
    rtetest.check(text.count("Albedo is 1.5") == 1, "the input changed: reported again", text.count("Albedo is 1.5"), 1)
    Delete(init)
    Delete(scene)

# the session still works
scene = RTEScene(Dimensions=[12, 12, 8])
init = RTEInitialApproximation(Input=scene, ExtinctionArray=["POINTS", "Extinction"], LightPosition=[6.0, 6.0, 4.0])
fcc = RTEFCCIteration(Input=init, NumberOfIterations=5)
fcc.UpdatePipeline()
rtetest.check(fcc.GetDataInformation().GetNumberOfPoints() == 12 * 12 * 8, "a good pipeline after the errors",
              fcc.GetDataInformation().GetNumberOfPoints(), 12 * 12 * 8)
rtetest.finish()
