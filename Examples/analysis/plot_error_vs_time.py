"""Plot the error-against-time benchmark (Testing/Reference/error_vs_time.py's JSON): per scene,
MCX at 1e5..1e7 photons and this project's media-term modes, L2 and mean per-voxel error against
wall time.

  python3 Examples/analysis/plot_error_vs_time.py docs/accuracy/h100/error_vs_time.json docs/accuracy/error_vs_time.png
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    src, dst = sys.argv[1], sys.argv[2]
    with open(src) as f:
        d = json.load(f)
    scenes = sorted(d["scenes"])
    fig, axes = plt.subplots(2, 1, figsize=(8, 8), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for si, name in enumerate(scenes):
        rows = d["scenes"][name]
        c = colors[si % len(colors)]
        mcx = [r for r in rows if r["method"].startswith("MCX")]
        for ax, key in zip(axes, ("l2", "mean_rel")):
            ax.plot([r["seconds"] for r in mcx], [100 * r[key] for r in mcx], "-o", color=c, ms=3,
                    label=name if key == "l2" else None)
            for r in rows:
                if r["method"].startswith("RTE"):
                    marker = "s" if "diffusion" in r["method"] else "^"
                    ax.plot([r["seconds"]], [100 * r[key]], marker, color=c, ms=6, mfc="none")
    for ax, label in zip(axes, ("total fluence, relative L2 (%)", "mean per-voxel error, 6 decades (%)")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[1].set_xlabel("wall time (s), %s" % d.get("gpu", ""))
    axes[0].legend(fontsize=7, ncol=3)
    axes[0].set_title("MCX (lines: 1e5, 1e6, 1e7 photons) vs this solver (squares: diffusion solve, "
                      "triangles: FCC iteration)", fontsize=9)
    fig.tight_layout()
    fig.savefig(dst, dpi=110)


if __name__ == "__main__":
    main()
