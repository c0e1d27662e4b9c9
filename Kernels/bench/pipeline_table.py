#!/usr/bin/env python3
"""The BENCHMARKS.md table of rte_pipeline_bench runs, before / after per stage, from the console
log run_device_pipeline.sh writes (pipeline.log: "== before|after, SIZE, round R" headers, then
rte_pipeline_bench's lines).

    python3 Kernels/bench/pipeline_table.py docs/benchmarks/pipeline-2026-12-22/run5-*/pipeline.log

Per grid, step and tree: the range over the rounds of the warm runs (scene -> image: each round's
passes after the first, which carries the CUDA context's warm-up; every light move)."""
import re
import sys

FIELDS = [("problem", "problem"), ("march", "march"), ("collided", "collided source"),
          ("guess", "media guess"), ("InitialApproximation", "InitialApproximation"),
          ("FCCIteration", "FCCIteration"), ("render", "render"), ("total", "total")]


def parse(path):
    runs = {}
    tree = size = None
    for line in open(path):
        h = re.match(r"== (before|after), (\S+), round (\d+)", line)
        if h:
            tree, size = h.group(1), h.group(2)
            continue
        m = re.match(r"(scene->image|light move)\s+(\d+)\s+(.*)", line)
        if not m or tree is None:
            continue
        rest = m.group(3)
        row = {k: float(re.search(r"\b%s\s+([\d.]+)" % k, rest).group(1)) for k, _ in FIELDS}
        row["its"] = int(re.search(r"\(\s*(\d+) its", rest).group(1))
        step = "scene → image" if m.group(1) == "scene->image" else "light move → image"
        if step == "scene → image" and m.group(2) == "1":
            continue  # the warm-up pass
        runs.setdefault((size, step, tree), []).append(row)
    return runs


def rng(v, fmt="%.0f"):
    lo, hi = fmt % min(v), fmt % max(v)
    return lo if lo == hi else lo + "-" + hi


def main(path):
    runs = parse(path)
    print("| grid | step | tree | " + " | ".join(f[1] + " ms" for f in FIELDS) + " | iterations |")
    print("|---|---|---|" + "---:|" * (len(FIELDS) + 1))
    sizes = sorted({k[0] for k in runs}, key=lambda s: [int(x) for x in s.split("x")])
    for size in sizes:
        for step in ("scene → image", "light move → image"):
            for tree in ("before", "after"):
                rows = runs.get((size, step, tree))
                if rows:
                    print("| %s | %s | %s | %s | %s |" % (size.replace("x", "×"), step, tree,
                          " | ".join(rng([r[k] for r in rows]) for k, _ in FIELDS),
                          rng([r["its"] for r in rows], "%d")))


if __name__ == "__main__":
    main(sys.argv[1])
