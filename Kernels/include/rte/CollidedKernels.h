/*
 * rte/CollidedKernels.h -- the flux of a point light's direct light through one lattice face
 * (rte/Collided.h), written once for the host's collided source (Collided.cpp) and a device's
 * (Backend::CollidedFaceFluxes; the CUDA backend runs one thread per face around it).
 *
 * Compiled as C++ and CUDA C++ (rte/Portability.h), in double. The sub-patch refinement is the
 * recursion of rte/Collided.h's description, evaluated with an explicit stack that adds the
 * four quarters of a patch in the order the recursive sum P1 + P2 + P3 + P4 does, so that the
 * host's sums keep their bits.
 */
#ifndef RTE_COLLIDED_KERNELS_H
#define RTE_COLLIDED_KERNELS_H

#include "rte/Portability.h"

#if !defined(__OPENCL_VERSION__) && !defined(__CUDACC__)
#include <math.h>
#endif

/* The geometry the face fluxes share (global solver coordinates): the spacings, the stored
 * lattice's dims, the slab's z offset, the light (moved off the face planes), the domain box,
 * the light's intensity, and the dims of the tau / l field (the stored lattice). */
typedef struct
{
  double S[3];
  int Dims[3];
  int KOffset;
  double L[3];
  double Lo[3], Hi[3];
  double Phi0;
} RteCollidedGeometry;

/* The deepest refinement of a sub-patch (rte/Collided.h) */
#define RTE_COLLIDED_MAX_DEPTH 14

/* F(u, v) of the rectangle solid angle: atan(u v / (d sqrt(u^2 + v^2 + d^2))). */
RTE_FN double rteCornerTerm(double d, double u, double v)
{
  return atan(u * v / (d * sqrt(u * u + v * v + d * d)));
}

/* Solid angle of the rectangle [u1, u2] x [v1, v2] of a plane at signed distance d */
RTE_FN double rteRectangleSolidAngle(double d, double u1, double u2, double v1, double v2)
{
  if (d == 0.0)
    return 0.0;
  return rteCornerTerm(d, u2, v2) - rteCornerTerm(d, u1, v2) - rteCornerTerm(d, u2, v1) +
    rteCornerTerm(d, u1, v1);
}

/* tau / l at storage coordinates (u, v, w), trilinear in the stored points, clamped to them */
RTE_FN void rteCollidedAxis(double t, int n, int* i, double* f)
{
  const double top = (double)(n - 1);
  t = t > 0.0 ? (top < t ? top : t) : 0.0; /* NaN too */
  const int fl = (int)floor(t), last = n - 2 > 0 ? n - 2 : 0;
  *i = last < fl ? last : fl;
  *f = n > 1 ? t - *i : 0.0;
}
RTE_FN double rteCollidedRatioAt(const double* r, const int* dims, double u, double v, double w)
{
  int i, j, k;
  double fx, fy, fz;
  rteCollidedAxis(u, dims[0], &i, &fx);
  rteCollidedAxis(v, dims[1], &j, &fy);
  rteCollidedAxis(w, dims[2], &k, &fz);
  const int nx = dims[0], ny = dims[1], nz = dims[2];
  const int di = nx > 1 ? 1 : 0;
  const RteIndex dj = ny > 1 ? nx : 0;
  const RteIndex dk = nz > 1 ? (RteIndex)nx * ny : 0;
  const RteIndex p = ((RteIndex)k * ny + j) * nx + i;
  const double c00 = r[p] + fx * (r[p + di] - r[p]);
  const double c10 = r[p + dj] + fx * (r[p + dj + di] - r[p + dj]);
  const double c01 = r[p + dk] + fx * (r[p + dk + di] - r[p + dk]);
  const double c11 = r[p + dk + dj] + fx * (r[p + dk + dj + di] - r[p + dk + dj]);
  const double c0 = c00 + fy * (c10 - c00);
  const double c1 = c01 + fy * (c11 - c01);
  return c0 + fz * (c1 - c0);
}

/* Length of the part inside the box [lo, hi] of the segment from `from` to `to`. */
RTE_FN double rteLengthInside(const double* from, const double* to, const double* lo, const double* hi)
{
  double a = 0.0, b = 1.0, len2 = 0.0;
  for (int c = 0; c < 3; ++c)
  {
    const double d = to[c] - from[c];
    len2 += d * d;
    if (fabs(d) < 1e-300)
    {
      if (from[c] < lo[c] || from[c] > hi[c])
        return 0.0;
      continue;
    }
    double ta = (lo[c] - from[c]) / d, tb = (hi[c] - from[c]) / d;
    if (ta > tb)
    {
      const double t = ta;
      ta = tb;
      tb = t;
    }
    a = a < ta ? ta : a; /* std::max(a, ta) */
    b = tb < b ? tb : b; /* std::min(b, tb) */
  }
  return b > a ? (b - a) * sqrt(len2) : 0.0;
}

