#!/usr/bin/env python3
"""A scaling model of the distributed FCC iteration (issue 19), checked against what this project
has measured, and its predictions for 8, 64 and 512 GPUs at 1024^3, 2048^3 and 4096^3 for z slabs
(what is built), 2-D pencils and 3-D blocks (not built). Writes docs/Scaling.md and
docs/scaling_model.json:

    python3 Kernels/bench/scaling_model.py [--out docs/Scaling.md] [--json docs/scaling_model.json]

Inputs (committed measurements): docs/benchmarks/h100-halo.json (1, 2, 4 slabs sharing one H100,
three grids, K = 1..16, rte_halo_bench), docs/halo_benchmark.json (mpirun -np 1, 2, 4 pvbatch on
the 2-core development VM, 128x128x64, K = 1..16), docs/benchmarks/h100-bench.json (the bare
sweep on one H100).

The model of one iteration on one rank, with K the HaloExchangePeriod:
    t_it   = t_sweep + (t_exchange + t_allreduce) / K
    t_sweep = t_point * (points of the rank)
    t_exchange = sum over the rank's messages of (latency + bytes / link bandwidth)
    t_allreduce = 2 ceil(log2 P) latency       (the residual, taken at each exchange)
and the iterations to a tolerance grow with K as light waits at the subdomain boundaries:
    iterations(K) = iterations(1) * (1 + (K - 1) / (2 T))
where T is the subdomain's thickness in lattice layers across the cut (light moves one layer per
iteration and waits on average (K - 1) / 2 iterations at each boundary it crosses, every T
layers). The time to a tolerance is iterations(K) * t_it; the best K minimises it.
"""
import argparse
import json
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))

HALO_DIRECTIONS = 12       # the exchange sends a boundary layer's 12 directions (Stages.cpp)
BYTES_PER_VALUE = 4
ITERATION_BYTES_PER_POINT = 168   # FCCIteration's memory per stored point on a GPU (docs/Memory.md
                                  # counts 180 with the CPU backend's cached in-scatter weights)
MARCH_BYTES_PER_WHOLE_POINT = 8   # InitialApproximation's ray-march field, whole grid, every rank
CARD_BYTES = 80e9
KS = [1, 2, 4, 8, 16, 32, 64]

# Link figures from the public specifications (per GPU, per direction):
#  * NVLink 4 on H100 SXM5: 900 GB/s total bidirectional per GPU (NVIDIA H100 Tensor Core GPU
#    datasheet, https://www.nvidia.com/en-us/data-center/h100/), so 450 GB/s each way;
#  * InfiniBand NDR: 400 Gb/s per port (InfiniBand Trade Association roadmap; NVIDIA ConnectX-7
#    / Quantum-2), 50 GB/s each way, one port per GPU as in an 8-GPU H100 node.
# The latencies are assumptions of this model (MPI over each link, software included), not
# specifications: 3 us within a node, 5 us across nodes.
LINKS = {
    "nvlink4": {"bandwidth": 450e9, "latency": 3e-6, "label": "NVLink 4 (450 GB/s each way, 3 us)"},
    "ib_ndr": {"bandwidth": 50e9, "latency": 5e-6, "label": "InfiniBand NDR (50 GB/s each way, 5 us)"},
}
GPUS_PER_NODE = 8


def load(path):
    with open(os.path.join(ROOT, path)) as f:
        return json.load(f)


def grid_dims(g):
    return [int(x) for x in g.split("x")] if isinstance(g, str) else [int(x) for x in g]


def iteration_factor(K, thickness):
    return 1.0 + (K - 1) / (2.0 * thickness)


