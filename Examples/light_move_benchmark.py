"""Interactive light moves (issue 15): the time from a moved light to the updated image.

    pvbatch Examples/light_move_benchmark.py [--plugin PATH] [--dims 64 64 32] [--moves 4]
            [--step 3] [--json out.json]

The demo's pipeline (RTE Scene Cloud -> Initial Approximation -> FCC Iteration -> Volume
Render) is converged once; then the light moves `--moves` times by `--step` grid spacings along
x, as a pvbatch loop or the GUI's light widget would, and each move updates the image. Each move
is timed twice, in the same run, on two FCC Iteration filters fed by the same Initial
Approximation:
  - warm: StartFrom Auto (the default), which starts from the previous solution when the input
    changed on the same lattice;
  - cold: StartFrom "Initial approximation" (the input's media term).
Printed and written per move: the seconds of each stage (InitialApproximation, FCCIteration,
VolumeRender), the iterations, where the iteration started, and the relative L2 difference of
the two TotalFluence fields (both stop at the same relative residual, so they differ by about
the tolerance). Every number comes from this run; nothing is asserted.
"""
import argparse
import json
import os
import platform
import sys
import time

import numpy as np
from paraview.simple import *  # noqa: F401,F403
from paraview import servermanager
from vtkmodules.util.numpy_support import vtk_to_numpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from demo import find_plugin  # noqa: E402 (the main job's plugin lookup)


def field(proxy, name):
    a = proxy.GetDataInformation().GetFieldDataInformation().GetArrayInformation(name)
    return a.GetComponentRange(0)[0] if a else float("nan")


def started(proxy):
    return servermanager.Fetch(proxy).GetFieldData().GetAbstractArray("StartedFrom").GetValue(0)


def fluence(proxy):
    return vtk_to_numpy(servermanager.Fetch(proxy).GetPointData().GetArray("TotalFluence")).astype(np.float64)


def timed(proxy):
    t = time.perf_counter()
    proxy.UpdatePipeline()
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plugin")
    ap.add_argument("--dims", type=int, nargs=3, default=[64, 64, 32])
    ap.add_argument("--moves", type=int, default=4)
    ap.add_argument("--step", type=float, default=3.0, help="grid spacings per move")
    ap.add_argument("--tolerance", type=float, default=1e-4)
    ap.add_argument("--resolution", type=int, nargs=2, default=[300, 300])
    ap.add_argument("--backend", default="Auto", choices=["Auto", "CPU", "OpenCL", "CUDA"])
    ap.add_argument("--json")
    args = ap.parse_args()
    plugin = find_plugin(args.plugin)
    if not plugin:
        sys.exit("RadiativeTransfer plugin not found: build it (see README) or pass --plugin")
    LoadPlugin(plugin, remote=False, ns=globals())

    scene = RTEScene(Scene="Cloud", Dimensions=args.dims)
    fd = servermanager.Fetch(scene).GetFieldData()
    light = list(fd.GetArray("SuggestedLightPosition").GetTuple3(0))
    power = fd.GetArray("SuggestedLightPower").GetValue(0)
    spacing = servermanager.Fetch(scene).GetSpacing()[0]
    init = RTEInitialApproximation(Input=scene, ExtinctionArray=["POINTS", "Extinction"],
                                   UseAlbedoArray=1, AlbedoArray=["POINTS", "Albedo"],
                                   UseAnisotropyArray=1, AnisotropyArray=["POINTS", "Anisotropy"],
                                   LightPosition=light, LightPower=power, Backend=args.backend)
    fccs = {
        "warm": RTEFCCIteration(Input=init, NumberOfIterations=5000, Tolerance=args.tolerance,
                                StartFrom="Auto", Backend=args.backend),
        "cold": RTEFCCIteration(Input=init, NumberOfIterations=5000, Tolerance=args.tolerance,
                                StartFrom="Initial approximation", Backend=args.backend),
    }
    renders = {k: RTEVolumeRender(Input=f, ImageResolution=args.resolution, Backend=args.backend)
               for k, f in fccs.items()}
    # the first solve (both cold)
    timed(init)
    for k in fccs:
        timed(fccs[k])
        timed(renders[k])
    backend = servermanager.Fetch(fccs["warm"]).GetFieldData().GetAbstractArray("FCCIterationBackend").GetValue(0)
    moves = []
    print("%-5s %-5s %10s %10s %10s %10s %6s %-22s" % ("move", "start", "init s", "fcc s", "render s",
                                                       "total s", "its", "started from"))
    for m in range(1, args.moves + 1):
        light[0] += args.step * spacing
        init.LightPosition = light
        t_init = timed(init)
        row = {"move": m, "light": list(light), "initial_approximation_s": t_init}
        for k in ("warm", "cold"):
            t_fcc = timed(fccs[k])
            t_render = timed(renders[k])
            its = int(field(fccs[k], "IterationsThisRun"))
            row[k] = {"fcc_s": t_fcc, "render_s": t_render, "iterations": its,
                      "started_from": started(fccs[k]), "total_s": t_init + t_fcc + t_render}
            print("%-5d %-5s %10.3f %10.3f %10.3f %10.3f %6d %-22s" % (
                m, k, t_init, t_fcc, t_render, t_init + t_fcc + t_render, its, started(fccs[k])))
        a, b = fluence(fccs["warm"]), fluence(fccs["cold"])
        row["warm_vs_cold_relative_l2"] = float(np.linalg.norm(a - b) / np.linalg.norm(b))
        moves.append(row)
    warm = sum(r["warm"]["iterations"] for r in moves)
    cold = sum(r["cold"]["iterations"] for r in moves)
    print("iterations over %d moves: warm %d, cold %d (ratio %.2f); backend %s"
          % (args.moves, warm, cold, warm / max(cold, 1), backend))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"host": platform.node(), "backend": backend, "dims": args.dims,
                       "tolerance": args.tolerance, "step_spacings": args.step,
                       "resolution": args.resolution, "moves": moves}, f, indent=1)
        print("wrote %s" % args.json)


if __name__ == "__main__":
    main()
