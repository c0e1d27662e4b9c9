"""What accuracy costs in time: the study behind docs/Accuracy.md (regenerates its tables,
plots and JSON).

    xvfb-run -a pvbatch Examples/accuracy_study.py --plugin PLUGIN.so --mc build/Testing/rte_mc_reference \
        [--mc-voxel build/Testing/rte_mc_voxel] [--out docs/accuracy] [--quick]

Every error is measured against a reference that shares no code with the solver:
  * the closed form of a pure absorber, P exp(-sigma_t r) / (4 pi r^2);
  * the independent Monte Carlo (Testing/Reference/MonteCarlo.cpp: homogeneous boxes;
    MonteCarloVoxel.cpp, when given, for the two-layer medium and the void), whose voxel
    averages of the total fluence (scattered + unscattered, per unit power, voxels of the grid
    spacing) are compared with the solver's point values.
Error metrics, both over the grid points at least 3 spacings from the light (next to a point
source voxel averages and point values differ by construction): the point-wise relative L2
error of the total fluence, and the radial-profile error (RMS of the relative differences of
shell means, width 2, out to the inscribed sphere). The first is dominated by the ray effect of
the 12 discrete directions (the scattered light of the region around the light is carried along
the 12 lattice lines through it: too much on those lines, too little between them); the second
measures the radial distribution of the light. The Monte Carlo's own noise is printed.

Studies:
  scenes      each reference scene: error and time after the initial approximation alone,
              after 20 iterations, and at convergence (relative residual 1e-6)
  guess       error against wall time, iterating from the diffusion guess or from zero
  resolution  the same physical cube solved at 0.5x, 1x, 2x (and 4x without --quick) the
              resolution (GridRefinement), compared on 2 x 2 x 2 voxel blocks:
              discretisation error against time
  presets     Accuracy Draft / Balanced / Reference
  backend     CPU and OpenCL (PoCL here), single precision (the only precision)
  montecarlo  the Monte Carlo's own error against its photon count and time (against a
              4x larger independent run), on the same axes as the solver's convergence
The halo-exchange period K at 1, 2 and 4 slabs is in BENCHMARKS.md and docs/Distributed.md.
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
from paraview import servermanager
from paraview.simple import *  # noqa: F401,F403
from vtkmodules.util.numpy_support import vtk_to_numpy

ap = argparse.ArgumentParser()
ap.add_argument("--plugin", required=True)
ap.add_argument("--mc", required=True, help="rte_mc_reference (homogeneous boxes)")
ap.add_argument("--mc-voxel", default=None, help="rte_mc_voxel (voxel media), optional")
ap.add_argument("--out", default="docs/accuracy")
ap.add_argument("--photons", type=float, default=2e6)
ap.add_argument("--quick", action="store_true", help="smaller runs (for a smoke test)")
args = ap.parse_args()
LoadPlugin(args.plugin, remote=False, ns=globals())
os.makedirs(args.out, exist_ok=True)
work = os.path.join(args.out, "work")
os.makedirs(work, exist_ok=True)
N = 21 if args.quick else 33
PHOTONS = int(args.photons / (10 if args.quick else 1))
RESULTS = {"machine": os.uname().nodename, "cpu": open("/proc/cpuinfo").read().split("model name")[1].split("\n")[0].strip(": \t"),
           "cores": os.cpu_count(), "n": N, "photons": PHOTONS}


# (not `log`: a ProgrammableSource's script runs in __main__ and imports numpy_interface's
# algorithms, log, floor, max, ..., over our names)
def say(*a):
    print(*a)
    sys.stdout.flush()


# ------------------------------------------------------------------ references
def mc_box(n, sigma, albedo, g, light, photons, seed=12345):
    path = os.path.join(work, "mc_%d_%g_%g_%g_%s_%d_%d.bin" % (n, sigma, albedo, g, "_".join("%g" % v for v in light), photons, seed))
    if not os.path.exists(path):
        t0 = time.time()
        subprocess.check_call([args.mc, str(n), str(sigma), str(albedo), str(g), *map(str, light),
                               str(photons), str(seed), path], stdout=subprocess.DEVNULL)
        open(path + ".seconds", "w").write(str(time.time() - t0))
    seconds = float(open(path + ".seconds").read())
    m = np.fromfile(path, dtype="<f8")
    c = n ** 3
    return dict(total=m[:c] + m[2 * c:3 * c], sem=m[c:2 * c], seconds=seconds)


def mc_voxel(dims, sigma, albedo, g, light, photons, tag, seed=12345):
    medium = os.path.join(work, "medium_%s.bin" % tag)
    np.concatenate([sigma.ravel(), albedo.ravel(), g.ravel()]).astype("<f4").tofile(medium)
    path = os.path.join(work, "mcv_%s_%d.bin" % (tag, photons))
    if not os.path.exists(path):
        t0 = time.time()
        subprocess.check_call([args.mc_voxel, *map(str, dims), medium, *map(str, light),
                               str(photons), str(seed), path], stdout=subprocess.DEVNULL)
        open(path + ".seconds", "w").write(str(time.time() - t0))
    seconds = float(open(path + ".seconds").read())
    m = np.fromfile(path, dtype="<f8")
    c = int(np.prod(dims))
    return dict(total=m[:c] + m[2 * c:3 * c], sem=m[c:2 * c], seconds=seconds)


def coords(dims, spacing=1.0):
    k, j, i = np.meshgrid(*(np.arange(d) for d in dims[::-1]), indexing="ij")
    return (i.ravel() * spacing, j.ravel() * spacing, k.ravel() * spacing)


def mask_far(dims, light, spacing=1.0, rmin=3.0):
    x, y, z = coords(dims, spacing)
    return np.sqrt((x - light[0]) ** 2 + (y - light[1]) ** 2 + (z - light[2]) ** 2) >= rmin


def rel_l2(a, b, m):
    return float(np.linalg.norm(a[m] - b[m]) / np.linalg.norm(b[m]))


def profile_error(a, b, r, rmax):
    """RMS over radial shells (width 2, from r = 3 to rmax) of the relative difference of the
    shell means: the error of the radial profile, insensitive to the 12-direction ray effects
    that dominate the point-wise error."""
    errs = []
    for lo in np.arange(3.0, rmax, 2.0):
        m = (r >= lo) & (r < lo + 2)
        if m.sum() > 0 and b[m].mean() > 0:
            errs.append(a[m].mean() / b[m].mean() - 1)
    return float(np.sqrt(np.mean(np.square(errs))))


def errors(a, b, m, r, rmax):
    return dict(error=rel_l2(a, b, m), profile=profile_error(a, b, r, rmax))


def radius(dims, light, spacing=1.0):
    x, y, z = coords(dims, spacing)
    return np.sqrt((x - light[0]) ** 2 + (y - light[1]) ** 2 + (z - light[2]) ** 2)


# ------------------------------------------------------------------ solver
def fetch_array(proxy, name, port=0):
    d = servermanager.Fetch(proxy, idx=port)
    return vtk_to_numpy(d.GetPointData().GetArray(name)).astype(np.float64), d


def field(d, name):
    a = d.GetFieldData().GetAbstractArray(name)
    try:
        return a.GetValue(0)
    except AttributeError:
        return a.GetTuple1(0)


def homogeneous(n, sigma, albedo, g):
    return RTEScene(Scene="Homogeneous cube", Dimensions=[n, n, n], HomogeneousExtinction=sigma,
                    HomogeneousAlbedo=albedo, HomogeneousAnisotropy=g)


def solver(source, light, albedo_array=False, g=0.0, albedo=0.9, guess=1, refinement=1.0,
           accuracy=0, backend="CPU"):
    kw = dict(Input=source, ExtinctionArray=["POINTS", "Extinction"], LightPosition=light,
              LightPower=1.0, DiffusionGuess=guess, GridRefinement=refinement, Accuracy=accuracy,
              Backend=backend, Effects=3)
    if albedo_array:
        kw.update(UseAlbedoArray=1, AlbedoArray=["POINTS", "Albedo"], UseAnisotropyArray=1,
                  AnisotropyArray=["POINTS", "Anisotropy"])
    else:
        kw.update(Albedo=albedo, Anisotropy=g)
    init = RTEInitialApproximation(**kw)
    fcc = RTEFCCIteration(Input=init, NumberOfIterations=0, Tolerance=0.0, Backend=backend)
    return init, fcc


def run_to(fcc, iterations, tol=0.0):
    fcc.NumberOfIterations = iterations
    fcc.Tolerance = tol
    total, d = fetch_array(fcc, "TotalFluence")
    return total, d


def init_seconds(init):
    d = servermanager.Fetch(init)
    return field(d, "InitialApproximationSeconds")


# ------------------------------------------------------------------ study 1: the scenes
light = [N // 2 + 0.23, N // 2 - 0.18, N // 2 + 0.11]
scenes = []
for albedo in (0.5, 0.9, 0.99):
    for g in (0.0, 0.9):
        scenes.append(("cube, albedo %g, g %g" % (albedo, g), albedo, g))
table = []
for name, albedo, g in scenes:
    sigma = 0.2
    ref = mc_box(N, sigma, albedo, g, light, PHOTONS if albedo < 0.99 else PHOTONS // 2)
    m = mask_far([N] * 3, light)
    noise = float(np.linalg.norm(ref["sem"][m]) / np.linalg.norm(ref["total"][m]))
    src = homogeneous(N, sigma, albedo, g)
    init, fcc = solver(src, light, albedo=albedo, g=g)
    t_init = init_seconds(init)
    row = dict(scene=name, mc_seconds=ref["seconds"], mc_noise=noise, init_seconds=t_init)
    for label, its, tol in (("initial", 0, 0.0), ("20 iterations", 20, 0.0), ("converged", 20000, 1e-6)):
        fcc.StartFrom = 1  # each from the initial approximation, timed alone
        total, d = run_to(fcc, its, tol)
        row[label] = dict(iterations=int(field(d, "IterationsRun")),
                          seconds=t_init + field(d, "FCCIterationSeconds"),
                          **errors(total, ref["total"], m, radius([N] * 3, light), (N - 1) / 2))
    say("%-28s init %.2e/%.2e (%.2f s)  20 its %.2e/%.2e (%.2f s)  converged %.2e/%.2e (%d its, %.2f s)  MC noise %.1e (MC %.1f s)"
        % (name, row["initial"]["error"], row["initial"]["profile"], row["initial"]["seconds"],
           row["20 iterations"]["error"], row["20 iterations"]["profile"], row["20 iterations"]["seconds"],
           row["converged"]["error"], row["converged"]["profile"], row["converged"]["iterations"],
           row["converged"]["seconds"], noise, ref["seconds"]))
    table.append(row)
    Delete(fcc)
    Delete(init)
    Delete(src)

# the pure absorber, against the closed form
src = homogeneous(N, 0.2, 0.0, 0.0)
init, fcc = solver(src, light, albedo=0.0)
total, d = run_to(fcc, 0)
x, y, z = coords([N] * 3)
r = np.sqrt((x - light[0]) ** 2 + (y - light[1]) ** 2 + (z - light[2]) ** 2)
exact = np.exp(-0.2 * r) / (4 * np.pi * np.maximum(r, 1e-9) ** 2)
m = r >= 2
table.insert(0, dict(scene="pure absorber (closed form)", mc_seconds=0.0, mc_noise=0.0,
                     init_seconds=init_seconds(init),
                     initial=dict(iterations=0, seconds=init_seconds(init), **errors(total, exact, m, r, (N - 1) / 2))))
say("pure absorber vs closed form: %.2e" % table[0]["initial"]["error"])
Delete(fcc)
Delete(init)
Delete(src)

# two-layer medium and a void (voxel Monte Carlo), when available
if args.mc_voxel and os.path.exists(args.mc_voxel):
    dims = [N, N, N]
    k = np.arange(N)[:, None, None] * np.ones((1, N, N))
    sig = np.where(k < N // 2, 0.1, 0.4).astype(np.float32)
    alb = np.where(k < N // 2, 0.95, 0.8).astype(np.float32)
    void = sig.copy()
    c = N // 2
    void_sig = np.full((N, N, N), 0.25, np.float32)
    void_sig[c - 4:c + 5, c + 3:c + 10, c - 4:c + 5] = 0.0
    for tag, s_arr, a_arr in (("two layers", sig, alb), ("void", void_sig, np.full((N, N, N), 0.9, np.float32))):
        g_arr = np.zeros_like(s_arr)
        ref = mc_voxel(dims, s_arr, a_arr, g_arr, light, PHOTONS, tag.replace(" ", "_"))
        m = mask_far(dims, light)
        noise = float(np.linalg.norm(ref["sem"][m]) / np.linalg.norm(ref["total"][m]))
        # the medium as a VTK image through a programmable source
        ps = ProgrammableSource(OutputDataSetType="vtkImageData")
        ps.ScriptRequestInformation = ("executive = self.GetExecutive()\noutInfo = executive.GetOutputInformation(0)\n"
                                       "outInfo.Set(executive.WHOLE_EXTENT(), 0, %d, 0, %d, 0, %d)\n" % (N - 1, N - 1, N - 1))
        np.save(os.path.join(work, "medium_%s.npy" % tag.replace(" ", "_")), np.stack([s_arr, a_arr, g_arr]))
        ps.Script = ("import numpy as np\nfrom vtkmodules.util.numpy_support import numpy_to_vtk\n"
                     "m = np.load(%r)\nout = self.GetOutput()\nout.SetDimensions(%d, %d, %d)\n"
                     "for name, a in zip(('Extinction', 'Albedo', 'Anisotropy'), m):\n"
                     "    v = numpy_to_vtk(np.ascontiguousarray(a.ravel()), deep=1)\n    v.SetName(name)\n"
                     "    out.GetPointData().AddArray(v)\n"
                     % (os.path.abspath(os.path.join(work, "medium_%s.npy" % tag.replace(" ", "_"))), N, N, N))
        init, fcc = solver(ps, light, albedo_array=True)
        t_init = init_seconds(init)
        row = dict(scene=tag + " (voxel Monte Carlo)", mc_seconds=ref["seconds"], mc_noise=noise, init_seconds=t_init)
        for label, its, tol in (("initial", 0, 0.0), ("20 iterations", 20, 0.0), ("converged", 20000, 1e-6)):
            fcc.StartFrom = 1
            total, d = run_to(fcc, its, tol)
            row[label] = dict(iterations=int(field(d, "IterationsRun")),
                              seconds=t_init + field(d, "FCCIterationSeconds"),
                              **errors(total, ref["total"], m, radius(dims, light), (N - 1) / 2))
        say(tag, {k: row[k] for k in ("initial", "20 iterations", "converged")}, "MC noise", noise)
        table.append(row)
        Delete(fcc)
        Delete(init)
        Delete(ps)
RESULTS["scenes"] = table

# ------------------------------------------------------------------ study 2: guess vs zero
curves = {}
for albedo in (0.9, 0.99):
    ref = mc_box(N, 0.2, albedo, 0.0, light, PHOTONS if albedo < 0.99 else PHOTONS // 2)
    m = mask_far([N] * 3, light)
    src = homogeneous(N, 0.2, albedo, 0.0)
    for guess in (1, 0):
        init, fcc = solver(src, light, albedo=albedo, guess=guess)
        t_init = init_seconds(init)
        fcc.StartFrom = 0  # raising NumberOfIterations continues the run
        pts = []
        its = 0
        for target in [0, 2, 5, 10, 20, 40, 80, 160, 320, 640, 1280, 2560, 5120]:
            total, d = run_to(fcc, target, 1e-7)
            its = int(field(d, "IterationsRun"))
            pts.append(dict(iterations=its, seconds=t_init + field(d, "FCCIterationSeconds"),
                            residual=field(d, "FinalResidual"),
                            **errors(total, ref["total"], m, radius([N] * 3, light), (N - 1) / 2)))
            if field(d, "StopReason") == "Converged":
                break
        key = "albedo %g, %s" % (albedo, "diffusion guess" if guess else "zero start")
        curves[key] = pts
        # iterations to a residual of 1e-5 (the convergence table of a fresh run)
        fcc.StartFrom = 1
        run_to(fcc, 20000, 1e-5)
        d = servermanager.Fetch(fcc)
        curves[key + " (to 1e-5)"] = [dict(iterations=int(field(d, "IterationsRun")),
                                           seconds=t_init + field(d, "FCCIterationSeconds"))]
        say("%s: %d iterations to 1e-5; error at the end %.2e" % (key, curves[key + " (to 1e-5)"][0]["iterations"], pts[-1]["error"]))
        Delete(fcc)
        Delete(init)
    Delete(src)
RESULTS["guess"] = curves

# ------------------------------------------------------------------ studies 3 and 4: resolution, presets
# The same physical cube (32 voxels of size 1 per side, voxel convention: the box [-0.5, 31.5])
# solved at several resolutions; every solution and the Monte Carlo are averaged over the same
# 2 x 2 x 2 blocks of unit voxels (16^3 blocks) and compared there.
NR = 16 if args.quick else 32
light_r = [NR / 2 - 0.27, NR / 2 - 0.62, NR / 2 - 0.41]


def block_mean(values, n_per_axis, per):
    v = values.reshape(n_per_axis, n_per_axis, n_per_axis)
    nb = n_per_axis // per
    return v.reshape(nb, per, nb, per, nb, per).mean(axis=(1, 3, 5)).ravel()


nb = NR // 2
bc = coords([nb] * 3, 2.0)
rb = np.sqrt((bc[0] + 0.5 - light_r[0]) ** 2 + (bc[1] + 0.5 - light_r[1]) ** 2 + (bc[2] + 0.5 - light_r[2]) ** 2)
mb = rb >= 3


def resolved(total, d):
    n = d.GetDimensions()[0]
    per = n // nb
    return block_mean(total, n, per)


res = []
for albedo in (0.9,):
    ref = mc_box(NR, 0.2, albedo, 0.0, light_r, PHOTONS)
    refb = block_mean(ref["total"], NR, 2)
    for f in ((0.5, 1.0, 2.0) if args.quick else (0.5, 1.0, 2.0, 4.0)):
        src = homogeneous(NR, 0.2, albedo, 0.0)
        init, fcc = solver(src, light_r, albedo=albedo, refinement=f)
        t_init = init_seconds(init)
        total, d = run_to(fcc, 40000, 1e-6)
        ee = errors(resolved(total, d), refb, mb, rb, (NR - 1) / 2)
        res.append(dict(refinement=f, dims=list(d.GetDimensions()), spacing=d.GetSpacing()[0],
                        iterations=int(field(d, "IterationsRun")), seconds=t_init + field(d, "FCCIterationSeconds"),
                        init_seconds=t_init, **ee))
        say("resolution x%g (%s, spacing %g): error %.3e / profile %.3e, %d iterations, %.1f s" % (
            f, res[-1]["dims"], res[-1]["spacing"], ee["error"], ee["profile"], res[-1]["iterations"], res[-1]["seconds"]))
        Delete(fcc)
        Delete(init)
        Delete(src)
RESULTS["resolution"] = res

presets = []
for acc, name in ((1, "Draft"), (2, "Balanced"), (3, "Reference")):
    for albedo in (0.9, 0.99):
        ref = mc_box(NR, 0.2, albedo, 0.0, light_r, PHOTONS if albedo < 0.99 else PHOTONS // 2)
        refb = block_mean(ref["total"], NR, 2)
        src = homogeneous(NR, 0.2, albedo, 0.0)
        init, fcc = solver(src, light_r, albedo=albedo, accuracy=acc)
        t_init = init_seconds(init)
        fcc.StartFrom = 1
        total, d = fetch_array(fcc, "TotalFluence")
        ee = errors(resolved(total, d), refb, mb, rb, (NR - 1) / 2)
        presets.append(dict(preset=name, albedo=albedo, dims=list(d.GetDimensions()),
                            iterations=int(field(d, "IterationsRun")), tolerance=field(d, "ToleranceUsed"),
                            seconds=t_init + field(d, "FCCIterationSeconds"), **ee))
        say("preset %-9s albedo %g: %s, error %.3e / profile %.3e, %d iterations, %.2f s" % (
            name, albedo, presets[-1]["dims"], ee["error"], ee["profile"], presets[-1]["iterations"], presets[-1]["seconds"]))
        Delete(fcc)
        Delete(init)
        Delete(src)
RESULTS["presets"] = presets

# ------------------------------------------------------------------ study 5: backend
backends = []
ref = mc_box(N, 0.2, 0.9, 0.0, light, PHOTONS)
m = mask_far([N] * 3, light)
for b in ("CPU", "OpenCL"):
    src = homogeneous(N, 0.2, 0.9, 0.0)
    init, fcc = solver(src, light, albedo=0.9, backend=b)
    t_init = init_seconds(init)
    total, d = run_to(fcc, 20000, 1e-6)
    backends.append(dict(backend=field(d, "FCCIterationBackend"), **errors(total, ref["total"], m, radius([N] * 3, light), (N - 1) / 2),
                         iterations=int(field(d, "IterationsRun")), seconds=t_init + field(d, "FCCIterationSeconds")))
    say("backend %s: error %.3e, %.2f s" % (backends[-1]["backend"], backends[-1]["error"], backends[-1]["seconds"]))
    Delete(fcc)
    Delete(init)
    Delete(src)
RESULTS["backends"] = backends

# ------------------------------------------------------------------ study 6: the Monte Carlo's own error
big = mc_box(N, 0.2, 0.9, 0.0, light, 4 * PHOTONS, seed=999)
m = mask_far([N] * 3, light)
mcs = []
for p in (PHOTONS // 200, PHOTONS // 50, PHOTONS // 10, PHOTONS // 3, PHOTONS):
    r_ = mc_box(N, 0.2, 0.9, 0.0, light, p, seed=777)
    t0 = time.time()
    mcs.append(dict(photons=p, seconds=r_["seconds"], **errors(r_["total"], big["total"], m, radius([N] * 3, light), (N - 1) / 2)))
    say("Monte Carlo %d photons: error %.3e against %d photons, %.2f s" % (p, mcs[-1]["error"], 4 * PHOTONS, r_["seconds"]))
RESULTS["montecarlo"] = mcs

json.dump(RESULTS, open(os.path.join(args.out, "study.json"), "w"), indent=1)

# ------------------------------------------------------------------ tables and plots
with open(os.path.join(args.out, "tables.md"), "w") as f:
    f.write("Machine: %s, %s, %d cores; CPU backend unless noted; %d^3 grid, spacing 1, sigma_t 0.2 "
            "(optical side %.1f); Monte Carlo %d photons.\n\n" % (RESULTS["machine"], RESULTS["cpu"],
                                                                  RESULTS["cores"], N, 0.2 * (N - 1), PHOTONS))
    f.write("Errors are point-wise / radial-profile (see docs/Accuracy.md).\n\n")
    f.write("| scene | after the initial approximation | after 20 iterations | converged (1e-6) | Monte Carlo noise (time) |\n|---|---|---|---|---|\n")
    for row in RESULTS["scenes"]:
        cells = []
        for k in ("initial", "20 iterations", "converged"):
            if k in row:
                cells.append("%.2e / %.2e (%.2f s%s)" % (row[k]["error"], row[k]["profile"], row[k]["seconds"],
                                                  ", %d its" % row[k]["iterations"] if k == "converged" else ""))
            else:
                cells.append("-")
        f.write("| %s | %s | %s | %s | %s |\n" % (row["scene"], *cells,
                "%.1e (%.1f s)" % (row["mc_noise"], row["mc_seconds"]) if row["mc_seconds"] else "exact"))
    f.write("\n| start | iterations to a residual of 1e-5 | time |\n|---|---|---|\n")
    for k, v in RESULTS["guess"].items():
        if k.endswith("(to 1e-5)"):
            f.write("| %s | %d | %.2f s |\n" % (k.replace(" (to 1e-5)", ""), v[0]["iterations"], v[0]["seconds"]))
    f.write("\n| grid refinement | grid | spacing | point-wise error | profile error | iterations | time |\n|---|---|---|---|---|---|---|\n")
    for r_ in RESULTS["resolution"]:
        f.write("| %gx | %s | %g | %.3e | %.3e | %d | %.1f s |\n" % (r_["refinement"], "x".join(map(str, r_["dims"])), r_["spacing"],
                                                          r_["error"], r_["profile"], r_["iterations"], r_["seconds"]))
    f.write("\n| preset | albedo | grid | tolerance | point-wise error | profile error | iterations | time |\n|---|---|---|---|---|---|---|---|\n")
    for p in RESULTS["presets"]:
        f.write("| %s | %g | %s | %g | %.3e | %.3e | %d | %.2f s |\n" % (p["preset"], p["albedo"], "x".join(map(str, p["dims"])),
                                                                p["tolerance"], p["error"], p["profile"], p["iterations"], p["seconds"]))
    f.write("\n| backend | point-wise error | profile error | iterations | time |\n|---|---|---|---|---|\n")
    for b in RESULTS["backends"]:
        f.write("| %s | %.3e | %.3e | %d | %.2f s |\n" % (b["backend"], b["error"], b["profile"], b["iterations"], b["seconds"]))
    f.write("\n| Monte Carlo photons | point-wise error (vs %d photons) | profile error | time |\n|---|---|---|---|\n" % (4 * PHOTONS))
    for p in RESULTS["montecarlo"]:
        f.write("| %d | %.3e | %.3e | %.2f s |\n" % (p["photons"], p["error"], p["profile"], p["seconds"]))

import matplotlib  # noqa: E402
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

fig, axes = plt.subplots(1, 2, figsize=(12, 5))
for ax, metric, title in zip(axes, ("error", "profile"), ("point-wise", "radial profile")):
    for k, pts in RESULTS["guess"].items():
        if k.endswith("(to 1e-5)"):
            continue
        ax.plot([p["seconds"] for p in pts], [p[metric] for p in pts], "o-" if "guess" in k else "s--", label="FCC, " + k)
    ax.plot([p["seconds"] for p in RESULTS["montecarlo"]], [p[metric] for p in RESULTS["montecarlo"]], "k^-",
            label="Monte Carlo (albedo 0.9), vs a 4x larger run")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time, s (%s, %d cores)" % (RESULTS["cpu"], RESULTS["cores"]))
    ax.set_ylabel("relative error of the total fluence vs Monte Carlo (%s)" % title)
    ax.set_title("%s error against time: %d^3 cube, sigma_t 0.2, g 0" % (title, N))
    ax.legend(fontsize=7)
fig.tight_layout()
fig.savefig(os.path.join(args.out, "study_error_vs_time.png"), dpi=110)

fig, ax = plt.subplots(figsize=(6, 4.5))
rs = RESULTS["resolution"]
ax.loglog([r_["spacing"] for r_ in rs], [r_["error"] for r_ in rs], "o-", label="point-wise error vs Monte Carlo")
ax.loglog([r_["spacing"] for r_ in rs], [r_["profile"] for r_ in rs], "s--", label="radial-profile error vs Monte Carlo")
for r_ in rs:
    ax.annotate("%.1f s" % r_["seconds"], (r_["spacing"], r_["error"]), fontsize=7)
ax.set_xlabel("grid spacing (world units; the cube's side is %d)" % NR)
ax.set_ylabel("relative L2 error, total fluence")
ax.set_title("Discretisation error: the same cube at 0.5x-%gx resolution" % rs[-1]["refinement"])
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(os.path.join(args.out, "resolution.png"), dpi=110)
say("wrote %s/study.json, tables.md, study_error_vs_time.png, resolution.png" % args.out)
