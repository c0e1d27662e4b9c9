"""The solver against MCX on the reference scenes of Testing/Reference/mcx_scenes.py (issue 13):
64^3 voxels of 1 mm, one isotropic point light, vacuum boundary; references of 1e8 photons each
in Testing/Data/MCX/ (generated on the device machine with pmcx; see that module).

For every scene it runs the core's command-line solver (rte_solve, no ParaView) to convergence
(relative residual 1e-5, at most 4000 iterations) and prints, next to the issue's targets:
  * l2: the total fluence's relative L2 error over the medium's voxels at least 3 voxels from
    the light (energy-weighted: sqrt(sum (phi - ref)^2 / sum ref^2));
  * mean_rel: the mean of |phi - ref| / ref over the voxels at least 3 from the light whose
    reference lies within 6 decades of the peak there and whose Monte Carlo standard error is
    below 2 % (so that the Monte Carlo's own noise does not dominate a 5 % target);
  * absorbed: the absorbed power, the direct light's (1 - albedo of its collisions) plus
    sigma_a * MediaFluence * V over the voxels, against MCX's own absorbed fraction, relative.
The solver gives point values at the voxel centres; MCX gives voxel averages. Both are compared
as they are: beyond 3 voxels from the light the difference of the two is below 1 % here.

With --check the script fails when a scene's error exceeds its regression bound (BOUNDS below:
about 1.25x what was measured when the bound was set, so that a change that makes the physics
worse fails; the bounds are NOT the issue's targets, which are printed beside them and recorded
as met or not in the JSON). --json writes every number.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "Reference"))
import mcx_scenes  # noqa: E402

TARGETS = {"l2": 0.05, "mean_rel": 0.05, "absorbed": 0.01}
# How the media term is computed (rte_solve arguments):
MODES = {
    # the FCC iteration to convergence from the diffusion solve's guess (the default pipeline:
    # near-light scattering of the light's own cell, TransportCorrection Auto, and since
    # 2026-12-22 the per-decade stopping test, StoppingTest Decades)
    "iterated": [],
    # the numerical diffusion solve alone (InitialApproximation's guess, no iteration)
    "diffusion": ["--iterations", "0"],
    # the FCC iteration bootstrapped from the diffusion solve (rte/Diffusion.h)
    "bootstrap": ["--bootstrap"],
    # the FCC iteration from the analytic guess of eqs. 8-9 (the same fixed point as "iterated")
    "analytic": ["--guess", "analytic"],
    # the FCC iteration without near-light scattering (NearLightCells -1: every first collision
    # scattered by the lattice; the default before 2026-12-18)
    "no_near_light": ["--near-light", "-1"],
    # the FCC iteration with the midpoint in-scatter rule (InScatterQuadrature Midpoint, the
    # default before the thick-step rule of 2026-12-18)
    "midpoint": ["--quadrature", "midpoint"],
}
# mode -> scene -> (l2, mean_rel, |absorbed|) regression bounds, set on 2026-12-15 from the CPU
# backend's runs (docs/accuracy/mcx_scenes_<mode>.json) at about 1.25x the measured errors, and
# at the 1 % target for the absorbed power where that is met; tissue_g09 and two_layers on
# 2026-12-18 with the transport correction (TransportCorrection Auto: g 0.9 and 0.8).
BOUNDS = {
    # 2026-12-18, the default pipeline (the thick-step in-scatter rule, near-light scattering of
    # the light's own cell), about 1.25x the errors of docs/accuracy/mcx_scenes_iterated.json
    "iterated": {
        "albedo050": (0.178, 0.506, 0.01),
        "albedo090": (0.096, 0.127, 0.01),
        "albedo099": (0.041, 0.052, 0.01),
        "fog_thin_g06": (0.357, 0.387, 0.058),
        "inclusion": (0.07, 0.149, 0.027),
        "light_outside": (0.077, 0.088, 0.033),
        "smoke_thin": (0.097, 0.176, 0.011),
        "thin_albedo090": (0.142, 0.129, 0.01),
        "tissue_g09": (0.119, 0.141, 0.01),
        "two_layers": (0.131, 0.104, 0.01),
        "void_near_light": (0.226, 0.213, 0.01),
    },
    # the midpoint rule (the default before the thick-step rule): the bounds the default pipeline
    # had before it, 2026-12-18 (docs/accuracy/mcx_scenes_midpoint.json)
    "midpoint": {
        "albedo050": (0.21, 0.88, 0.01),
        "albedo090": (0.12, 1.56, 0.01),
        "albedo099": (0.20, 0.49, 0.03),
        "inclusion": (0.22, 1.23, 0.037),
        "light_outside": (0.22, 0.35, 0.10),
        "thin_albedo090": (0.142, 0.13, 0.01),
        "tissue_g09": (0.127, 0.39, 0.01),
        "two_layers": (0.132, 0.423, 0.01),
        "void_near_light": (0.23, 1.32, 0.01),
        "smoke_thin": (0.097, 0.175, 0.011),
        "fog_thin_g06": (0.36, 0.39, 0.057),
    },
}
# without near-light scattering (with the thick-step rule), 2026-12-18, about 1.25x
BOUNDS["no_near_light"] = {
    "albedo050": (0.359, 0.623, 0.01),
    "albedo090": (0.166, 0.131, 0.01),
    "albedo099": (0.075, 0.06, 0.01),
    "fog_thin_g06": (0.511, 0.416, 0.059),
    "inclusion": (0.429, 0.4, 0.027),
    "light_outside": (0.077, 0.088, 0.033),
    "smoke_thin": (0.167, 0.196, 0.012),
    "thin_albedo090": (0.266, 0.153, 0.01),
    "tissue_g09": (0.285, 0.25, 0.01),
    "two_layers": (0.276, 0.202, 0.01),
    "void_near_light": (0.448, 0.473, 0.01),
}
BOUNDS["analytic"] = BOUNDS["iterated"]
# diffusion and bootstrap: 2026-12-18, with near-light scattering (NearLightCells 0, the default)
BOUNDS["diffusion"] = {
    "albedo050": (0.085, 0.41, 0.01),
    "albedo090": (0.072, 0.135, 0.01),
    "albedo099": (0.023, 0.015, 0.01),
    "inclusion": (0.014, 0.023, 0.01),
    "light_outside": (0.054, 0.215, 0.124),
    "thin_albedo090": (0.135, 0.058, 0.01),
    "tissue_g09": (0.023, 0.058, 0.01),
    "two_layers": (0.029, 0.039, 0.01),
    "void_near_light": (0.098, 0.174, 0.01),
    "smoke_thin": (0.067, 0.12, 0.069),
    "fog_thin_g06": (0.47, 0.77, 0.65),
}
# 2026-12-18, with the thick-step rule (the bootstrap gathers with it), about 1.25x
BOUNDS["bootstrap"] = {
    "albedo050": (0.214, 0.751, 0.01),
    "albedo090": (0.14, 0.667, 0.01),
    "albedo099": (0.125, 0.303, 0.01),
    "fog_thin_g06": (0.36, 0.393, 0.055),
    "inclusion": (0.145, 0.388, 0.01),
    "light_outside": (0.051, 0.274, 0.095),
    "smoke_thin": (0.098, 0.179, 0.011),
    "thin_albedo090": (0.154, 0.149, 0.01),
    "tissue_g09": (0.148, 0.3, 0.01),
    "two_layers": (0.159, 0.241, 0.014),
    "void_near_light": (0.283, 0.574, 0.017),
}


def metrics(phi, ref, rel_sem, st, alb, light, absorbed, ref_absorbed):
    n = ref.shape[0]
    z, y, x = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    d = np.sqrt((x - light[0]) ** 2 + (y - light[1]) ** 2 + (z - light[2]) ** 2)
    m = (d >= 3.0) & (st > 0)
    l2 = float(np.sqrt(((phi - ref)[m] ** 2).sum() / (ref[m] ** 2).sum()))
    peak = float(ref[m].max())
    m6 = m & (ref >= 1e-6 * peak) & (rel_sem < 0.02)
    mean_rel = float(np.mean(np.abs(phi[m6] - ref[m6]) / ref[m6]))
    return {"l2": l2, "mean_rel": mean_rel, "mean_rel_voxels": int(m6.sum()),
            "absorbed": absorbed, "mcx_absorbed": ref_absorbed,
            "absorbed_rel": absorbed / ref_absorbed - 1.0}


def refine_factor(extra):
    return int(extra[extra.index("--refine") + 1]) if "--refine" in extra else 1


def run_scene(name, solver, backend, work, extra):
    st, alb, g, light, desc = mcx_scenes.scene(name)
    ref = np.load(os.path.join(HERE, "..", "Data", "MCX", name + ".npz"))
    n = st.shape[0]
    med = os.path.join(work, name + ".f32")
    np.concatenate([st.ravel(), alb.ravel(), g.ravel()]).astype("<f4").tofile(med)
    out = os.path.join(work, name + ".out.f32")
    js = os.path.join(work, name + ".json")
    cmd = [solver, "--dims", str(n), str(n), str(n), "--medium", med, "--light"] + \
        [repr(float(c)) for c in light] + ["--backend", backend, "--iterations", "4000",
                                          "--tolerance", "1e-5", "--out", out, "--json", js] + extra
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError("%s failed (%d): %s %s" % (" ".join(cmd), p.returncode, p.stdout, p.stderr))
    raw = np.fromfile(out, dtype="<f4").astype(float)
    f = refine_factor(extra)
    if f > 1:
        # the refined grid's cells tile the MCX voxels: average the f^3 points of each
        m = n * f
        phi = raw[: m ** 3].reshape(n, f, n, f, n, f).mean(axis=(1, 3, 5))
    else:
        phi = raw[: n ** 3].reshape(st.shape)
    with open(js) as f:
        info = json.load(f)
    absorbed = (info["direct_absorbed"] + info["media_absorbed_from_fluence"]) / info["emitted"]
    r = metrics(phi, ref["fluence"].astype(float), ref["rel_sem"].astype(float), st, alb, light,
                absorbed, float(ref["absorbed"]))
    r.update(description=desc, iterations=info["iterations"], stop=info["stop"],
             seconds=info["seconds"], backend=info["backend"],
             media_absorbed=info["media_absorbed"] / info["emitted"],
             direct_balance=(info["direct_collided"]) / info["emitted"])
    return r


def markdown_table(specs):
    """Columns l2 / mean_rel / absorbed for each LABEL=JSON, a row per scene."""
    runs = []
    for spec in specs:
        label, path = spec.split("=", 1)
        with open(path) as f:
            runs.append((label, json.load(f)))
    head = "| scene | " + " | ".join("%s: L2 / mean rel. / absorbed" % l for l, _ in runs) + " |"
    rows = [head, "|---|" + "---|" * len(runs)]
    for name in sorted(runs[0][1]["scenes"]):
        cells = []
        for _, r in runs:
            s = r["scenes"].get(name)
            cells.append("%.1f%% / %.1f%% / %+.2f%%" % (100 * s["l2"], 100 * s["mean_rel"],
                                                        100 * s["absorbed_rel"]) if s else "-")
        rows.append("| %s | %s |" % (name, " | ".join(cells)))
    return "\n".join(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--solver", required=True, help="the rte_solve executable")
    ap.add_argument("--backend", default="CPU")
    ap.add_argument("--scenes", nargs="*", default=sorted(mcx_scenes.SCENES))
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--check", action="store_true", help="fail beyond the regression bounds")
    ap.add_argument("--work", default=None)
    ap.add_argument("--mode", default="iterated", choices=sorted(MODES),
                    help="how the media term is computed (MODES above)")
    ap.add_argument("--solver-args", default="", help="more rte_solve arguments")
    ap.add_argument("--refine", type=int, default=1,
                    help="solve on the grid refined this many times per axis and compare the mean of "
                         "each MCX voxel's points (no regression bounds apply)")
    ap.add_argument("--markdown", nargs="+", metavar=("LABEL=JSON", "..."),
                    help="print a Markdown table of earlier --json results (no solving)")
    a = ap.parse_args()
    if a.markdown:
        print(markdown_table(a.markdown))
        return 0
    work = a.work or tempfile.mkdtemp(prefix="rte_mcx_")
    os.makedirs(work, exist_ok=True)
    results, failures = {}, []
    print("mode %s (rte_solve %s)" % (a.mode, " ".join(MODES[a.mode] + a.solver_args.split())))
    print("%-16s %6s %8s %9s %10s %6s  (targets: l2 %.0f%%, mean_rel %.0f%%, absorbed %.0f%%)"
          % ("scene", "l2", "mean_rel", "absorbed", "iterations", "s", 100 * TARGETS["l2"],
             100 * TARGETS["mean_rel"], 100 * TARGETS["absorbed"]))
    for name in a.scenes:
        extra = MODES[a.mode] + a.solver_args.split() + (["--refine", str(a.refine)] if a.refine > 1 else [])
        r = run_scene(name, a.solver, a.backend, work, extra)
        r["targets_met"] = {"l2": r["l2"] <= TARGETS["l2"], "mean_rel": r["mean_rel"] <= TARGETS["mean_rel"],
                            "absorbed": abs(r["absorbed_rel"]) <= TARGETS["absorbed"]}
        results[name] = r
        bound = BOUNDS.get(a.mode, {}).get(name) if a.refine == 1 else None
        line = "%-16s %5.1f%% %7.1f%% %+8.2f%% %10d %6.1f" % (
            name, 100 * r["l2"], 100 * r["mean_rel"], 100 * r["absorbed_rel"], r["iterations"], r["seconds"])
        if bound:
            ok = r["l2"] <= bound[0] and r["mean_rel"] <= bound[1] and abs(r["absorbed_rel"]) <= bound[2]
            line += "  bound %.0f%%/%.0f%%/%.1f%% %s" % (100 * bound[0], 100 * bound[1], 100 * bound[2],
                                                         "ok" if ok else "FAIL")
            if not ok:
                failures.append(name)
        print(line, flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"backend": a.backend, "mode": a.mode, "refine": a.refine,
                       "solver_args": MODES[a.mode] + a.solver_args.split(),
                       "targets": TARGETS, "bounds": BOUNDS.get(a.mode, {}), "scenes": results}, f,
                      indent=1)
    if a.check and failures:
        print("beyond the regression bounds: " + ", ".join(failures))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
