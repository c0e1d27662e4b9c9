/*
 * rte/physics/Lattice.h -- the lattice: constants, the types every kernel takes, vector helpers, the 12 FCC directions and the opacity of a step (paper eq. 2).
 * Part of rte/Physics.h (the one source of truth for the equations; conventions there), in the
 * same C subset for C++, OpenCL C and CUDA (rte/Portability.h).
 */
#ifndef RTE_PHYSICS_LATTICE_H
#define RTE_PHYSICS_LATTICE_H

#ifndef __OPENCL_VERSION__
#include "rte/Portability.h"
#endif

/* Number of discrete directions (FCC neighbours), paper section 3. */
#define RTE_NUM_DIRS 12
#define RTE_PI 3.14159265358979323846f
/* Solid-angle weight of one discrete direction: w = 4*pi/D. */
#define RTE_DIR_WEIGHT (4.0f * RTE_PI / 12.0f)

/* Phase table: for g in [-1,1] at RTE_PHASE_TABLE_SIZE uniform nodes, 5 kernel weights
 * (one per dot-product class 1, 1/2, 0, -1/2, -1) and the Henyey-Greenstein parameter gamma
 * that produced them. Built on the host by rte::BuildPhaseTable (PhaseTable.cpp). */
#define RTE_PHASE_TABLE_SIZE 401
#define RTE_PHASE_TABLE_STRIDE 6

/* Transmittance below which a render ray stops: the light that could still arrive from behind
 * is at most this fraction of the radiance there. 1e-8: with near-light scattering the glow
 * around a light inside a medium reached 1700x a pixel's value behind T = 1e-6, and the
 * pixel's dropped tail (0.17 %) made one rank's image differ from that of slabs, whose back
 * slab does not know the front's T (Distributed.Slabs, 3 layers on 4 ranks). */
#define RTE_RENDER_MIN_TRANSMITTANCE 1.0e-8f

typedef struct
{
  float x, y, z;
} RteVec3;

/* Grid geometry as the kernels see it, in solver units. For a distributed run the storage
 * holds the owned z layers plus one ghost layer towards each neighbouring slab. */
typedef struct
{
  int nx, ny, nz;   /* points stored along each axis (nz includes ghost layers)      */
  int kBegin, kEnd; /* owned layers [kBegin, kEnd) of the storage                    */
  int kGlobal;      /* global z index of storage layer 0                             */
  int nzGlobal;     /* number of z layers of the whole grid                          */
  float sx, sy, sz; /* spacing                                                       */
} RteLattice;

/* An isotropic point light: position relative to global grid point (0,0,0), and its radiant
 * intensity Phi0 = P / (4 pi) (normalised). */
typedef struct
{
  float x, y, z;
  float intensity;
} RteLight;

/* A pinhole or parallel camera; all vectors in solver units, relative to grid point 0. */
typedef struct
{
  RteVec3 eye, forward, right, up; /* forward/right/up orthonormal                  */
  float tanHalfAngle;              /* perspective: tan(view angle / 2)              */
  float parallelScale;             /* parallel: half height of the view             */
  int parallel;                    /* 1: parallel projection                        */
  int width, height;               /* image size in pixels                          */
} RteCamera;

/* Scalars every per-point body needs, passed by value to the kernels of each backend. */
typedef struct
{
  RteLattice lat;        /* the stored part of the lattice                                   */
  int uniformAnisotropy; /* 1: anisotropy[0] holds g for every point                         */
  int isotropic;         /* 1: g == 0 everywhere (the isotropic update applies)              */
  int inScatterRule;     /* RTE_INSCATTER_*: 1 midpoint, 0 upstream (the paper's), 2 thick step */
  int numLights;
  int diffusionGuess;    /* InitialApproximation: 1 start from diffusion, 0 from zero        */
  float marchStep;       /* InitialApproximation: ray-march step (solver units)              */
  int directOnly;        /* InitialApproximation: 1 the direct fluence and optical depths only
                          * (the source and guess are replaced afterwards: the collided source,
                          * the diffusion solve), 0 also the analytic source and guess */
} RteParams;

