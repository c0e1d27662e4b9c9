"""MCX (MCX-CL, the OpenCL Monte Carlo eXtreme, `pmcxcl` from PyPI) as a second independent
Monte Carlo reference, with the same medium input and output layout as MonteCarloVoxel.cpp
(rte_mc_voxel). Nothing here shares code with the solver or with the project's own Monte Carlo.

  pip install --target /work/main/.mcx pmcxcl      (/.mcx/ is in .git/info/exclude)
  python3 Testing/Reference/mcx_reference.py nx ny nz medium.bin lx ly lz photons seed out.bin \
      [--batches 4] [--mcx-path /work/main/.mcx] [--tend 1e-6] [--minenergy 1e-3]

medium.bin: little-endian float32 [sigma_t][albedo][g], nx*ny*nz each, x fastest (as for
rte_mc_voxel). out.bin: little-endian float64, N = nx*ny*nz, x fastest:
  [N scattered fluence mean][N its standard error over the batches][N unscattered fluence mean]
  then absorbed fraction, escaped fraction (1 - absorbed), photons
  then [N unscattered standard error]
Fluence per unit source power in 1/length^2 (voxel size 1), voxel averages, as rte_mc_voxel.

How the problem is handed to MCX (all checked in Testing/Python/ref_check_mcx.py):
  * Geometry. Here voxel (i, j, k) is centred on the integer point (i, j, k), i.e. covers
    [i-0.5, i+0.5]. In MCX (issrcfrom0 = 1) voxel index i covers [i, i+1) in grid units, so
    MCX coordinate = ours + 0.5 on every axis: the light (lx, ly, lz) goes to srcpos
    (lx+0.5, ly+0.5, lz+0.5). (With MCX's default issrcfrom0 = 0 the source would be 1-based:
    +1.5.) unitinmm = 1, so MCX's mm is our voxel size.
  * vol is indexed vol[x, y, z] (shape (nx, ny, nz)); the output 'flux' has shape
    (nx, ny, nz, gates) indexed the same way; this script transposes to our (z, y, x) order.
  * Media: label 0 is MCX's background (outside the box; a photon entering it leaves for good,
    isreflect = 0). Every distinct (mua, mus, g) of the voxels gets its own label >= 1 with
    mua = sigma_t (1 - albedo), mus = sigma_t albedo, refractive index n = 1 everywhere, the
    background included, so no Fresnel reflection or refraction. A void voxel (sigma_t = 0) is a
    label with mua = mus = 0, NOT label 0. Labels: uint8 up to 255 media, else uint16.
  * Continuous wave: one time gate [tstart, tend] = [0, tend] with tend (default 1 us, i.e.
    300 m of path at c) far beyond the life of any photon here; photons alive at tend would be
    lost, which the escaped fraction (1 - absorbed) would then hide: check by raising --tend.
  * Normalisation: with outputtype 'fluence' and isnormalized = 1 (MCX's default), MCX divides
    the accumulated energy-weighted path length per voxel by (launched energy x voxel volume):
    the output is the time-integrated fluence per unit launched energy in 1/mm^2 (MCX's
    'flux' is the same divided by the gate width, i.e. a fluence rate per unit energy). For
    one gate covering all the light, the time-integrated fluence per unit launched energy of a
    pulse is exactly the steady-state fluence per unit source power of a CW source of the same
    geometry (linearity and time invariance), which is this project's quantity: no factor.
    Checked: sum over voxels of mua * fluence equals MCX's own absorbed energy fraction, and the
    pure absorber against P exp(-sigma r) / (4 pi r^2).
  * MCX absorbs continuously along the path (weight * exp(-mua s)), scatters at mus and uses
    Russian roulette (1 in 10) below minenergy (set to 1e-3 here as in rte_mc_voxel; MCX's
    default 0 keeps every photon until it leaves, much slower).
  * Scattered vs unscattered: MCX tallies total fluence only. The unscattered part is a second
    run per batch with mua = sigma_t, mus = 0 (the unscattered fluence is that of a pure
    absorber with the extinction as absorption); scattered = total - unscattered.
  * Standard errors: from --batches independent runs (seeds seed*1000 + b; NaN with 1), each with
    photons / batches photons (a fresh OpenCL kernel build each, ~0.7 s).
  * MCX works in float32; its RNG is xoroshiro128+.
PoCL (Debian 12): the wheel's statically linked libstdc++ breaks PoCL's kernel build
("pocl_types.h: 'stdint.h' file not found"); the system libstdc++ is loaded first (below).
"""
import argparse
import contextlib
import ctypes
import os
import sys
import time

