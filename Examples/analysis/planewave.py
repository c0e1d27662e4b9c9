"""Plane-wave analysis of discrete transport schemes on the 12 FCC directions (issue 13).

In an infinite homogeneous medium (isotropic scattering, albedo a, sigma_t = 1) the slowest
decaying mode of a scheme is exp(-kappa n.x); this finds kappa for each scheme and direction n
and prints it relative to the exact transport value (the root of a/(2k) ln((1+k)/(1-k)) = 1).
Schemes, one lattice step Delta = sqrt(2) h, tau = sigma_t Delta, E = exp(-tau):
  upstream : L_p = (1 - alpha) I + alpha a S(I)                 (the paper's eq. 10)
  midpoint : L_p = (1 - alpha) I + alpha a S((I + L)/2)         (this project's iteration)
  linear   : the step's source linear between q and p, integrated exactly along the step
  quadratic: the source quadratic through q, p and the downstream neighbour r, integrated
             exactly (thick-diffusion limit: L = S - dS/ds / sigma_t + d2S/ds2 / sigma_t^2)
  S12      : the 12 directions with no spatial error (the angular error alone)
  S26      : 26 directions (6 faces, 12 edges, 8 corners of the cube; Lebedev degree-7 weights)
Usage: python3 Examples/analysis/planewave.py > docs/accuracy/planewave.txt
"""
import itertools

import numpy as np
from scipy.optimize import brentq

OFF = np.array([v for v in itertools.product((-1, 0, 1), repeat=3) if sum(map(abs, v)) == 2], float)
DIRS = OFF / np.sqrt(2.0)
D26, W26 = [], []
for v in itertools.product((-1, 0, 1), repeat=3):
    m = sum(map(abs, v))
    if m:
        D26.append(np.array(v, float) / np.sqrt(m))
        W26.append({1: 1 / 21, 2: 4 / 105, 3: 27 / 840}[m])
D26, W26 = np.array(D26), np.array(W26)


def exact(a):
    return brentq(lambda k: a / (2 * k) * np.log((1 + k) / (1 - k)) - 1, 1e-9, 1 - 1e-12)


def angular(a, n, dirs, w):
    mu = dirs @ n
    return brentq(lambda k: a * np.sum(w / (1 - k * mu)) - 1, 1e-9, 1 / mu.max() - 1e-9)


def scheme(a, n, tl, kind):
    D = tl  # sigma_t = 1: the step's optical thickness is its length
    tau = tl
    mu = DIRS @ n
    E = np.exp(-tau)
    al = 1 - E
    m0, m1, m2 = 1 - E, (1 - E * (1 + tau)) / tau, (2 - E * (tau * tau + 2 * tau + 2)) / tau ** 2

    def F(k):
        f = np.exp(k * D * mu)  # upstream / here
        if kind == "upstream":
            return al * a * np.mean(f / (1 - E * f)) - 1
        if kind == "midpoint":
            return al * a * np.mean((1 + f) / (2 * (1 - E * f))) - 1
        if kind == "linear":
            G = m0 - (1 - f) * m1
        else:
            G = m0 - (1 / f - f) / 2 * m1 + (1 / f - 2 + f) / 2 * m2
        return a * np.mean(G / (1 - E * f)) - 1

    kmax = min(tau / (D * mu.max()) * 0.999999, 50)
    ks = np.linspace(1e-9, kmax, 20000)
    v = np.array([F(k) for k in ks])
    i = np.where(np.sign(v[:-1]) != np.sign(v[1:]))[0]
    return brentq(F, ks[i[0]], ks[i[0] + 1]) if len(i) else np.nan


def main():
    normals = {"z": np.array([0, 0, 1.0]), "(1,1,1)": np.array([1, 1, 1.0]) / np.sqrt(3)}
    steps = (0.28, 0.71, 1.41, 2.83, 7.07, 14.1)
    print("decay constant / exact transport's; rows: optical thickness of a lattice step")
    for a in (0.5, 0.9, 0.99):
        ke = exact(a)
        for label, n in normals.items():
            print("\nalbedo %.2f, n = %s: exact kappa %.4f sigma_t; S12 %.3f, S26 %.3f (angular error alone)"
                  % (a, label, ke, angular(a, n, DIRS, np.full(12, 1 / 12)) / ke, angular(a, n, D26, W26) / ke))
            print("  sigma_t*l  upstream midpoint linear quadratic")
            for tl in steps:
                print("  %8.2f   %7.3f  %7.3f %6.3f %8.3f" % (tl, *[scheme(a, n, tl, k) / ke for k in
                                                                  ("upstream", "midpoint", "linear", "quadratic")]))


if __name__ == "__main__":
    main()