/* ------------------------------------------------------------------ small vector helpers */
RTE_FN RteVec3 rteVec3(float x, float y, float z)
{
  RteVec3 v;
  v.x = x;
  v.y = y;
  v.z = z;
  return v;
}
RTE_FN float rteDot(RteVec3 a, RteVec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
RTE_FN RteVec3 rteSub(RteVec3 a, RteVec3 b) { return rteVec3(a.x - b.x, a.y - b.y, a.z - b.z); }
RTE_FN RteVec3 rteAddScaled(RteVec3 a, RteVec3 b, float s)
{
  return rteVec3(a.x + s * b.x, a.y + s * b.y, a.z + s * b.z);
}
RTE_FN float rteLength(RteVec3 a) { return RTE_SQRT(rteDot(a, a)); }

/* ------------------------------------------------------------------ the FCC neighbour table
 * Direction d (0..11): pair = d/2 selects the plane (xy, xz, yz) and whether the two non-zero
 * components have equal (variant 0) or opposite (variant 1) signs; d%2 flips the whole offset,
 * so the opposite direction of d is d^1. All 12 offsets have integer length^2 = 2 (paper Fig. 2,
 * physics notes "The FCC lattice"). */
RTE_FN void rteDirectionOffset(int d, int* ox, int* oy, int* oz)
{
  int pair = d >> 1;
  int plane = pair >> 1;
  int sign = (d & 1) ? -1 : 1;
  int second = (pair & 1) ? -sign : sign;
  *ox = 0;
  *oy = 0;
  *oz = 0;
  if (plane == 0)
  {
    *ox = sign;
    *oy = second;
  }
  else if (plane == 1)
  {
    *ox = sign;
    *oz = second;
  }
  else
  {
    *oy = sign;
    *oz = second;
  }
}

/* Which coordinate plane direction d lies in: 0 = xy, 1 = xz, 2 = yz. */
RTE_FN int rteDirectionPlane(int d) { return d >> 2; }

/* Dot-product class of two lattice directions: the nominal unit directions have dot products
 * 1, 1/2, 0, -1/2, -1 (class 0..4; multiplicities 1, 4, 2, 4, 1). */
RTE_FN int rteDotClass(int d, int e)
{
  int ax, ay, az, bx, by, bz;
  rteDirectionOffset(d, &ax, &ay, &az);
  rteDirectionOffset(e, &bx, &by, &bz);
  return 2 - (ax * bx + ay * by + az * bz);
}

/* Physical unit vector and length of lattice step d for spacing (sx,sy,sz). For a cubic grid
 * every step has length sqrt(2)*s; for non-cubic spacing the steps of the three planes differ. */
RTE_FN RteVec3 rteDirectionVector(int d, float sx, float sy, float sz, float* length)
{
  int ox, oy, oz;
  rteDirectionOffset(d, &ox, &oy, &oz);
  RteVec3 v = rteVec3((float)ox * sx, (float)oy * sy, (float)oz * sz);
  float len = rteLength(v);
  *length = len;
  return rteVec3(v.x / len, v.y / len, v.z / len);
}

/* Length of a lattice step in each plane (xy, xz, yz). */
RTE_FN void rtePlaneStepLengths(float sx, float sy, float sz, float* stepLength)
{
  stepLength[0] = RTE_SQRT(sx * sx + sy * sy);
  stepLength[1] = RTE_SQRT(sx * sx + sz * sz);
  stepLength[2] = RTE_SQRT(sy * sy + sz * sz);
}

/* ------------------------------------------------------------------ opacity (paper eq. 2)
 * alpha = 1 - exp(-sigma_t * Delta), evaluated without cancellation for tiny optical depths
 * (a series below 1e-3) so that alpha -> sigma_t*Delta as it should. */
RTE_FN float rteOpacity(float sigmaT, float length)
{
  float x = sigmaT * length;
  if (x < 1.0e-3f)
  {
    return x * (1.0f - x * (0.5f - x * (1.0f / 6.0f)));
  }
  return 1.0f - RTE_EXP(-x);
}

/* Opacities of the three plane step lengths at one point. */
RTE_FN void rtePlaneOpacities(float sigmaT, const float* stepLength, float* alpha)
{
  alpha[0] = rteOpacity(sigmaT, stepLength[0]);
  alpha[1] = rteOpacity(sigmaT, stepLength[1]);
  alpha[2] = rteOpacity(sigmaT, stepLength[2]);
}

#endif /* RTE_PHYSICS_LATTICE_H */
