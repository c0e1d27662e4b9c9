"""Frames per second of the RTE Volume representation while orbiting (issue 17).

    xvfb-run -a pvbatch Examples/representation_benchmark.py [--plugin PATH] [--dims 128 128 64]
            [--size 600 600] [--frames 12] [--sample-distance 0.5 1.0] [--json out.json]

The demo's pipeline (RTE Scene Cloud -> Initial Approximation -> FCC Iteration, to its default
stopping test) is run once; its output is shown as "RTE Volume" in a render view of --size
pixels, and the camera orbits the volume in --frames steps of 360/frames degrees of azimuth,
one Render() each (a still frame), then the same orbit as interactive renders (what dragging the
camera does: InteractiveSubsample), for each --sample-distance. Printed and written per sample distance: the
seconds of each frame's Render() (wall, what a user waits for), the seconds the representation
spent making its image (RTELastFrameSeconds) and frames per second. Every number comes from this
run; nothing is asserted.
"""
import argparse
import json
import os
import platform
import sys
import time

from paraview.simple import *  # noqa: F401,F403

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from demo import find_plugin  # noqa: E402 (the main job's plugin lookup)

ap = argparse.ArgumentParser()
ap.add_argument("--plugin", default=None)
ap.add_argument("--dims", type=int, nargs=3, default=[128, 128, 64])
ap.add_argument("--size", type=int, nargs=2, default=[600, 600])
ap.add_argument("--frames", type=int, default=12)
ap.add_argument("--sample-distance", type=float, nargs="+", default=[0.5, 1.0])
ap.add_argument("--backend", default="Auto")
ap.add_argument("--json", default=None)
args = ap.parse_args()
LoadPlugin(find_plugin(args.plugin), remote=False, ns=globals())

scene = RTEScene(Scene="Cloud", Dimensions=args.dims)
scene.UpdatePipeline()
init = RTEInitialApproximation(Input=scene)  # the data-driven defaults (arrays, suggested light)
fcc = RTEFCCIteration(Input=init)
t = time.time()
fcc.UpdatePipeline()
solve_seconds = time.time() - t

view = CreateRenderView()
view.ViewSize = args.size
view.OrientationAxesVisibility = 0
display = Show(fcc, view)
display.SetRepresentationType("RTE Volume")
display.RTEBackend = args.backend
view.ResetCamera()
Render(view)

results = []
for sd in args.sample_distance:
    display.RTESampleDistance = sd
    Render(view)  # the first frame at this sample distance, not counted
    frames = []
    for _ in range(args.frames):
        view.GetActiveCamera().Azimuth(360.0 / args.frames)
        t = time.time()
        Render(view)
        wall = time.time() - t
        display.UpdatePropertyInformation()
        frames.append({"render_seconds": wall,
                       "image_seconds": display.GetProperty("RTELastFrameSeconds").GetData()})
    # the same orbit as interactive renders (the camera being dragged: InteractiveSubsample)
    interactive = []
    for _ in range(args.frames):
        view.GetActiveCamera().Azimuth(360.0 / args.frames)
        t = time.time()
        view.SMProxy.InteractiveRender()
        interactive.append(time.time() - t)
    mean = sum(f["render_seconds"] for f in frames) / len(frames)
    mean_image = sum(f["image_seconds"] for f in frames) / len(frames)
    mean_interactive = sum(interactive) / len(interactive)
    results.append({"sample_distance": sd, "frames": frames, "mean_render_seconds": mean,
                    "mean_image_seconds": mean_image, "frames_per_second": 1.0 / mean,
                    "interactive_render_seconds": interactive,
                    "interactive_subsample": display.RTEInteractiveSubsample,
                    "interactive_frames_per_second": 1.0 / mean_interactive})
    print("sample distance %.2f: %d still frames, %.3f s per frame (image %.3f s), %.2f frames/s; "
          "interactive (1/%d of the pixels each way) %.3f s, %.2f frames/s"
          % (sd, len(frames), mean, mean_image, 1.0 / mean, display.RTEInteractiveSubsample,
             mean_interactive, 1.0 / mean_interactive))

info = {
    "machine": platform.node(), "processor": platform.processor() or platform.machine(),
    "cpus": os.cpu_count(), "dims": args.dims, "size": args.size, "backend": args.backend,
    "fcc_seconds": solve_seconds, "results": results,
    "date": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
}
print(json.dumps({k: v for k, v in info.items() if k != "results"}))
if args.json:
    with open(args.json, "w") as f:
        json.dump(info, f, indent=1)
    print("wrote", args.json)