/* Sub-patches per face edge by the distance of the face from the light, in face sizes. */
RTE_FN int rteCollidedSubdivision(double distanceInSteps)
{
  if (distanceInSteps > 16.0)
    return 1;
  if (distanceInSteps > 6.0)
    return 2;
  if (distanceInSteps > 2.0)
    return 4;
  return 16;
}

/* Solid angle times e^-tau over the sub-patch [u1, u2] x [v1, v2] (relative to the light) of
 * the plane at coordinate x (distance d) normal to axis a: a sub-patch close to the light
 * compared with its size is split in four, up to RTE_COLLIDED_MAX_DEPTH times; one more than a
 * quarter of a mean free path across, up to 3 times while its light is not negligible. */
RTE_FN double rteCollidedPatch(const RteCollidedGeometry* g, const double* ratio, int a, int b, int c,
                               double x, double d, double u1, double u2, double v1, double v2)
{
  /* one entry per depth: the patch, the next quarter to visit, the sum of those visited */
  double box[RTE_COLLIDED_MAX_DEPTH + 1][4];
  double sum[RTE_COLLIDED_MAX_DEPTH + 1];
  int next[RTE_COLLIDED_MAX_DEPTH + 1];
  int depth = 0;
  box[0][0] = u1;
  box[0][1] = u2;
  box[0][2] = v1;
  box[0][3] = v2;
  next[0] = -1; /* not evaluated yet */
  double value = 0.0;
  for (;;)
  {
    double* p = box[depth];
    if (next[depth] < 0)
    {
      /* first visit: split or evaluate */
      double X[3];
      X[a] = x;
      X[b] = g->L[b] + 0.5 * (p[0] + p[1]);
      X[c] = g->L[c] + 0.5 * (p[2] + p[3]);
      const double r0 = rteCollidedRatioAt(ratio, g->Dims, X[0] / g->S[0], X[1] / g->S[1],
                                           X[2] / g->S[2] - g->KOffset);
      const double du = p[1] - p[0], dv = p[3] - p[2];
      const double size = du < dv ? dv : du; /* std::max(du, dv) */
      const double r = sqrt(d * d + 0.25 * (p[0] + p[1]) * (p[0] + p[1]) + 0.25 * (p[2] + p[3]) * (p[2] + p[3]));
      const double tau = rteLengthInside(g->L, X, g->Lo, g->Hi) * r0;
      if (depth < RTE_COLLIDED_MAX_DEPTH && (r < 2.0 * size || (depth < 3 && r0 * size > 0.25 && tau < 20.0)))
      {
        next[depth] = 0;
        sum[depth] = 0.0;
      }
      else
      {
        const double omega = rteRectangleSolidAngle(d, p[0], p[1], p[2], p[3]);
        value = omega == 0.0 ? 0.0 : omega * exp(-(tau < 0.0 ? 0.0 : tau)); /* std::max(tau, 0.0) */
        /* a leaf: hand its value up */
        for (;;)
        {
          if (depth == 0)
            return value;
          --depth;
          sum[depth] = next[depth] == 1 ? value : sum[depth] + value;
          if (next[depth] < 4)
            break;
          value = sum[depth]; /* all four quarters done: this patch's value goes up */
        }
        continue;
      }
    }
    /* visit quarter next[depth]: (u1, um, v1, vm), (um, u2, v1, vm), (u1, um, vm, v2), (um, u2, vm, v2) */
    const int q = next[depth]++;
    const double um = 0.5 * (p[0] + p[1]), vm = 0.5 * (p[2] + p[3]);
    double* cq = box[depth + 1];
    cq[0] = (q & 1) ? um : p[0];
    cq[1] = (q & 1) ? p[1] : um;
    cq[2] = (q & 2) ? vm : p[2];
    cq[3] = (q & 2) ? p[3] : vm;
    ++depth;
    next[depth] = -1;
  }
}

/* The flux along +a through face (u, v) (u along b, v along c) of the plane at coordinate x */
RTE_FN double rteCollidedFaceFlux(const RteCollidedGeometry* g, const double* ratio, int a, int b, int c,
                                  double x, int u, int v)
{
  const double* s = g->S;
  const double d = x - g->L[a];
  const double vc = (v + (c == 2 ? g->KOffset : 0)) * s[c];
  const double uc = (u + (b == 2 ? g->KOffset : 0)) * s[b];
  const double du = uc - g->L[b], dv = vc - g->L[c];
  const double smax = s[b] < s[c] ? s[c] : s[b]; /* std::max(s[b], s[c]) */
  const double dist = sqrt(d * d + du * du + dv * dv) / smax;
  const int m = rteCollidedSubdivision(dist);
  const double hu = s[b] / m, hv = s[c] / m;
  double total = 0.0;
  for (int q = 0; q < m; ++q)
  {
    const double v1 = dv - 0.5 * s[c] + q * hv;
    for (int o = 0; o < m; ++o)
    {
      const double u1 = du - 0.5 * s[b] + o * hu;
      total += rteCollidedPatch(g, ratio, a, b, c, x, d, u1, u1 + hu, v1, v1 + hv);
    }
  }
  return g->Phi0 * total;
}

#endif /* RTE_COLLIDED_KERNELS_H */
