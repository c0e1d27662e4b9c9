"""The Monte Carlo reference scenes of the accuracy suite (issue 13): media users bring (tissue,
1-10 mean free paths per voxel, forward scattering, layers, inclusions, voids, a light outside
the volume) and thin media (a cube of 0.2 /mm; smoke and fog of 0.05 /mm, 3.2 mean free paths
across), each on a 64^3 grid of 1 mm voxels with one isotropic point light and a vacuum boundary.
The references have 1e8 photons (pmcx on the device machine), except smoke_thin and fog_thin_g06:
1e7 photons with pmcxcl on PoCL on the development VM (Testing/Data/MCX/generation_thin.log; the
GPU machine was not available that session).

One definition serves both sides:
  * the generator (`python3 mcx_scenes.py generate OUTDIR --photons 1e8`) runs MCX (`pmcx`, CUDA,
    on the device machine; or `pmcxcl` with --opencl) and writes OUTDIR/<name>.npz;
  * the checks (Testing/Python/check_mcx_scenes.py) rebuild the same media from `scene(name)`
    and compare the solver with the committed references in Testing/Data/MCX/.

Coordinates: solver lattice point (i, j, k) is the centre of voxel (i, j, k); positions are in
voxels (= mm) relative to point 0. MCX (issrcfrom0 = 1) has voxel i over [i, i + 1), so an MCX
position is ours + 0.5 (+ the padding, below). Arrays are (nz, ny, nx), x fastest, as the
solver's.

A light outside the volume: MCX launches photons inside its volume only, so its volume is padded
with void voxels (a label with mua = mus = 0, which MCX crosses in straight lines; label 0 would
kill them) on the side of the light; the solver gets the unpadded medium and the light outside,
and only the medium's voxels are compared.

Reference file (.npz): `fluence` float32 (nz, ny, nx), the total (direct + scattered) fluence per
unit source power in 1/mm^2 (voxel averages, continuous wave), its mantissa rounded to 12 bits
(2.4e-4 relative, far below the Monte Carlo noise) so that it compresses; `rel_sem` float16, the
standard error over the batches relative to the fluence; `absorbed` (MCX's own absorbed energy
fraction), `photons`, `seconds`, `batches`, and the scene's parameters as JSON in `scene`.
"""
import argparse
import json
import os
import sys
import time

import numpy as np

import mcx_reference

N = 64


def _grid():
    z, y, x = np.meshgrid(np.arange(N), np.arange(N), np.arange(N), indexing="ij")
    return x.astype(float), y.astype(float), z.astype(float)


def _homogeneous(mua, mus, g):
    shape = (N, N, N)
    st = mua + mus
    return (np.full(shape, st), np.full(shape, mus / st if st > 0 else 0.0), np.full(shape, g))


def _media(regions, background):
    """regions: list of (mask, (mua, mus, g)) painted over the background (mua, mus, g)."""
    mua = np.full((N, N, N), background[0], float)
    mus = np.full((N, N, N), background[1], float)
    g = np.full((N, N, N), background[2], float)
    for mask, (a, s, gg) in regions:
        mua[mask], mus[mask], g[mask] = a, s, gg
    st = mua + mus
    albedo = np.divide(mus, st, out=np.zeros_like(st), where=st > 0)
    return st, albedo, g


# name -> (description, builder returning (sigma_t, albedo, g), light (x, y, z), pad_x_low)
def _two_layers():
    x, y, z = _grid()
    return _media([(z >= 32, (0.01, 1.0, 0.0))], (0.05, 2.0, 0.8))


def _inclusion():
    x, y, z = _grid()
    ball = (x - 40) ** 2 + (y - 32) ** 2 + (z - 32) ** 2 <= 10.0 ** 2
    return _media([(ball, (0.1, 10.0, 0.0))], (0.01, 1.0, 0.0))


