"""Reference.MitsubaImages: RTE Volume Render's image against an independent path tracer,
Mitsuba 3 (volpath), on the scenes of Testing/Reference/image_scenes.py: a sphere lit from
outside at g = 0 and g = 0.6, a cube lit through a face, and RTE Scene's cloud; same medium
(read from the reference file, so both sides see the same point values), light and camera. The references
(Testing/Data/Mitsuba/*.npz) were made by Testing/Reference/mitsuba_images.py; they share no
code with this project (Mitsuba's own delta tracking, phase sampling, next-event estimation).

Measured (relative L2 over the image, printed next to its bound): the single-scattering image
(IncludeMediaTerm off, against Mitsuba at max_depth 2) checks the direct term, the ray march and
the render; the full image (the pipeline's defaults: InitialApproximation, FCCIteration,
VolumeRender) checks the media term too. The issue's target for the full image is 3 %; it is
not met on the spheres and the cloud, so the bounds below are regression bounds over the errors
measured on 2026-12-18 (docs/Accuracy.md, "Images against Mitsuba 3"), and the test prints
whether the target is met. The references' own noise (two renders of half the samples each)
is part of each measured error.
This project's pixel is the ray through its centre, Mitsuba's the average over the pixel: the
check renders SUPERSAMPLE^2 rays per pixel and averages them.
sphere_inside has the light inside the medium: its glow is singular (1/r^2 at the light), so
the few pixels around the light weigh heavily in the image's L2 and depend on how each
renderer integrates the singularity over a pixel. For it the check also measures the image
without the 7 x 7 pixels around the light (the brightest pixel of Mitsuba's single-scatter
image), where the lattice's ray effects around the light would show. Its full-image reference
is noisier than the others (5.5 % at 131072 samples per pixel, 5.9 % at 16384: the noise does not
fall with the samples, the mark of a heavy-tailed estimator: next-event estimation towards a
point light from scattering vertices near it has unbounded variance, 1/r^2), so its full-image
bounds are loose regression bounds over that noise, not accuracy figures; its single-scatter
image (1.8 % noise) is the accurate check there.
"""
import json
import os

import numpy as np
from paraview import servermanager
from paraview.simple import *  # noqa: F401,F403

import rtetest
import mitsuba_render
from mitsuba_render import medium_source, relative_l2

TARGET = 0.03  # the target for the full image
NOISE = 0.025  # the references' own noise must stay below this (relative L2 of the mean)
# scene: (single-scattering bound, full-image bound), about 1.2x the errors measured on
# 2026-12-18 (VM, CPU backend; docs/accuracy/mitsuba_images.json)
BOUNDS = {"sphere_g0": (0.025, 0.10), "sphere_g06": (0.025, 0.09), "cube_g0": (0.020, 0.075),
          "cloud": (0.015, 0.11), "sphere_inside": (0.11, 0.10)}
# scenes with the light inside the medium: (single, full) bounds without the light's 7 x 7 pixels,
# about 1.25x the errors measured on 2026-12-22 (single at the reference's own noise, 1.8 %)
AWAY_BOUNDS = {"sphere_inside": (0.025, 0.09)}
# the references' own noise limit per image where it is not NOISE: sphere_inside's full image
NOISE_FULL = {"sphere_inside": 0.06}
AWAY = 3  # pixels each side of the light's pixel left out


def away_from_light(image, reference, light_pixel):
    keep = np.ones(reference.shape, bool)
    iy, ix = light_pixel
    keep[max(0, iy - AWAY):iy + AWAY + 1, max(0, ix - AWAY):ix + AWAY + 1] = False
    return relative_l2(image[keep], reference[keep])


def extra(ap):
    ap.add_argument("--scenes", default="sphere_g0,sphere_g06,cube_g0,cloud,sphere_inside")
    ap.add_argument("--backend", type=int, default=0, help="the filters' Backend (0 Auto, 1 CPU, 2 OpenCL, 3 CUDA)")
    ap.add_argument("--json", default="mitsuba_images.json", help="results, in --work")


args = rtetest.parse_args(extra)
rtetest.load_plugin(args.plugin, globals())


backends = set()  # what each stage ran on (printed)


def render(solution, ref, include_media):
    return mitsuba_render.render(RTEVolumeRender, solution, ref, include_media, args.backend, backends)