# ---------------------------------------------------------------- parameters and checks
def fit_one_gpu(runs):
    """Slabs sharing one H100 (rte_halo_bench): the slabs' sweeps run on the same card, so a
    sweep costs t_point * N whatever the slab count; an exchange goes through the host
    (ReadLayer / WriteLayer) and is serialised on the card: E = c * (interfaces * 2 layers' bytes).
    t_point from the 1-slab runs, c from the K = 1 multi-slab runs; the K > 1 runs are the check."""
    by_grid = {}
    for r in runs:
        by_grid.setdefault(r["grid"], []).append(r)
    params = {}
    for g, rs in by_grid.items():
        nx, ny, nz = grid_dims(g)
        one = [r for r in rs if r["slabs"] == 1 and r["K"] == 1][0]
        t_point = one["ms_per_iteration"] * 1e-3 / (nx * ny * nz)
        params[g] = {"t_point": t_point, "iterations1": one["iterations"], "points": nx * ny * nz,
                     "layer_bytes": HALO_DIRECTIONS * BYTES_PER_VALUE * nx * ny, "nz": nz}
    # one host-staged cost per byte over all grids and slab counts (K = 1)
    num = den = 0.0
    for r in runs:
        if r["slabs"] > 1 and r["K"] == 1:
            p = params[r["grid"]]
            moved = (r["slabs"] - 1) * 2 * p["layer_bytes"]
            per_exchange = r["communication_seconds"] / r["iterations"]
            num += per_exchange * moved
            den += moved * moved
    seconds_per_byte = num / den
    rows = []
    for r in runs:
        p = params[r["grid"]]
        S, K = r["slabs"], r["K"]
        T = p["nz"] / S
        moved = (S - 1) * 2 * p["layer_bytes"]
        t_it = p["t_point"] * p["points"] + seconds_per_byte * moved / K
        its = p["iterations1"] * (iteration_factor(K, T) if S > 1 else 1.0)
        rows.append({"grid": r["grid"], "slabs": S, "K": K, "fitted": S == 1 or K == 1,
                     "iterations": r["iterations"], "iterations_model": its,
                     "seconds": r["seconds"], "seconds_model": its * t_it})
    return params, seconds_per_byte, rows


def fit_cpu(meta, runs):
    """mpirun pvbatch ranks on the 2-core VM: the ranks share the cores, so a sweep costs the
    1-rank sweep whatever the rank count; the exchange per iteration from the K = 1 runs of each
    rank count; K > 1 is the check."""
    nx, ny, nz = meta["dims"]
    one = [r for r in runs if r["ranks"] == 1 and r["K"] == 1][0]
    sweep = one["FCCIterationSeconds"] / one["IterationsRun"]
    exchange = {}
    for r in runs:
        if r["ranks"] > 1 and r["K"] == 1:
            exchange[r["ranks"]] = r["CommunicationSeconds"] / r["IterationsRun"]
    rows = []
    for r in runs:
        R, K = r["ranks"], r["K"]
        T = nz / R
        its = one["IterationsRun"] * (iteration_factor(K, T) if R > 1 else 1.0)
        t_it = sweep + (exchange.get(R, 0.0) / K)
        rows.append({"ranks": R, "K": K, "fitted": R == 1 or K == 1, "iterations": r["IterationsRun"],
                     "iterations_model": its, "seconds": r["FCCIterationSeconds"], "seconds_model": its * t_it})
    return sweep, exchange, rows


# ---------------------------------------------------------------- predictions
def decompose(N, P, kind):
    """Per rank: points, thickness across the cuts (layers), and the messages (bytes each)."""
    layer = HALO_DIRECTIONS * BYTES_PER_VALUE
    if kind == "slabs":
        if P > N:
            return None
        T = N / P
        faces = [layer * N * N] * 2
        edges = []
    elif kind == "pencils":
        p = round(math.sqrt(P))
        if p * p != P or p > N:
            return None
        T = N / p
        faces = [layer * (N / p) * N] * 4
        edges = [layer * N] * 4          # the (+-1, +-1, 0) directions cross an edge
    else:
        p = round(P ** (1.0 / 3.0))
        if p ** 3 != P or p > N:
            return None
        T = N / p
        faces = [layer * (N / p) ** 2] * 6
        edges = [layer * (N / p)] * 12    # no corners: every FCC direction has a zero component
    return {"points": N ** 3 / P, "thickness": T, "messages": faces + edges}


