"""pvpython client for test_pvserver.py: connect to a running pvserver, run the pipeline on the
server (distributed over its ranks), check the result, then send bad input and check that the
server reports the error and still answers.

    pvpython pvserver_client.py --port P --plugin PLUGIN --expect-ranks N
"""
import argparse
import sys

from paraview import servermanager
from paraview.simple import *  # noqa: F401,F403

ap = argparse.ArgumentParser()
ap.add_argument("--port", type=int, required=True)
ap.add_argument("--plugin", required=True)
ap.add_argument("--expect-ranks", type=int, default=2)
ap.add_argument("--fault", default=None,
                help="the server runs with RTE_FAULT_INJECTION set to this: FCCIteration must fail "
                     "(no output), and the server must answer a run too short to reach the fault")
args = ap.parse_args()
from checks import check, finish  # noqa: E402


Connect("localhost", args.port)
# on both sides, as the README says: the server runs the filters, the client holds the
# server-manager domains that take the defaults from the data
LoadPlugin(args.plugin, remote=True, ns=globals())
LoadPlugin(args.plugin, remote=False, ns=globals())
ranks = servermanager.ActiveConnection.GetNumberOfDataPartitions()
check(ranks == args.expect_ranks, "server ranks", ranks, args.expect_ranks)

if args.fault:
    scene = RTEScene(Scene="Cloud", Dimensions=[20, 20, 16])
    init = RTEInitialApproximation(Input=scene, ExtinctionArray=["POINTS", "Extinction"],
                                   LightPosition=[8.0, -6.0, 11.0], LightPower=40.0, Backend="CPU")
    for period in (1, 4):
        fcc = RTEFCCIteration(Input=init, NumberOfIterations=40, Tolerance=0.0, HaloExchangePeriod=period,
                              Backend="CPU")
        fcc.UpdatePipeline()
        n = fcc.GetDataInformation().GetNumberOfPoints()
        check(n == 0, "K %d with RTE_FAULT_INJECTION=%s on the server: no output" % (period, args.fault), n, 0)
        Delete(fcc)
    # 1 iteration: 2 WriteLayer calls on the last rank, fewer than the fault's 3
    again = RTEFCCIteration(Input=init, NumberOfIterations=1, Tolerance=0.0, Backend="CPU")
    again.UpdatePipeline()
    n = again.GetDataInformation().GetNumberOfPoints()
    check(n > 0, "server still answers after the injected faults", n, "> 0")
    Disconnect()
    finish()
    sys.exit(0)

# the data-driven defaults in a client/server session
probe_scene = RTEScene(Scene="Cloud", Dimensions=[20, 20, 16])
probe_scene.UpdatePipeline()
probe = RTEInitialApproximation(Input=probe_scene)
got = (list(probe.ExtinctionArray), int(probe.UseAlbedoArray), list(probe.AlbedoArray), probe.LightPower)
check(got == (["POINTS", "Extinction"], 1, ["POINTS", "Albedo"], 1000.0),
      "defaults from the data through pvserver (named arrays, suggested power)", got,
      (["POINTS", "Extinction"], 1, ["POINTS", "Albedo"], 1000.0))
Delete(probe)
Delete(probe_scene)

scene = RTEScene(Scene="Cloud", Dimensions=[20, 20, 16])
init = RTEInitialApproximation(Input=scene, ExtinctionArray=["POINTS", "Extinction"],
                               UseAlbedoArray=1, AlbedoArray=["POINTS", "Albedo"],
                               LightPosition=[8.0, -6.0, 11.0], LightPower=40.0, Backend="CPU")
fcc = RTEFCCIteration(Input=init, NumberOfIterations=40, Tolerance=0.0, Backend="CPU")
fcc.UpdatePipeline()
info = fcc.GetDataInformation()
check(info.GetNumberOfPoints() >= 20 * 20 * 16, "solution points over all ranks (with shared layers)",
      info.GetNumberOfPoints(), ">= %d" % (20 * 20 * 16))
fd = info.GetFieldDataInformation()
iters = fd.GetArrayInformation("IterationsRun").GetComponentRange(0)[0]
nr = fd.GetArrayInformation("NumberOfRanks").GetComponentRange(0)[0]
check(iters == 40 and nr == args.expect_ranks, "iterations and ranks of the run", (iters, nr), (40, args.expect_ranks))
rng = fcc.PointData["TotalFluence"].GetRange()
check(rng[0] >= 0 and rng[1] > 0, "total fluence range", rng, "[>= 0, > 0]")

# the whole volume on the client (Examples/rte_fetch.py): Fetch alone gives rank 0's slab
import os  # noqa: E402
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "Examples"))
from rte_fetch import fetch_volume  # noqa: E402
slab0 = servermanager.Fetch(fcc)
check(slab0.GetNumberOfPoints() < 20 * 20 * 16, "Fetch alone: rank 0's slab only (ParaView's behaviour)",
      slab0.GetNumberOfPoints(), "< %d" % (20 * 20 * 16))
whole = fetch_volume(fcc, ["TotalFluence"])
check(whole.GetDimensions() == (20, 20, 16), "fetch_volume: the whole extent, every point once",
      whole.GetDimensions(), (20, 20, 16))
from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: E402
tf = vtk_to_numpy(whole.GetPointData().GetArray("TotalFluence"))
lo, hi = rng
check(abs(float(tf.min()) - lo) <= 1e-7 * hi and abs(float(tf.max()) - hi) <= 1e-7 * hi,
      "fetch_volume: TotalFluence range equals the distributed solution's", (float(tf.min()), float(tf.max())), rng)

render = RTEVolumeRender(Input=fcc, ImageResolution=[64, 48], Backend="CPU")
img = servermanager.Fetch(render)
dims = img.GetDimensions()
check(tuple(dims[:2]) == (64, 48), "composited image on the client", dims, (64, 48, 1))
rad = img.GetPointData().GetArray("Radiance").GetRange()
check(rad[1] > 0, "image not empty", rad, "max > 0")

# bad input (every case of bad_input_cases.py but the memory limit, which needs the server's
# environment): no output, and the server keeps serving; test_pvserver.py checks the server's
# log for the messages
import bad_input_cases  # noqa: E402
ns = globals()
for group, name, build, expected in bad_input_cases.CASES:
    if group == "resources":
        continue
    bad = build(ns)
    bad.UpdatePipeline()
    check(bad.GetDataInformation().GetNumberOfPoints() == 0, "bad input (%s) gives no output" % name,
          bad.GetDataInformation().GetNumberOfPoints(), 0)
    Delete(bad)
again = RTEFCCIteration(Input=init, NumberOfIterations=5, Tolerance=0.0, Backend="CPU")
again.UpdatePipeline()
check(again.GetDataInformation().GetNumberOfPoints() > 0, "server still answers after the error",
      again.GetDataInformation().GetNumberOfPoints(), "> 0")
Disconnect()
finish()