results = {}
for name in args.scenes.split(","):
    ref = dict(np.load(os.path.join(args.data, "Mitsuba", name + ".npz")))
    meta = json.loads(str(ref["meta"]))
    src = medium_source(ref)
    init = RTEInitialApproximation(Input=src, ExtinctionArray=["POINTS", "Extinction"], UseAlbedoArray=1,
                                   AlbedoArray=["POINTS", "Albedo"], UseAnisotropyArray=1,
                                   AnisotropyArray=["POINTS", "Anisotropy"],
                                   LightPosition=[float(v) for v in ref["light"]], LightPower=float(ref["power"]),
                                   Backend=args.backend)
    fcc = RTEFCCIteration(Input=init, Backend=args.backend)
    single = render(init, ref, 0)
    full = render(fcc, ref, 1)
    solution = servermanager.Fetch(fcc).GetFieldData()
    backends.update(solution.GetAbstractArray(k).GetValue(0) for k in ("InitialApproximationBackend", "FCCIterationBackend"))
    m_single, m_full = ref["single"].astype(float), ref["full"].astype(float)  # Mitsuba's
    e_single = relative_l2(single, m_single)
    e_full = relative_l2(full, m_full)
    power_ratio = float(full.sum() / m_full.sum())
    # the multiply scattered part: the full image less single scattering, on both sides
    multiple_ratio = float((full.sum() - single.sum()) / (m_full.sum() - m_single.sum()))
    b_single, b_full = BOUNDS[name]
    print("%s: Mitsuba %s spp (noise %.4f full, %.4f single); image power, ours / Mitsuba: %.4f (single "
          "scattering %.4f, the multiply scattered part %.4f)" % (
              name, meta["spp"], meta["noise_full"], meta["noise_single"], power_ratio,
              float(single.sum() / m_single.sum()), multiple_ratio))
    noise_full = NOISE_FULL.get(name, NOISE)
    rtetest.check(meta["noise_full"] < noise_full and meta["noise_single"] < NOISE,
                  "%s: the references' own noise (relative L2 of the mean; full, single)" % name,
                  "%.4f, %.4f" % (meta["noise_full"], meta["noise_single"]), "< %.3f, < %.3f" % (noise_full, NOISE))
    rtetest.check(e_single <= b_single, "%s: single scattering against Mitsuba (max_depth 2), relative L2" % name,
                  "%.4f" % e_single, "%.3f" % b_single)
    rtetest.check(e_full <= b_full, "%s: full image against Mitsuba (volpath), relative L2 (the issue's target %.2f: %s)" % (
        name, TARGET, "met" if e_full <= TARGET else "not met"), "%.4f" % e_full, "%.3f" % b_full)
    away = {}
    if name in AWAY_BOUNDS:
        light_pixel = np.unravel_index(int(np.argmax(m_single)), m_single.shape)
        away = {"single_away": away_from_light(single, m_single, light_pixel),
                "full_away": away_from_light(full, m_full, light_pixel)}
        for key, bound in zip(("single_away", "full_away"), AWAY_BOUNDS[name]):
            rtetest.check(away[key] <= bound, "%s: %s image against Mitsuba without the %d x %d pixels around "
                          "the light (pixel %d, %d), relative L2" % (name, key.split("_")[0], 2 * AWAY + 1,
                                                                     2 * AWAY + 1, light_pixel[1], light_pixel[0]),
                          "%.4f" % away[key], "%.3f" % bound)
    np.savez_compressed(os.path.join(args.work, "mitsuba_images_%s_backend%d.npz" % (name, args.backend)),
                        single=single, full=full, mitsuba_single=m_single, mitsuba_full=m_full)
    results[name] = {"single": e_single, "full": e_full, "power_ratio": power_ratio,
                     "multiple_ratio": multiple_ratio,
                     "mitsuba_noise_full": meta["noise_full"], "mitsuba_noise_single": meta["noise_single"]}
    results[name].update(away)
    for p in (fcc, init, src):
        Delete(p)

print("backends: %s" % "; ".join(sorted(backends)))
rtetest.check(args.backend != 2 or all("OpenCL" in b for b in backends), "every stage ran on the backend asked for",
              "; ".join(sorted(backends)), "OpenCL" if args.backend == 2 else "any")
with open(os.path.join(args.work, args.json), "w") as f:
    json.dump(results, f, indent=1)
rtetest.finish()
