"""RTE Volume Render's full image against Mitsuba 3 for three ways of computing the media term
(issue 13): the pipeline's defaults, TransportCorrection On, and the diffusion solve alone
(FCCIteration NumberOfIterations = 0). Not a test: the figures docs/Accuracy.md quotes, written
to --json. Runs in pvbatch like Testing/Python/test_mitsuba_images.py, whose helpers it uses:
  pvbatch Examples/analysis/image_variants.py --plugin build/lib/paraview-5.11/plugins/RadiativeTransfer/RadiativeTransfer.so \
      --work /tmp/iv --json docs/accuracy/image_variants.json
"""
import sys as _sys
import os as _os
_sys.path.insert(0, _os.path.join(_os.path.dirname(_os.path.abspath(__file__)), "..", "..", "Testing", "Python"))

import json
import os

import numpy as np
from paraview import servermanager
from paraview.simple import *  # noqa: F401,F403
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData

import rtetest

SUPERSAMPLE = 3
TARGET = 0.03  # the target for the full image
NOISE = 0.025  # the references' own noise must stay below this (relative L2 of the mean)
# scene: (single-scattering bound, full-image bound), about 1.2x the errors measured on
# 2026-12-18 (VM, CPU backend; docs/accuracy/mitsuba_images.json)
BOUNDS = {"sphere_g0": (0.025, 0.10), "sphere_g06": (0.025, 0.09), "cube_g0": (0.020, 0.075),
          "cloud": (0.015, 0.11)}


def extra(ap):
    ap.add_argument("--scenes", default="sphere_g0,sphere_g06,cube_g0,cloud")
    ap.add_argument("--backend", type=int, default=0, help="the filters' Backend (0 Auto, 1 CPU, 2 OpenCL, 3 CUDA)")
    ap.add_argument("--json", default="image_variants.json", help="results (a path)")


args = rtetest.parse_args(extra)
rtetest.load_plugin(args.plugin, globals())


def medium_source(ref):
    st = ref["sigma_t"]
    nz, ny, nx = st.shape
    img = vtkImageData()
    img.SetDimensions(nx, ny, nz)
    img.SetSpacing(*[float(v) for v in ref["spacing"]])
    img.SetOrigin(*[float(v) for v in ref["origin"]])
    for name, key in (("Extinction", "sigma_t"), ("Albedo", "albedo"), ("Anisotropy", "anisotropy")):
        a = numpy_to_vtk(np.ascontiguousarray(ref[key], dtype=np.float32).ravel(), deep=1)
        a.SetName(name)
        img.GetPointData().AddArray(a)
    src = TrivialProducer()
    src.GetClientSideObject().SetOutput(img)
    return src


def render(solution, ref, include_media):
    w, h = (int(v) for v in ref["full"].shape[::-1])
    r = RTEVolumeRender(Input=solution, CameraMode="Custom", CameraPosition=[float(v) for v in ref["eye"]],
                        CameraFocalPoint=[float(v) for v in ref["target"]],
                        CameraViewUp=[float(v) for v in ref["up"]], CameraViewAngle=float(ref["fov"]),
                        ImageResolution=[SUPERSAMPLE * w, SUPERSAMPLE * h], IncludeMediaTerm=include_media,
                        Backend=args.backend)
    img = servermanager.Fetch(r)
    Delete(r)
    backends.add(img.GetFieldData().GetAbstractArray("VolumeRenderBackend").GetValue(0))
    rad = vtk_to_numpy(img.GetPointData().GetArray("Radiance")).astype(float)
    rad = rad.reshape(SUPERSAMPLE * h, SUPERSAMPLE * w)
    return rad.reshape(h, SUPERSAMPLE, w, SUPERSAMPLE).mean(axis=(1, 3))


def relative_l2(image, reference):
    return float(np.sqrt(np.sum((image - reference) ** 2) / np.sum(reference ** 2)))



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
        full = render(fcc, ref, 1)
        e = relative_l2(full, m_full)
        results[name][label] = {"full": e, "power_ratio": float(full.sum() / m_full.sum())}
        print("%-10s %-24s full image relative L2 %.4f, power ours / Mitsuba %.4f" % (
            name, label, e, full.sum() / m_full.sum()), flush=True)
        for p in (fcc, init, src):
            Delete(p)
with open(args.json, "w") as f:
    json.dump({"backend": sorted(backends), "scenes": results}, f, indent=1)
