"""check() and finish(): the one way the tests report a measured value against its tolerance.
Imported by rtetest.py (the pvbatch tests) and by the drivers that run under Debian's python3 or
pvpython (no ParaView import here).
"""
import sys

FAILURES = []


def check(condition, what, measured, tolerance):
    status = "ok  " if condition else "FAIL"
    print("%s %s: measured %s, tolerance %s" % (status, what, measured, tolerance))
    sys.stdout.flush()
    if not condition:
        FAILURES.append(what)


def finish():
    if FAILURES:
        print("%d check(s) failed: %s" % (len(FAILURES), "; ".join(FAILURES)))
        sys.exit(1)
    print("all checks passed")


def rel(a, b):
    """Relative L2 distance of a from b (numpy arrays)."""
    import numpy as np
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))
