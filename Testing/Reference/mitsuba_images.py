"""Render the image reference scenes (image_scenes.py) with Mitsuba 3 and write
OUTDIR/<name>.npz for Testing/Python/test_mitsuba_images.py.

Needs a Python with `mitsuba` (3.9.1 from PyPI) and numpy; not run by CI (the references are
committed). The `scalar_rgb` variant runs on a CPU (`llvm_ad_*` needs LLVM >= 16; Debian 12
has 15). For each scene, two images:
  * `full`: volpath, unlimited depth (every order of scattering);
  * `single`: volpath, max_depth 2 (the light scattered once, next-event estimation);
each the mean of two renders with different seeds, whose difference gives the noise:
`noise_*` = ||a - b|| / (2 ||mean||), the relative L2 error of the mean.

  python mitsuba_images.py OUTDIR [--spp 4096] [--scenes sphere_g0,...] [--cloud cloud_medium.npz]

The medium: a cube shape with a null BSDF whose interior is a `heterogeneous` medium; sigma_t
(and the albedo) a trilinear `gridvolume` whose unit cube is mapped onto the lattice's box
(point values at the cell centres = this project's lattice points); an `hg` phase function;
the light a `point` emitter of intensity P / (4 pi).
"""
import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import image_scenes as isc  # noqa: E402


def mitsuba_scene(mi, s, max_depth, spp, seed):
    T = mi.ScalarTransform4f
    lo, hi = isc.box(s)
    size = hi - lo
    centre = 0.5 * (lo + hi)
    g = np.unique(s["anisotropy"])
    if g.size != 1:
        raise ValueError("Mitsuba's hg phase takes one g; the scene's anisotropy varies")
    grid_to_world = T().translate(mi.ScalarPoint3f(*lo)).scale(mi.ScalarPoint3f(*size))

    def grid(a):
        return {"type": "gridvolume", "data": mi.TensorXf(np.ascontiguousarray(a[..., None], dtype=np.float32)),
                "to_world": grid_to_world, "filter_type": "trilinear"}

    albedo = s["albedo"]
    medium = {"type": "heterogeneous", "sigma_t": grid(s["sigma_t"]),
              "albedo": grid(albedo) if np.ptp(albedo) > 0 else float(albedo.flat[0]),
              "phase": {"type": "hg", "g": float(g[0])}, "scale": 1.0}
    intensity = float(s["power"]) / (4.0 * np.pi)
    return {
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": max_depth},
        "sensor": {
            "type": "perspective", "fov": float(s["fov"]), "fov_axis": "y",
            "to_world": T().look_at(origin=mi.ScalarPoint3f(*s["eye"]), target=mi.ScalarPoint3f(*s["target"]),
                                    up=mi.ScalarPoint3f(*s["up"])),
            "film": {"type": "hdrfilm", "width": isc.W, "height": isc.H, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp, "seed": seed},
        },
        "medium_box": {"type": "cube", "bsdf": {"type": "null"}, "interior": medium,
                       "to_world": T().translate(mi.ScalarPoint3f(*centre)).scale(mi.ScalarPoint3f(*(0.5 * size)))},
        "light": {"type": "point", "position": mi.ScalarPoint3f(*s["light"]),
                  "intensity": {"type": "rgb", "value": [intensity] * 3}},
    }


def render(mi, s, max_depth, spp):
    images, seconds = [], 0.0
    for seed in (1, 2):
        t = time.time()
        sc = mi.load_dict(mitsuba_scene(mi, s, max_depth, spp // 2, seed))
        img = np.array(mi.render(sc, spp=spp // 2), dtype=np.float64)[..., 0]
        seconds += time.time() - t
        images.append(img[::-1].copy())  # rows bottom first, as this project's image
    mean = 0.5 * (images[0] + images[1])
    noise = float(np.linalg.norm(images[0] - images[1]) / (2.0 * np.linalg.norm(mean)))
    return mean.astype(np.float32), noise, seconds


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("outdir")
    ap.add_argument("--spp", type=int, default=4096)
    ap.add_argument("--single-spp", type=int, default=0, help="samples of the single-scatter image (default: --spp)")
    ap.add_argument("--scenes", default=",".join(isc.SCENES))
    ap.add_argument("--cloud", help="the cloud's medium (export_cloud.py)")
    ap.add_argument("--variant", default="scalar_rgb")
    args = ap.parse_args()
    import mitsuba as mi
    mi.set_variant(args.variant)
    os.makedirs(args.outdir, exist_ok=True)
    cloud = dict(np.load(args.cloud)) if args.cloud else None
    for name in args.scenes.split(","):
        s = isc.scene(name, cloud)
        full, noise_full, t_full = render(mi, s, -1, args.spp)
        single, noise_single, t_single = render(mi, s, 2, args.single_spp or args.spp)
        meta = {"mitsuba": mi.__version__, "variant": args.variant, "spp": args.spp,
                "single_spp": args.single_spp or args.spp, "seconds_full": t_full,
                "seconds_single": t_single, "noise_full": noise_full, "noise_single": noise_single,
                "width": isc.W, "height": isc.H}
        out = os.path.join(args.outdir, name + ".npz")
        medium = {k: s[k] for k in ("sigma_t", "albedo", "anisotropy")}
        np.savez_compressed(out, full=full, single=single, spacing=s["spacing"], origin=s["origin"],
                            light=s["light"], power=s["power"], eye=s["eye"], target=s["target"],
                            up=s["up"], fov=s["fov"], meta=json.dumps(meta), **medium)
        print("%s: full %.1f s (noise %.4f), single %.1f s (noise %.4f), peak %.4g -> %s" % (
            name, t_full, noise_full, t_single, noise_single, float(full.max()), out), flush=True)


if __name__ == "__main__":
    main()