def exchange_time(messages, P, kind, link_within, link_across, host_staged_seconds_per_byte=None):
    """The slowest rank's exchange. Within a node (P <= 8) every message uses NVLink; across
    nodes a slab rank at a node boundary sends one face over InfiniBand, a pencil or block rank
    (neighbours in other nodes along most cuts) all but its within-node messages; the time is
    the messages' latencies plus the bytes over the link they use (one link per GPU and
    direction: messages on the same link do not overlap)."""
    if host_staged_seconds_per_byte is not None:
        return sum(messages) * host_staged_seconds_per_byte + len(messages) * link_across["latency"]
    if P <= GPUS_PER_NODE:
        return sum(link_within["latency"] + b / link_within["bandwidth"] for b in messages)
    if kind == "slabs":
        across, within = messages[:1], messages[1:]
    else:
        across, within = messages[: len(messages) - 1], messages[len(messages) - 1:]
    t_across = sum(link_across["latency"] + b / link_across["bandwidth"] for b in across)
    t_within = sum(link_within["latency"] + b / link_within["bandwidth"] for b in within)
    return max(t_across, t_within)


def predict(t_point, host_seconds_per_byte):
    out = []
    for N in (1024, 2048, 4096):
        for P in (8, 64, 512):
            for kind in ("slabs", "pencils", "blocks"):
                d = decompose(N, P, kind)
                if d is None:
                    out.append({"N": N, "P": P, "decomposition": kind, "feasible": False,
                                "why": "the rank count does not factor this way"})
                    continue
                memory = ITERATION_BYTES_PER_POINT * d["points"]
                fits = memory <= 0.9 * CARD_BYTES
                sweep = t_point * d["points"]
                allreduce = 2 * math.ceil(math.log2(P)) * (LINKS["nvlink4"]["latency"] if P <= GPUS_PER_NODE
                                                             else LINKS["ib_ndr"]["latency"])
                row = {"N": N, "P": P, "decomposition": kind, "feasible": fits,
                       "memory_per_gpu_GB": memory / 1e9, "thickness_layers": d["thickness"],
                       "sweep_ms": sweep * 1e3, "halo_MB": sum(d["messages"]) / 1e6}
                if not fits:
                    row["why"] = "%.0f GB per GPU for FCCIteration (80 GB cards)" % (memory / 1e9)
                for variant, host in (("direct", None), ("host_staged", host_seconds_per_byte)):
                    ex = exchange_time(d["messages"], P, kind, LINKS["nvlink4"], LINKS["ib_ndr"], host)
                    best = None
                    for K in KS:
                        per_useful = (sweep + (ex + allreduce) / K) * iteration_factor(K, d["thickness"])
                        if best is None or per_useful < best[1]:
                            best = (K, per_useful)
                    per_k1 = (sweep + ex + allreduce)
                    row[variant] = {"exchange_ms": ex * 1e3, "best_K": best[0],
                                    "efficiency_K1": sweep / per_k1, "efficiency_best": sweep / best[1]}
                out.append(row)
    return out


