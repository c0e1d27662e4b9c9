"""The table of docs/Accuracy.md, "Images against Mitsuba 3", from the JSON that
Testing/Python/test_mitsuba_images.py writes (build/Testing/work/mitsuba_images.json; the
committed copy is docs/accuracy/mitsuba_images.json):

  python3 Examples/analysis/mitsuba_table.py docs/accuracy/mitsuba_images.json
"""
import json
import math
import sys

with open(sys.argv[1]) as f:
    results = json.load(f)


def systematic(error, noise):
    """the error left when the reference's own noise is taken out (added in quadrature)"""
    return math.sqrt(max(error ** 2 - noise ** 2, 0.0))


print("| scene | single scattering: L2 (reference noise) | full image: L2 (reference noise) | "
      "full image without the noise | image power, ours / Mitsuba | multiply scattered part, ours / Mitsuba |")
print("|---|---|---|---|---|---|")
for name, r in results.items():
    print("| %s | %.1f%% (%.1f%%) | %.1f%% (%.1f%%) | %.1f%% | %.3f | %.3f |" % (
        name, 100 * r["single"], 100 * r["mitsuba_noise_single"], 100 * r["full"], 100 * r["mitsuba_noise_full"],
        100 * systematic(r["full"], r["mitsuba_noise_full"]), r["power_ratio"], r["multiple_ratio"]))
