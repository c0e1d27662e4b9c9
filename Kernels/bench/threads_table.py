"""Medians of compare_threads.sh's runs (pool against OpenMP), as the Markdown table of BENCHMARKS.md."""
import glob
import json
import os
import statistics
import sys

d = sys.argv[1] if len(sys.argv) > 1 else "docs/benchmarks/threads"
rows = []
for v, label in (("pool", "own pool (RTE_THREADS=Pool)"), ("omp", "OpenMP (RTE_THREADS=OpenMP)")):
    bench = [json.load(open(f))["runs"][0] for f in sorted(glob.glob(os.path.join(d, "tp_%s_*.json" % v)))]
    accel = [json.load(open(f))["scenes"][0] for f in sorted(glob.glob(os.path.join(d, "ac_%s_*.json" % v)))]
    med = lambda xs: statistics.median(xs)
    rows.append((label, len(bench), med([b["initial_approximation_ms"] for b in bench]),
                 med([b["iteration_ms"] for b in bench]), med([b["fcc_iteration_ms"] for b in bench]),
                 len(accel), med([a["auto_seconds"] for a in accel])))
print("| threads | rte_bench runs | InitialApproximation ms | sweep ms | FCC iteration ms | rte_accel_bench runs | a099 accelerated solve s |")
print("|---|---:|---:|---:|---:|---:|---:|")
for r in rows:
    print("| %s | %d | %.0f | %.1f | %.1f | %d | %.3f |" % r)
