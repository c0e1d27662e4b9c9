/*
 * rte/Physics.h -- the one source of truth for the equations.
 *
 * Everything here compiles as C++ (CPU backend), OpenCL C 1.2 and CUDA C++ (see
 * rte/Portability.h). A backend adds only the loop or launch around these functions.
 * Equation numbers refer to the paper in shared/seed/paper.txt ("the paper"); derivations
 * and conventions are in docs/Physics.md.
 *
 * Units inside the solver are normalised (see rte/Problem.h): lengths are in units of the
 * smallest grid spacing, powers in units of the strongest light. Every quantity here is
 * therefore O(1) whatever the world units, which keeps float arithmetic safe for spacings
 * from 1e-6 to 1e6 and light powers from 1e-30 to 1e30.
 *
 * Conventions
 *  - Lattice: the points of the (local) grid, index p = (k*ny + j)*nx + i.
 *  - Directions: the 12 FCC neighbour offsets (+-1,+-1,0) and permutations, numbered so that
 *    the opposite of direction d is d^1 (rteDirectionOffset).
 *  - Radiance fields on the lattice are stored direction-major ("SoA"): value(d,p) = f[d*N+p].
 *  - Phase functions P(mu) take mu = dot(incoming propagation dir, outgoing propagation dir).
 */
#ifndef RTE_PHYSICS_H
#define RTE_PHYSICS_H

/* The equations by stage (each part includes the one before it):
 *   rte/physics/Lattice.h    constants, kernel types, the 12 FCC directions, opacity (eq. 2)
 *   rte/physics/Phase.h      the phase function (Henyey-Greenstein, its 12-direction kernel)
 *   rte/physics/Transport.h  the iteration (eq. 10), media fluence, energy balance
 *   rte/physics/Marching.h   the direct term (eqs. 5-7), the initial approximation (eqs. 8-9)
 *   rte/physics/Render.h     the volume render
 *   rte/physics/PerPoint.h   the per-point bodies the backends launch */
#ifndef __OPENCL_VERSION__
#include "rte/physics/PerPoint.h"
#endif

#endif /* RTE_PHYSICS_H */