def _void_near_light():
    x, y, z = _grid()
    ball = (x - 38) ** 2 + (y - 32) ** 2 + (z - 32) ** 2 <= 5.0 ** 2
    return _media([(ball, (0.0, 0.0, 0.0))], (0.1, 0.9, 0.0))


SCENES = {
    "albedo050": ("homogeneous, sigma_t 1 /mm, albedo 0.5, light on a lattice point",
                  lambda: _homogeneous(0.5, 0.5, 0.0), (32.0, 32.0, 32.0), 0),
    "albedo090": ("homogeneous, sigma_t 1 /mm, albedo 0.9, light at a lattice-cell corner",
                  lambda: _homogeneous(0.1, 0.9, 0.0), (31.5, 31.5, 31.5), 0),
    "albedo099": ("homogeneous, sigma_t 1 /mm, albedo 0.99, light off the lattice",
                  lambda: _homogeneous(0.01, 0.99, 0.0), (32.0, 31.5, 32.25), 0),
    "tissue_g09": ("tissue: mu_s 5 /mm, mu_a 0.05 /mm, g 0.9 (5 mean free paths per voxel)",
                   lambda: _homogeneous(0.05, 5.0, 0.9), (32.0, 32.0, 32.0), 0),
    "two_layers": ("two layers: z < 32 mu_a 0.05 mu_s 2 g 0.8, z >= 32 mu_a 0.01 mu_s 1 g 0; "
                   "light 8 mm above the interface", _two_layers, (32.0, 32.0, 24.0), 0),
    "inclusion": ("dense ball (r 10, mu_s 10, mu_a 0.1) in mu_s 1, mu_a 0.01; light outside it",
                  _inclusion, (16.0, 32.0, 32.0), 0),
    "void_near_light": ("void ball (r 5) 2 mm from the light in sigma_t 1, albedo 0.9",
                        _void_near_light, (31.0, 32.0, 32.0), 0),
    "light_outside": ("homogeneous sigma_t 1, albedo 0.9, light 5.5 mm outside the x = 0 face",
                      lambda: _homogeneous(0.1, 0.9, 0.0), (-6.0, 32.0, 32.0), 8),
    "thin_albedo090": ("thin: sigma_t 0.2 /mm, albedo 0.9 (0.28 mean free paths per step)",
                       lambda: _homogeneous(0.02, 0.18, 0.0), (32.0, 32.0, 32.0), 0),
    "smoke_thin": ("thin smoke: sigma_t 0.05 /mm, albedo 0.5 (3.2 mean free paths across the cube)",
                   lambda: _homogeneous(0.025, 0.025, 0.0), (32.0, 32.0, 32.0), 0),
    "fog_thin_g06": ("thin fog: sigma_t 0.05 /mm, albedo 0.9, g 0.6 (3.2 mean free paths across)",
                     lambda: _homogeneous(0.005, 0.045, 0.6), (32.0, 32.0, 32.0), 0),
}


def scene(name):
    """(sigma_t, albedo, g) arrays (nz, ny, nx), the light position, its description."""
    desc, build, light, pad = SCENES[name]
    st, a, g = build()
    return st, a, g, light, desc


def _mcx_cfg(name, photons, seed, tend):
    desc, build, light, pad = SCENES[name]
    st, a, g = build()
    mua = st * (1 - a)
    mus = st * a
    keys = np.stack([mua.ravel(), mus.ravel(), np.where(mus > 0, g, 0).ravel()], axis=1)
    uniq, inverse = np.unique(keys.round(9), axis=0, return_inverse=True)
    labels = (inverse.reshape(st.shape) + 1).astype(np.uint8)
    prop = [[0.0, 0.0, 1.0, 1.0]] + [[float(u[0]), float(u[1]), float(u[2]), 1.0] for u in uniq]
    if pad:
        void = len(prop)
        prop.append([0.0, 0.0, 1.0, 1.0])
        labels = np.concatenate([np.full((N, N, pad), void, np.uint8), labels], axis=2)
    srcpos = [light[0] + 0.5 + pad, light[1] + 0.5, light[2] + 0.5]
    cfg = mcx_reference.mcx_config(labels, prop, srcpos, photons, seed, tend, minenergy=1e-4)
    return cfg, pad