import numpy as np

DEFAULT_MCX_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", ".mcx")


def import_pmcxcl(path=None):
    try:
        ctypes.CDLL("libstdc++.so.6", mode=ctypes.RTLD_GLOBAL)
    except OSError:
        pass
    path = os.path.abspath(path or DEFAULT_MCX_PATH)
    if os.path.isdir(path) and path not in sys.path:
        sys.path.insert(0, path)
    import io
    with contextlib.redirect_stdout(io.StringIO()):  # "please first install pmcx ..." notice
        import pmcxcl  # noqa: E402
    return pmcxcl


@contextlib.contextmanager
def quiet_fd(enabled=True):
    """MCX prints its banner and progress from C to fd 1/2: send them to /dev/null."""
    if not enabled:
        yield
        return
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for f in saved + [null]:
            os.close(f)


def media_table(sigma, albedo, g):
    """Labels (nz, ny, nx) and the MCX prop table [[mua, mus, g, n], ...], row 0 background."""
    mua = (sigma * (1.0 - albedo)).astype(np.float32)
    mus = (sigma * albedo).astype(np.float32)
    gg = np.where(mus > 0, g, 0.0).astype(np.float32)  # g is irrelevant where nothing scatters
    keys = np.stack([mua.ravel(), mus.ravel(), gg.ravel()], axis=1)
    uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
    if len(uniq) > 65535:
        raise ValueError("%d distinct media: more than MCX's uint16 labels hold" % len(uniq))
    labels = (inverse.reshape(sigma.shape) + 1).astype(np.uint8 if len(uniq) < 256 else np.uint16)
    prop = [[0.0, 0.0, 1.0, 1.0]] + [[float(a), float(s), float(c), 1.0] for a, s, c in uniq]
    return labels, prop


def mcx_config(labels, prop, srcpos, photons, seed, tend, minenergy):
    """The MCX input for labels (nz, ny, nx), an isotropic source at MCX position srcpos
    (issrcfrom0 = 1), one continuous-wave time gate [0, tend], no reflection, normalised
    fluence (see the module's docstring)."""
    return {
        "nphoton": int(photons),
        "vol": np.ascontiguousarray(np.transpose(labels, (2, 1, 0))),  # vol[x, y, z]
        "prop": prop,
        "srctype": "isotropic",
        "srcpos": [float(c) for c in srcpos],
        "srcdir": [0.0, 0.0, 1.0],
        "issrcfrom0": 1,
        "unitinmm": 1.0,
        "tstart": 0.0,
        "tend": float(tend),
        "tstep": float(tend),
        "isreflect": 0,
        "isnormalized": 1,
        "outputtype": "fluence",
        "minenergy": float(minenergy),
        "seed": int(seed),
    }


def run_once(pmcxcl, labels, prop, light, photons, seed, tend, minenergy, quiet=True, offset=0.5):
    """One MCX run; returns (fluence (nz, ny, nx) float64, absorbed fraction, stat)."""
    # voxel centres at integers -> MCX corners: + offset
    cfg = mcx_config(labels, prop, [c + offset for c in light], photons, seed, tend, minenergy)
    with quiet_fd(quiet):
        res = pmcxcl.run(cfg)
    flu = np.asarray(res["flux"], dtype=np.float64)
    if flu.ndim == 4:
        flu = flu.sum(axis=3)
    stat = res["stat"]
    return np.transpose(flu, (2, 1, 0)), stat["energyabs"] / stat["energytot"], stat


