#include "rte/Collided.h"
#include "rte/Backend.h"
#include "rte/CollidedKernels.h"

#include "cpu/ThreadPool.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace rte
{
double RectangleSolidAngle(double d, double u1, double u2, double v1, double v2)
{
  return rteRectangleSolidAngle(d, u1, u2, v1, v2);
}

namespace
{
// CollidedPower as named steps over the geometry they share: the light in solver coordinates,
// the domain box, the optical-depth field; then the power into the light's own cell and the
// flux through every face, axis by axis.
class CollidedCalculation
{
public:
  CollidedCalculation(const Problem& problem, const std::vector<float>& opticalDepth, int light,
                      Backend* device)
    : Problem_(problem), Lat(problem.lattice), Light(light), Device(device), Pool(ThreadPool::DefaultThreads(0))
  {
    const RteLattice& lat = this->Lat;
    RteCollidedGeometry& g = this->G;
    g.S[0] = lat.sx;
    g.S[1] = lat.sy;
    g.S[2] = lat.sz;
    g.Dims[0] = lat.nx;
    g.Dims[1] = lat.ny;
    g.Dims[2] = lat.nz;
    g.KOffset = lat.kGlobal;
    const RteLight& l = problem.lights[static_cast<std::size_t>(light)];
    g.Phi0 = l.intensity;
    this->PlaceLight(l);
    // the domain box (global solver coordinates)
    for (int a = 0; a < 3; ++a)
      g.Lo[a] = -0.5 * g.S[a];
    g.Hi[0] = (lat.nx - 0.5) * g.S[0];
    g.Hi[1] = (lat.ny - 0.5) * g.S[1];
    g.Hi[2] = (lat.nzGlobal - 0.5) * g.S[2];
    this->MakeRatioField(opticalDepth);
  }

  CollidedResult Run()
  {
    CollidedResult out;
    out.power.assign(this->Problem_.StoredPoints(), 0.0);
    this->AddLightCell(out);
    // the face fluxes on the backend's device where it has them, else here
    std::vector<double> flux[3];
    if (this->Device && this->DistanceToDomain() <= kDeviceFaceFluxMaxDistance)
    {
      const Status st = this->Device->CollidedFaceFluxes(this->G, this->Ratio, flux);
      out.facesOnDevice = st.Ok();
      if (!st && st.code != ErrorCode::BackendUnavailable)
        out.deviceNote = "the face fluxes were computed on the host: " + st.message;
    }
    // one axis at a time on the host (8 bytes per face, released after its deposit)
    for (int a = 0; a < 3; ++a)
    {
      if (!out.facesOnDevice)
        flux[a] = this->FaceFluxes(a);
      this->DepositFaceFluxes(a, flux[a], out);
      std::vector<double>().swap(flux[a]);
    }
    // rounding can leave a cell of a vacuum or an unlit corner a hair below zero
    this->ForLayers(this->Lat.nz, [&](int k) {
      const std::size_t layer = static_cast<std::size_t>(this->Lat.nx) * this->Lat.ny;
      for (std::size_t q = 0; q < layer; ++q)
        out.power[k * layer + q] = std::max(out.power[k * layer + q], 0.0);
    });
    return out;
  }

private:
  // f(k) for k in [0, count) on the pool's threads (each k writes its own part of the output)
  template <typename F>
  void ForLayers(int count, const F& f) const
  {
    this->Pool.ParallelFor(static_cast<std::size_t>(std::max(count, 0)), 1,
                           [&](std::size_t b0, std::size_t b1, int) {
                             for (std::size_t k = b0; k < b1; ++k)
                               f(static_cast<int>(k));
                           });
  }

  // the light's distance from the domain box (0 inside), solver units
  double DistanceToDomain() const
  {
    double d2 = 0.0;
    for (int a = 0; a < 3; ++a)
    {
      const double out = std::max(this->G.Lo[a] - this->G.L[a], std::max(this->G.L[a] - this->G.Hi[a], 0.0));
      d2 += out * out;
    }
    return std::sqrt(d2);
  }

  // the light in global solver coordinates; one lying on a face plane is moved just inside
  // the cell above the plane, so that its power is counted in exactly one cell
  void PlaceLight(const RteLight& l)
  {
    double* L = this->G.L;
    L[0] = l.x;
    L[1] = l.y;
    L[2] = l.z;
    for (int a = 0; a < 3; ++a)
    {
      const double t = L[a] / this->G.S[a] + 0.5;
      if (std::fabs(t - std::round(t)) < 1e-5)
        L[a] += 2e-5 * this->G.S[a];
    }
  }

  // tau per unit length along the ray from the light to each stored point
  void MakeRatioField(const std::vector<float>& opticalDepth)
  {
    const RteLattice& lat = this->Lat;
    const int numLights = static_cast<int>(this->Problem_.lights.size());
    const RteCollidedGeometry& g = this->G;
    this->Ratio.resize(this->Problem_.StoredPoints());
    this->ForLayers(lat.nz, [&](int k) {
      for (int j = 0; j < lat.ny; ++j)
        for (int i = 0; i < lat.nx; ++i)
        {
          const std::size_t p = (static_cast<std::size_t>(k) * lat.ny + j) * lat.nx + i;
          const double X[3] = { i * g.S[0], j * g.S[1], (k + lat.kGlobal) * g.S[2] };
          const double len = rteLengthInside(g.L, X, g.Lo, g.Hi);
          this->Ratio[p] = len > 1e-4
            ? opticalDepth[p * numLights + this->Light] / len
            : this->Problem_.extinction[p];
        }
    });
  }

  // the light's own cell (if this slab owns it) receives the whole emitted power
  void AddLightCell(CollidedResult& out) const
  {
    int c[3] = { 0, 0, 0 };
    bool inside = true;
    for (int a = 0; a < 3; ++a)
    {
      // in double first: a light far outside would overflow the int
      const double t = std::floor(this->G.L[a] / this->G.S[a] + 0.5) - (a == 2 ? this->G.KOffset : 0);
      inside = inside && t >= 0.0 && t < this->G.Dims[a];
      if (inside)
        c[a] = static_cast<int>(t);
    }
    if (inside)
      out.power[(static_cast<std::size_t>(c[2]) * this->Lat.ny + c[1]) * this->Lat.nx + c[0]] +=
        4.0 * M_PI * this->G.Phi0;
  }

  // flux[f][v][u] through every face of the planes normal to axis a, the planes shared out
  // among the pool's threads
  std::vector<double> FaceFluxes(int a) const
  {
    const int b = (a + 1) % 3, c = (a + 2) % 3; // the face's two in-plane axes
    const RteCollidedGeometry& g = this->G;
    const int planes = g.Dims[a] + 1;
    const std::size_t faces = static_cast<std::size_t>(g.Dims[b]) * g.Dims[c];
    std::vector<double> flux(static_cast<std::size_t>(planes) * faces, 0.0);
    // rows of faces (plane f, row v) on the pool's threads: the planes near the light cost most
    this->ForLayers(planes * g.Dims[c], [&](int row) {
      const int f = row / g.Dims[c], v = row % g.Dims[c];
      const double x = (f - 0.5 + (a == 2 ? g.KOffset : 0)) * g.S[a];
      for (int u = 0; u < g.Dims[b]; ++u)
        flux[static_cast<std::size_t>(f) * faces + static_cast<std::size_t>(v) * g.Dims[b] + u] =
          rteCollidedFaceFlux(&g, this->Ratio.data(), a, b, c, x, u, v);
    });
    return flux;
  }

  // each face once: out of the cell below, into the cell above (each cell gathers its two
  // faces along a, the lower one first, as a pass over the faces in order adds them); the
  // domain's boundary faces count what escapes and what enters
  void DepositFaceFluxes(int a, const std::vector<double>& flux, CollidedResult& out) const
  {
    const RteLattice& lat = this->Lat;
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const int* dims = this->G.Dims;
    const std::size_t faces = static_cast<std::size_t>(dims[b]) * dims[c];
    auto face = [&](int f, int u, int v) {
      return flux[static_cast<std::size_t>(f) * faces + static_cast<std::size_t>(v) * dims[b] + u];
    };
    this->ForLayers(lat.nz, [&](int k) {
      for (int j = 0; j < lat.ny; ++j)
        for (int i = 0; i < lat.nx; ++i)
        {
          const int idx[3] = { i, j, k };
          const std::size_t p = (static_cast<std::size_t>(k) * lat.ny + j) * lat.nx + i;
          out.power[p] += face(idx[a], idx[b], idx[c]);
          out.power[p] -= face(idx[a] + 1, idx[b], idx[c]);
        }
    });
    // the boundary planes, face by face in order
    const int planes[2] = { 0, dims[a] };
    for (int f : planes)
    {
      const bool boundaryLow = a == 2 ? (f + this->G.KOffset == 0) : f == 0;
      const bool boundaryHigh = a == 2 ? (f + this->G.KOffset == lat.nzGlobal) : f == dims[a];
      for (int v = 0; v < dims[c]; ++v)
        for (int u = 0; u < dims[b]; ++u)
        {
          const double F = face(f, u, v);
          int idx[3];
          idx[b] = u;
          idx[c] = v;
          auto owned = [&](int along) {
            idx[a] = along;
            return idx[2] >= lat.kBegin && idx[2] < lat.kEnd;
          };
          if (f > 0 && boundaryHigh && owned(f - 1))
            (F > 0 ? out.escaped : out.entered) += std::fabs(F);
          if (f < dims[a] && boundaryLow && owned(f))
            (F < 0 ? out.escaped : out.entered) += std::fabs(F);
        }
    }
  }

  const Problem& Problem_;
  const RteLattice Lat;
  const int Light;
  Backend* Device;
  RteCollidedGeometry G{};
  std::vector<double> Ratio; // tau / l at the stored points (rteCollidedRatioAt)
  mutable ThreadPool Pool;
};
} // namespace

CollidedResult CollidedPower(const Problem& problem, const std::vector<float>& opticalDepth,
                             int light, Backend* device)
{
  if (problem.StoredPoints() == 0)
    return CollidedResult{}; // a slab that owns no layers
  return CollidedCalculation(problem, opticalDepth, light, device).Run();
}

} // namespace rte
