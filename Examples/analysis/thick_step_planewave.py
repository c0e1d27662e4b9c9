#!/usr/bin/env python3
"""Plane-wave analysis of the FCC update's in-scatter rules (docs/Accuracy.md, issue 13).

A plane wave L_e(x) = A_e exp(-kappa n.x) solves the converged update
    L_e = (1 - alpha) I_e + alpha a S + Q,   S = (1/12) sum_d [w I_d + (1 - w) L_d]
(isotropic scattering, no source, I_e = L_e(x - l omega_e)) when
    (alpha a / 12) sum_e (w u_e + 1 - w) / (1 - (1 - alpha) u_e) = 1,   u_e = exp(kappa l n.omega_e).
This script solves that for kappa (bisection), for the midpoint rule (w = 1/2), the upstream
rule (w = 1) and ThickStep (w = rteThickStepWeight(alpha), the same closed form as
Kernels/include/rte/physics/Transport.h), and prints kappa over the exact transport decay
constant (a / (2 k) ln((1 + k) / (1 - k)) = 1, k = kappa / sigma_t), for plane waves along an
axis and along (1, 1, 1). Pure Python, no dependencies.

    python3 Examples/analysis/thick_step_planewave.py [--out docs/accuracy/thick_step_planewave.txt]
"""
import argparse
import math


def directions():
    out = []
    for (i, j) in [(0, 1), (0, 2), (1, 2)]:
        for s1 in (1, -1):
            for s2 in (1, -1):
                v = [0.0, 0.0, 0.0]
                v[i] = s1 / math.sqrt(2.0)
                v[j] = s2 / math.sqrt(2.0)
                out.append(v)
    return out


DIRS = directions()


def dispersion(k, tau, albedo, w, n):
    """left side minus 1; k = kappa / sigma_t, tau = sigma_t l"""
    alpha = 1.0 - math.exp(-tau)
    beta = 1.0 - alpha
    s = 0.0
    for e in DIRS:
        u = math.exp(k * tau * sum(x * y for x, y in zip(e, n)))
        s += (w * u + 1.0 - w) / (1.0 - beta * u)
    return alpha * albedo / 12.0 * s - 1.0


def lattice_kappa(tau, albedo, w, n):
    # the left side grows with k from albedo < 1 at k = 0 to its pole where (1 - alpha) u_e = 1
    # for the direction most along n: k = 1 / max(n.omega_e)
    lo = 0.0
    hi = 0.999999 / max(sum(x * y for x, y in zip(e, n)) for e in DIRS)
    for _ in range(200):
        m = 0.5 * (lo + hi)
        if dispersion(m, tau, albedo, w, n) > 0.0:
            hi = m
        else:
            lo = m
    return lo


def exact_kappa(albedo):
    lo, hi = 1e-12, 1.0 - 1e-15
    for _ in range(200):
        m = 0.5 * (lo + hi)
        if albedo / (2.0 * m) * math.log((1.0 + m) / (1.0 - m)) - 1.0 > 0.0:
            hi = m
        else:
            lo = m
    return lo


MIN_WEIGHT = 0.02  # RTE_THICK_STEP_MIN_WEIGHT


def thick_step_weight(alpha):
    """rteThickStepWeight (Transport.h), in double"""
    if not alpha > 0.0:
        return 0.5
    if alpha >= 1.0:
        return MIN_WEIGHT
    tau = -math.log(1.0 - alpha)
    if tau < 0.1:
        return 0.5 - tau / 6.0 + tau ** 3 / 103.0
    b = (1.0 - alpha) / alpha
    w = (1.0 / (tau * tau) - 0.5 * b - b * b) / (0.5 + b)
    return min(0.5, max(MIN_WEIGHT, w))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="also write the table to this file")
    args = ap.parse_args()
    lines = ["decay constant of the converged update / exact transport's; rows: optical depth of a",
             "lattice step (sigma_t l); w: ThickStep's weight of the upstream radiance",
             "(Examples/analysis/thick_step_planewave.py)", ""]
    taus = (0.07, 0.28, 0.71, 1.41, 2.83, 5.0, 7.07, 14.1)
    for n_name, n in (("axis", [0.0, 0.0, 1.0]), ("(1,1,1)", [1 / math.sqrt(3.0)] * 3)):
        for albedo in (0.5, 0.9, 0.99):
            ke = exact_kappa(albedo)
            lines.append("albedo %.2f, n = %s: exact kappa %.4f sigma_t" % (albedo, n_name, ke))
            lines.append("  sigma_t*l  upstream  midpoint  ThickStep      w")
            for tau in taus:
                w = thick_step_weight(1.0 - math.exp(-tau))
                row = [lattice_kappa(tau, albedo, ww, n) / ke for ww in (1.0, 0.5, w)]
                lines.append("  %9.2f  %8.3f  %8.3f  %9.3f  %.3f" % (tau, row[0], row[1], row[2], w))
            lines.append("")
    text = "\n".join(lines)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
