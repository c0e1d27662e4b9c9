// rte/Collided.h -- the power the direct light loses in each lattice cell (its first
// collisions: absorbed + scattered), exactly conserving, wherever the light sits.
//
// By the divergence theorem the direct light's collisions in a cell are what its flux carries
// in through the cell's six faces minus what it carries out, plus the light's power when the
// light is inside the cell. The flux of an isotropic point light of intensity Phi0 through a
// patch is Phi0 * (solid angle of the patch) * exp(-tau) for the optical depth tau of the patch
// from the light. Each face is computed once and shared by the two cells on its sides, so the
// sum over the cells is the emitted power minus what leaves the domain uncollided, to rounding,
// for a light on a lattice point, a cell corner, a face, the boundary or outside the volume.
// (A point sample sigma_t * Phi0 e^-tau / r^2 * V misses the collisions within about a mean free
// path of the light: 56-86 % of them were counted before.)
//
// Faces are split into sub-patches, finer near the light (16 x 16 within 2 steps, 4 x 4 within
// 6, 2 x 2 within 16, whole faces beyond, and split further where a sub-patch is close to the
// light for its size or optically thick); each sub-patch's solid angle is exact (the closed
// form for a rectangle) and its optical depth is tau/l interpolated trilinearly from the lattice
// points times its exact l, the length of the ray from the light inside the domain (tau/l, the
// mean extinction along the ray, is smooth even next to the light and at the face where the
// light of an outside source enters, where tau itself is not). Host code in double precision.
#pragma once

#include "rte/Problem.h"

#include <string>
#include <vector>

namespace rte
{
class Backend; // rte/Backend.h

struct CollidedResult
{
  std::vector<double> power; // per stored point: the direct light's collisions in its cell (solver units)
  double escaped = 0.0;      // uncollided power leaving through the domain's faces (owned cells)
  double entered = 0.0;      // uncollided power entering through the domain's faces (owned cells)
  bool facesOnDevice = false; // the face fluxes came from the backend's device
  std::string deviceNote;     // why the device asked for did not compute them (a failure; empty otherwise)
};

// Face fluxes go to a device only for lights within this many smallest spacings of the domain:
// a face's solid angle is a difference of arctangents of nearly equal values, which cancel as
// (face size / distance)^2, so the device's arctangent (2 ulp, against the host's correctly
// rounded one) moves a far light's fluxes by more than the backends agree to (1.0e-4 at 1e6
// spacings, measured on the H100; about 1e-16 (distance / size)^2 in general: 1e-8 at this bound).
constexpr double kDeviceFaceFluxMaxDistance = 1e4;

// For light `light` of `problem`, from the optical depths `opticalDepth` (numLights per stored
// point, interleaved, as InitialApproximation returns them). With `device`, the face fluxes
// (rteCollidedFaceFlux, rte/CollidedKernels.h: one per face, the bulk of the work) are computed
// on that backend's device where it can (Backend::CollidedFaceFluxes) and the light is within
// kDeviceFaceFluxMaxDistance of the domain, else on the host's threads; the cells' sums are the
// host's either way.
CollidedResult CollidedPower(const Problem& problem, const std::vector<float>& opticalDepth,
                             int light, Backend* device = nullptr);

// Solid angle of the rectangle [u1, u2] x [v1, v2] of a plane at signed distance d from the
// light along the plane's normal (u, v relative to the foot of the perpendicular); it has the
// sign of d, so that Phi0 times it is the flux through the rectangle along the normal.
double RectangleSolidAngle(double d, double u1, double u2, double v1, double v2);

} // namespace rte