def run_mcx(module, name, photons, seed=1, tend=2e-8, gpu=True):
    """One MCX run: (fluence (nz, ny, nx) of the medium voxels, absorbed fraction, seconds)."""
    cfg, pad = _mcx_cfg(name, photons, seed, tend)
    if gpu:
        cfg["gpuid"] = 1
    t = time.time()
    res = module.run(cfg)
    sec = time.time() - t
    flu = np.asarray(res["flux"], dtype=np.float64)
    if flu.ndim == 4:
        flu = flu.sum(axis=3)
    flu = np.transpose(flu, (2, 1, 0))[:, :, pad:]
    stat = res["stat"]
    return flu, stat["energyabs"] / stat["energytot"], sec


def _round_mantissa(a, bits=12):
    a = np.asarray(a, np.float32).copy()
    v = a.view(np.uint32)
    drop = 23 - bits
    v += np.uint32(1 << (drop - 1))
    v &= np.uint32(~((1 << drop) - 1) & 0xFFFFFFFF)
    return a


def generate(outdir, names, photons, batches, module, gpu):
    os.makedirs(outdir, exist_ok=True)
    summary = {}
    for name in names:
        per = int(photons) // batches
        runs, absorbed, secs = [], [], []
        for b in range(batches):
            f, a, s = run_mcx(module, name, per, seed=1000 + b, gpu=gpu)
            runs.append(f)
            absorbed.append(a)
            secs.append(s)
        runs = np.array(runs)
        mean = runs.mean(axis=0)
        sem = runs.std(axis=0, ddof=1) / np.sqrt(batches)
        rel = np.divide(sem, mean, out=np.full_like(mean, np.inf), where=mean > 0)
        st, alb, g, light, desc = scene(name)
        mua = st * (1 - alb)
        check = float((mua * mean).sum())  # should equal MCX's absorbed fraction
        meta = {"name": name, "description": desc, "light": light, "n": N, "voxel_mm": 1.0}
        np.savez_compressed(os.path.join(outdir, name + ".npz"),
                            fluence=_round_mantissa(mean),
                            rel_sem=np.minimum(rel, 60000).astype(np.float16),
                            absorbed=np.float64(np.mean(absorbed)),
                            absorbed_from_fluence=np.float64(check),
                            photons=np.float64(per * batches), seconds=np.float64(sum(secs)),
                            batches=np.int32(batches), scene=json.dumps(meta))
        summary[name] = {"absorbed": float(np.mean(absorbed)), "absorbed_from_fluence": check,
                         "seconds": float(sum(secs)), "photons": per * batches}
        print("%-16s absorbed %.5f (from fluence %.5f) %.1f s" %
              (name, np.mean(absorbed), check, sum(secs)), flush=True)
    return summary


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    gen = sub.add_parser("generate")
    gen.add_argument("outdir")
    gen.add_argument("--photons", type=float, default=1e8)
    gen.add_argument("--batches", type=int, default=4)
    gen.add_argument("--scenes", nargs="*", default=sorted(SCENES))
    gen.add_argument("--opencl", action="store_true", help="pmcxcl instead of pmcx")
    sub.add_parser("list")
    a = ap.parse_args()
    if a.cmd == "list":
        for k in sorted(SCENES):
            print("%-16s %s" % (k, SCENES[k][0]))
        return
    if a.opencl:
        import ctypes
        ctypes.CDLL("libstdc++.so.6", mode=ctypes.RTLD_GLOBAL)
        import pmcxcl as module
    else:
        import pmcx as module
    s = generate(a.outdir, a.scenes, a.photons, a.batches, module, gpu=not a.opencl)
    with open(os.path.join(a.outdir, "summary.json"), "w") as f:
        json.dump(s, f, indent=1)


if __name__ == "__main__":
    sys.exit(main())
