"""Energy balance on a homogeneous scattering cube (albedo 0.9): power absorbed inside plus
power leaving through the boundary equals the emitted power within 3%.

The source hands the media term exactly the scattered part of the direct light's collisions
(rte/Collided.h); what is left is the media term's own discretisation error on this lattice
(0.14 mean free paths per step): measured 2.3% (before the exact source, 1.3%, with an
undercounted source and an over-weighted point sum of the direct absorption cancelling).

Computed here from the output arrays, independently of the solver's own bookkeeping:
  absorbed, direct = (1 - albedo) * (P - escaped, direct): in a homogeneous medium the direct
                    light's collisions are what does not escape uncollided (exact; a sum of
                    sigma_a * DirectFluence * V over the points would carry the midpoint rule's
                    error at the light's 1/r^2)
  absorbed, media = sum sigma_a * MediaFluence * V               (V: voxel volume)
  escaped, direct = P * (1/4pi) int exp(-sigma_t d(omega)) domega (quadrature over the sphere)
  escaped, media  = sum over boundary points and directions d whose neighbour is outside of
                    w * L_d * V * sigma_t / alpha_d                (the beam power of eq. 10)
"""
import numpy as np
from paraview.simple import *  # noqa: F401,F403
import rtetest

args = rtetest.parse_args()
rtetest.load_plugin(args.plugin, globals())

n, sigma, albedo, power = 32, 0.1, 0.9, 1.0
light = [15.3, 15.6, 16.2]
scene = RTEScene(Scene="Homogeneous cube", Dimensions=[n, n, n], HomogeneousExtinction=sigma,
                 HomogeneousAlbedo=albedo)
init = RTEInitialApproximation(Input=scene, ExtinctionArray=["POINTS", "Extinction"], Albedo=albedo,
                               LightPosition=light, LightPower=power)
fcc = RTEFCCIteration(Input=init, NumberOfIterations=3000, Tolerance=1e-7)
out = rtetest.fetch(fcc)
print("iterations %d, residual %.2e, stop %s" % (rtetest.field_value(out, "IterationsRun"),
      rtetest.field_value(out, "FinalResidual"), rtetest.field_value(out, "StopReason")))

V = 1.0
sigma_a = sigma * (1 - albedo)
media = rtetest.point_array(out, "MediaFluence")
lo, hi = [-0.5] * 3, [n - 0.5] * 3
direct_escaped = power * rtetest.direct_escape_fraction(light, lo, hi, sigma)
absorbed = (1 - albedo) * (power - direct_escaped) + np.sum(sigma_a * media * V)

L = rtetest.point_array(out, "MediaRadiance").reshape(n, n, n, 12)  # [k, j, i, d]
w = 4 * np.pi / 12
media_escaped = 0.0
step = np.sqrt(2.0)
alpha = 1 - np.exp(-sigma * step)
beam = w * V * sigma / alpha
idx = np.arange(n)
for d, (ox, oy, oz) in enumerate(rtetest.direction_offsets(out)):
    outside = np.zeros((n, n, n), dtype=bool)
    ii = idx[None, None, :] + ox
    jj = idx[None, :, None] + oy
    kk = idx[:, None, None] + oz
    outside |= (ii < 0) | (ii >= n)
    outside |= (jj < 0) | (jj >= n)
    outside |= (kk < 0) | (kk >= n)
    media_escaped += beam * L[..., d][outside].sum()

balance = absorbed + direct_escaped + media_escaped
err = abs(balance - power) / power
print("emitted %.5f; absorbed %.5f, escaped %.5f (direct %.5f, media %.5f)"
      % (power, absorbed, direct_escaped + media_escaped, direct_escaped, media_escaped))
rtetest.check(err < 0.03, "absorbed + escaped = emitted", "%.2e" % err, "3e-2")
rtetest.finish()
