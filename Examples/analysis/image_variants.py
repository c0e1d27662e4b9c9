"""RTE Volume Render's full image against Mitsuba 3 for three ways of computing the media term
(issue 13): the pipeline's defaults, TransportCorrection On, and the diffusion solve alone
(FCCIteration NumberOfIterations = 0). Not a test: the figures docs/Accuracy.md quotes, written
to --json. Runs in pvbatch, with Reference.MitsubaImages' helpers (Testing/Python/mitsuba_render.py):
  pvbatch Examples/analysis/image_variants.py --plugin build/lib/paraview-5.11/plugins/RadiativeTransfer/RadiativeTransfer.so \
      --work /tmp/iv --json docs/accuracy/image_variants.json
"""
import sys as _sys
import os as _os
_sys.path.insert(0, _os.path.join(_os.path.dirname(_os.path.abspath(__file__)), "..", "..", "Testing", "Python"))

import json
import os

import numpy as np
from paraview.simple import *  # noqa: F401,F403

import rtetest
import mitsuba_render
from mitsuba_render import medium_source, relative_l2


def extra(ap):
    ap.add_argument("--scenes", default="sphere_g0,sphere_g06,cube_g0,cloud")
    ap.add_argument("--backend", type=int, default=0, help="the filters' Backend (0 Auto, 1 CPU, 2 OpenCL, 3 CUDA)")
    ap.add_argument("--json", default="image_variants.json", help="results (a path)")


args = rtetest.parse_args(extra)
rtetest.load_plugin(args.plugin, globals())

backends = set()
VARIANTS = (("defaults", {}, {}), ("TransportCorrection On", {"TransportCorrection": "On"}, {}),
            ("diffusion solve alone", {}, {"NumberOfIterations": 0}))
results = {}
for name in args.scenes.split(","):
    ref = dict(np.load(os.path.join(args.data, "Mitsuba", name + ".npz")))
    m_full = ref["full"].astype(float)
    results[name] = {}
    for label, ia_kw, fcc_kw in VARIANTS:
        src = medium_source(ref)
        init = RTEInitialApproximation(Input=src, ExtinctionArray=["POINTS", "Extinction"], UseAlbedoArray=1,
                                       AlbedoArray=["POINTS", "Albedo"], UseAnisotropyArray=1,
                                       AnisotropyArray=["POINTS", "Anisotropy"],
                                       LightPosition=[float(v) for v in ref["light"]],
                                       LightPower=float(ref["power"]), Backend=args.backend, **ia_kw)
        fcc = RTEFCCIteration(Input=init, Backend=args.backend, **fcc_kw)
        full = mitsuba_render.render(RTEVolumeRender, fcc, ref, 1, args.backend, backends)
        e = relative_l2(full, m_full)
        results[name][label] = {"full": e, "power_ratio": float(full.sum() / m_full.sum())}
        print("%-10s %-24s full image relative L2 %.4f, power ours / Mitsuba %.4f" % (
            name, label, e, full.sum() / m_full.sum()), flush=True)
        for p in (fcc, init, src):
            Delete(p)
with open(args.json, "w") as f:
    json.dump({"backend": sorted(backends), "scenes": results}, f, indent=1)