# ---------------------------------------------------------------- the document
def md_table(header, rows):
    s = "| " + " | ".join(header) + " |\n|" + "---|" * len(header) + "\n"
    for r in rows:
        s += "| " + " | ".join(str(x) for x in r) + " |\n"
    return s


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "Scaling.md"))
    ap.add_argument("--json", default=os.path.join(ROOT, "docs", "scaling_model.json"))
    args = ap.parse_args()

    h100 = load("docs/benchmarks/h100-halo.json")
    cpu = load("docs/halo_benchmark.json")
    bench = load("docs/benchmarks/h100-bench.json")
    params, host_spb, gpu_rows = fit_one_gpu(h100["runs"])
    cpu_sweep, cpu_exchange, cpu_rows = fit_cpu(cpu["meta"], cpu["runs"])
    bare = [r for r in bench["runs"] if r["backend"] == "CUDA" and r["grid"] == [512, 512, 512]][0]
    t_point_bare = bare["iteration_ms"] * 1e-3 / 512 ** 3
    t_point_filter = params["512x512x512"]["t_point"]
    preds = predict(t_point_bare, host_spb)

    def err(rows):
        e = [abs(r["seconds_model"] / r["seconds"] - 1.0) for r in rows if not r["fitted"]]
        ei = [abs(r["iterations_model"] / r["iterations"] - 1.0) for r in rows if not r["fitted"]]
        return max(e), sum(e) / len(e), max(ei), len(e)

    g_max, g_mean, g_it, g_n = err(gpu_rows)
    c_max, c_mean, c_it, c_n = err(cpu_rows)

    doc = []
    doc.append("# Scaling past one machine: a model of the distributed iteration\n")
    doc.append("Generated by `python3 Kernels/bench/scaling_model.py` from the committed measurements "
               "(`docs/benchmarks/h100-halo.json`, `docs/halo_benchmark.json`, "
               "`docs/benchmarks/h100-bench.json`); the numbers are in `docs/scaling_model.json`. "
               "No machine with several GPUs has been lent to this project, so the many-GPU figures "
               "are predictions, checked only against what one H100 and the 2-core VM measured. "
               "The H100 inputs were measured on 2026-12-13/15 with the midpoint in-scatter rule; "
               "the default since 2026-12-18 is the thick-step rule, whose sweep the CPU backend "
               "runs 1.28x slower (21.3 against 16.6 ms at 128x128x64, BENCHMARKS.md) and whose "
               "iteration counts are lower (171 against 247 at K = 1 on the VM's cloud); the H100 "
               "figures were not rerun (no GPU machine since).\n")
    doc.append("## The model\n")
    doc.append("One iteration on one rank, with K = HaloExchangePeriod:\n\n"
               "    t_it = t_sweep + (t_exchange + t_allreduce) / K\n"
               "    t_sweep = t_point x (points of the rank)\n"
               "    t_exchange = sum over its messages of (latency + bytes / bandwidth)\n"
               "    t_allreduce = 2 ceil(log2 P) x latency   (the residual, taken at each exchange)\n"
               "    iterations(K) = iterations(1) x (1 + (K - 1) / (2 T))\n\n"
               "T is the subdomain's thickness in lattice layers across the cut: light moves one layer "
               "per iteration and waits on average (K - 1) / 2 iterations at each boundary, met every "
               "T layers. The time to a tolerance is iterations(K) x t_it; the best K minimises it. "
               "A message is a boundary layer's 12 directions in float (what `RunFCCIteration` "
               "exchanges): 48 bytes per boundary point. The FCC directions all have one zero "
               "component, so blocks exchange faces and edges but no corners.\n")
    doc.append("## Parameters\n")
    doc.append(md_table(["parameter", "value", "from"], [
        ["t_point, bare sweep (H100)", "%.1f ps per point" % (t_point_bare * 1e12),
         "512^3, rte_bench (`h100-bench.json`): %.2f ms per sweep" % bare["iteration_ms"]],
        ["t_point, inside RunFCCIteration (H100)", "%.1f ps per point" % (t_point_filter * 1e12),
         "512^3, 1 slab, rte_halo_bench (`h100-halo.json`); the gap is issue 15's per-iteration host work"],
        ["host-staged exchange (H100, slabs sharing the card)", "%.2f ns per byte (%.2f GB/s)" % (host_spb * 1e9, 1e-9 / host_spb),
         "fitted to the K = 1 runs with 2 and 4 slabs, 3 grids: ReadLayer / WriteLayer through the host"],
        ["sweep on the VM (CPU, 2 cores)", "%.2f ms per iteration at 128x128x64" % (cpu_sweep * 1e3), "`halo_benchmark.json`, 1 rank"],
        ["exchange on the VM (mpirun, K = 1)", ", ".join("%d ranks %.2f ms" % (k, v * 1e3) for k, v in sorted(cpu_exchange.items())),
         "`halo_benchmark.json` (the ranks oversubscribe 2 cores: mostly waiting)"],
        ["NVLink 4 (within a node of 8)", LINKS["nvlink4"]["label"],
         "H100 SXM5 datasheet: 900 GB/s bidirectional per GPU; latency assumed"],
        ["InfiniBand NDR (across nodes)", LINKS["ib_ndr"]["label"],
         "NDR: 400 Gb/s per port, one port per GPU; latency assumed"],
        ["memory per point", "%d bytes (FCCIteration)" % ITERATION_BYTES_PER_POINT, "`docs/Memory.md`"],
    ]))
    doc.append("\n## Checked against what was measured\n")
    doc.append("The fits use the 1-slab runs (t_point) and the K = 1 runs (the exchange cost); every "
               "K > 1 run is a prediction, shown next to its measurement. On one H100 the slabs share "
               "the card, so the sweep time does not fall with slabs and the exchange is host-staged: "
               "this checks the K and iteration terms of the model and the cost of the exchange as "
               "built, not a multi-GPU speed-up.\n")
    doc.append("**One H100, 1-4 slabs** (rte_halo_bench, time to a residual of 1e-5): predictions for "
               "%d runs: time within %.0f%% (mean %.0f%%), iterations within %.0f%%.\n" % (g_n, 100 * g_max, 100 * g_mean, 100 * g_it))
    doc.append(md_table(["grid", "slabs", "K", "iterations (measured / model)", "seconds (measured / model)", "fitted"],
                        [[r["grid"], r["slabs"], r["K"], "%d / %.0f" % (r["iterations"], r["iterations_model"]),
                          "%.3f / %.3f" % (r["seconds"], r["seconds_model"]), "yes" if r["fitted"] else ""]
                         for r in gpu_rows]))
    doc.append("\n**The VM, mpirun -np 1-4 pvbatch** (128x128x64, CPU backend, 2 cores "
               "oversubscribed: a shape check): predictions for %d runs: time within %.0f%% (mean %.0f%%), "
               "iterations within %.0f%%.\n" % (c_n, 100 * c_max, 100 * c_mean, 100 * c_it))
    doc.append(md_table(["ranks", "K", "iterations (measured / model)", "seconds (measured / model)", "fitted"],
                        [[r["ranks"], r["K"], "%d / %.0f" % (r["iterations"], r["iterations_model"]),
                          "%.2f / %.2f" % (r["seconds"], r["seconds_model"]), "yes" if r["fitted"] else ""]
                         for r in cpu_rows]))
    doc.append("\n## Predictions: 8, 64, 512 GPUs at 1024^3, 2048^3, 4096^3\n")
    doc.append("Bare sweep time per point (the iteration once issue 15 removes the host work), 80 GB "
               "cards, 8 GPUs per node. *direct*: the halo goes device to device (NVLink within a node, "
               "GPUDirect RDMA over InfiniBand across nodes: not built); *host-staged*: through the "
               "host at the rate measured on one H100 (what is built). Efficiency: the sweep's share "
               "of the time per useful iteration (1 = no cost for communication or extra iterations).\n")
    rows = []
    for p in preds:
        if not p["feasible"]:
            rows.append([p["N"], p["P"], p["decomposition"], "-", "-", "-", "-", "-", p["why"]])
            continue
        d, h = p["direct"], p["host_staged"]
        rows.append([p["N"], p["P"], p["decomposition"], "%.1f" % p["memory_per_gpu_GB"], "%.0f" % p["thickness_layers"],
                     "%.2f" % p["sweep_ms"], "%.2f / %.2f" % (d["exchange_ms"], h["exchange_ms"]),
                     "%d: %.2f / %d: %.2f" % (d["best_K"], d["efficiency_best"], h["best_K"], h["efficiency_best"]),
                     "K 1: %.2f / %.2f" % (d["efficiency_K1"], h["efficiency_K1"])])
    doc.append(md_table(["N", "GPUs", "cut", "GB per GPU", "thickness (layers)", "sweep (ms)",
                         "exchange ms (direct / host-staged)", "best K: efficiency (direct / host-staged)", "at K = 1"], rows))

    # conclusions computed from the table
    def eff(N, P, kind, variant="direct"):
        for p in preds:
            if p["N"] == N and p["P"] == P and p["decomposition"] == kind and p["feasible"]:
                return p[variant]["efficiency_best"], p[variant]["best_K"]
        return None
    lines = []
    for N, P in ((2048, 512), (4096, 512), (1024, 512), (2048, 64)):
        s, b = eff(N, P, "slabs"), eff(N, P, "blocks")
        if s and b:
            lines.append("* %d^3 on %d GPUs: slabs %.2f (best K %d), blocks %.2f (best K %d), direct exchange."
                         % (N, P, s[0], s[1], b[0], b[1]))
    march = {N: MARCH_BYTES_PER_WHOLE_POINT * N ** 3 / 1e9 for N in (1024, 2048, 4096)}
    doc.append("\n## What it says\n")
    doc.append("\n".join(lines) + "\n")
    doc.append("* A thin slab costs twice: its exchange is a whole N^2 face whatever the slab count "
               "(the halo does not shrink as P grows), and its thickness T = N / P sets how much K "
               "slows convergence. Blocks cut both: their faces shrink as P^(2/3) and their "
               "thickness stays N / P^(1/3).\n")
    doc.append("* Host-staged exchanges (what is built) cost %.1f ns per byte (%.1f GB/s) as measured on "
               "one H100. That figure includes the slabs waiting for each other's sweeps on the shared "
               "card, so on separate cards host staging would be faster (PCIe 5 moves tens of GB/s): "
               "read the host-staged column as a bound from above. Even so, at 512 GPUs the exchange "
               "path, not the links, decides the efficiency: device-to-device exchange (issue 15) "
               "comes before more GPUs.\n" % (host_spb * 1e9, 1e-9 / host_spb))
    doc.append("* Memory: FCCIteration needs %d bytes per point, so 4096^3 does not fit on 64 GPUs; "
               "worse, InitialApproximation keeps the ray-march field of the whole grid on every rank "
               "(8 bytes per point: %.0f GB at 1024^3, %.0f GB at 2048^3, %.0f GB at 4096^3), so "
               "beyond about 2048^3 the initial approximation does not fit on any 80 GB card whatever "
               "the rank count: it must march on the distributed medium instead.\n"
               % (ITERATION_BYTES_PER_POINT, march[1024], march[2048], march[4096]))
    doc.append("\n## Limitations\n")
    doc.append("* No many-GPU measurement: the link figures are specifications, the latencies "
               "assumptions; overlap of exchange and sweep is not modelled (it would only help).\n"
               "* The iteration-count term is checked up to 4 slabs (T >= 16 layers) and K <= 16; "
               "thin subdomains (T of a few layers at 512 slabs) are an extrapolation.\n"
               "* The block decomposition is not built (issue 19's last item).\n")
    with open(args.out, "w") as f:
        f.write("\n".join(doc))
    with open(args.json, "w") as f:
        json.dump({"parameters": {"t_point_bare": t_point_bare, "t_point_filter": t_point_filter,
                                  "host_staged_seconds_per_byte": host_spb, "cpu_sweep": cpu_sweep,
                                  "cpu_exchange": cpu_exchange, "links": LINKS},
                   "check_one_gpu": gpu_rows, "check_cpu": cpu_rows, "predictions": preds}, f, indent=1)
    print("wrote %s and %s; one-H100 check: time within %.0f%% (mean %.0f%%) on %d predicted runs; "
          "VM check: within %.0f%% (mean %.0f%%) on %d" % (args.out, args.json, 100 * g_max, 100 * g_mean, g_n,
                                                        100 * c_max, 100 * c_mean, c_n))


if __name__ == "__main__":
    main()