def run_mcx(sigma, albedo, g, light, photons, seed=1, batches=4, tend=1e-6, minenergy=1e-3,
            split=True, mcx_path=None, quiet=True, offset=0.5):
    # offset: only for showing what a wrong coordinate convention does (0.5 is right)
    """Arrays (nz, ny, nx). Returns a dict like rte_mc_voxel's output (arrays (nz, ny, nx))."""
    pmcxcl = import_pmcxcl(mcx_path)
    sigma = np.asarray(sigma, float)
    albedo = np.broadcast_to(np.asarray(albedo, float), sigma.shape)
    g = np.broadcast_to(np.asarray(g, float), sigma.shape)
    labels, prop = media_table(sigma, albedo, g)
    if split:
        ulabels, uprop = media_table(sigma, np.zeros_like(sigma), np.zeros_like(sigma))
    per = int(photons) // batches
    tot, uns, absorbed = [], [], []
    t0 = time.time()
    times = {"total": 0.0, "unscattered": 0.0}
    for b in range(batches):
        t = time.time()
        f, a, _ = run_once(pmcxcl, labels, prop, light, per, seed * 1000 + b, tend, minenergy, quiet,
                           offset)
        times["total"] += time.time() - t
        tot.append(f)
        absorbed.append(a)
        if split:
            t = time.time()
            u, _, _ = run_once(pmcxcl, ulabels, uprop, light, per, seed * 1000 + 500 + b, tend,
                               minenergy, quiet, offset)
            times["unscattered"] += time.time() - t
            uns.append(u)
    tot = np.array(tot)
    uns = np.array(uns) if split else np.zeros_like(tot)
    sc = tot - uns

    def sem(a):
        return a.std(axis=0, ddof=1) / np.sqrt(len(a)) if len(a) > 1 else np.full(a.shape[1:], np.nan)

    return {
        "scattered": sc.mean(axis=0), "sem": sem(sc), "unscattered": uns.mean(axis=0),
        "usem": sem(uns), "total": tot.mean(axis=0), "total_sem": sem(tot),
        "absorbed": float(np.mean(absorbed)), "escaped": 1.0 - float(np.mean(absorbed)),
        "photons": float(per * batches), "seconds": time.time() - t0, "times": times,
        "media": len(prop) - 1,
    }


def main():
    ap = argparse.ArgumentParser(description="MCX-CL reference in rte_mc_voxel's format")
    for name in ("nx", "ny", "nz"):
        ap.add_argument(name, type=int)
    ap.add_argument("medium")
    for name in ("lx", "ly", "lz"):
        ap.add_argument(name, type=float)
    ap.add_argument("photons", type=float)
    ap.add_argument("seed", type=int)
    ap.add_argument("out")
    ap.add_argument("--batches", type=int, default=4)
    ap.add_argument("--tend", type=float, default=1e-6, help="time gate end, s")
    ap.add_argument("--minenergy", type=float, default=1e-3)
    ap.add_argument("--mcx-path", default=None, help="folder holding pmcxcl (default: <repo>/.mcx)")
    ap.add_argument("--verbose", action="store_true", help="let MCX print")
    a = ap.parse_args()
    shape = (a.nz, a.ny, a.nx)
    N = a.nx * a.ny * a.nz
    raw = np.fromfile(a.medium, dtype="<f4")
    if raw.size != 3 * N:
        sys.exit("%s: %d float32 values, expected %d" % (a.medium, raw.size, 3 * N))
    sigma, albedo, g = (raw[i * N:(i + 1) * N].astype(float).reshape(shape) for i in range(3))
    r = run_mcx(sigma, albedo, g, (a.lx, a.ly, a.lz), a.photons, a.seed, a.batches, a.tend,
                a.minenergy, True, a.mcx_path, not a.verbose)
    out = np.concatenate([r["scattered"].ravel(), r["sem"].ravel(), r["unscattered"].ravel(),
                          [r["absorbed"], r["escaped"], r["photons"]], r["usem"].ravel()])
    out.astype("<f8").tofile(a.out)
    print("photons %.0f absorbed %.5f escaped %.5f media %d, %.1f s (total runs %.1f s, "
          "unscattered runs %.1f s)" % (r["photons"], r["absorbed"], r["escaped"], r["media"],
                                        r["seconds"], r["times"]["total"], r["times"]["unscattered"]))


if __name__ == "__main__":
    main()
