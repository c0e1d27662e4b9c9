// rte/Problem.h -- host-side description of a radiative transfer problem (no VTK).
//
// A Scene is what a user gives, in world units. A Problem is the same scene in solver units
// (lengths in units of the smallest spacing, powers in units of the strongest light) as the
// kernels of every backend consume it. Fields on the lattice are plain float vectors with
// typed wrappers so that the compiler, not convention, keeps them apart.
#pragma once

#include "rte/Physics.h"
#include "rte/Status.h"

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace rte
{

// Geometry of the lattice in world units: dims points, the world position of point (0,0,0)
// and the spacing. Point (i,j,k) is at origin + (i,j,k)*spacing.
struct GridGeometry
{
  std::array<int, 3> dims{ { 0, 0, 0 } };
  std::array<double, 3> origin{ { 0.0, 0.0, 0.0 } };
  std::array<double, 3> spacing{ { 1.0, 1.0, 1.0 } };

  std::size_t PointCount() const
  {
    return static_cast<std::size_t>(dims[0]) * static_cast<std::size_t>(dims[1]) *
      static_cast<std::size_t>(dims[2]);
  }
  // the smallest of the three spacings: the solver's unit of length
  double SmallestSpacing() const
  {
    return std::min(spacing[0], std::min(spacing[1], spacing[2]));
  }
};

// An isotropic point light in world units; power in watts (or any power unit: the outputs
// are in the same unit per world-unit^2).
struct PointLight
{
  std::array<double, 3> position{ { 0.0, 0.0, 0.0 } };
  double power = 1.0;
};

// Optical properties per lattice point, in world units. An empty albedo or anisotropy vector
// means "uniform", with the value in uniformAlbedo / uniformAnisotropy. The arrays may cover a
// range of z layers only (a slab and its ghost layers in a distributed run): they then start at
// layer firstLayer and hold size / (nx * ny) layers.
struct Medium
{
  int firstLayer = 0;
  std::vector<float> extinction; // sigma_t [1 / world unit], density scale already applied
  std::vector<float> albedo;     // a = sigma_s / sigma_t in [0, 1]
  std::vector<float> anisotropy; // Henyey-Greenstein g in (-1, 1)
  float uniformAlbedo = 0.0f;
  float uniformAnisotropy = 0.0f;
};

struct Scene
{
  GridGeometry grid;
  Medium medium;
  std::vector<PointLight> lights;
};

// The owned part of the grid for a distributed run: global z layers [zBegin, zEnd). The
// default is the whole grid (one rank).
struct Slab
{
  int zBegin = 0;
  int zEnd = -1; // -1: up to the last layer
};

// A field of the 12 discrete directions on the lattice, direction-major: value(d, p) is
// data[d * points + p]. Media radiance L_m and the source Q are RadianceFields.
struct RadianceField
{
  std::size_t points = 0;
  std::vector<float> data;

  void Resize(std::size_t n, float value = 0.0f)
  {
    points = n;
    data.assign(n * RTE_NUM_DIRS, value);
  }
  float* Direction(int d) { return data.data() + static_cast<std::size_t>(d) * points; }
  const float* Direction(int d) const
  {
    return data.data() + static_cast<std::size_t>(d) * points;
  }
};

// The scene in solver units, for the stored part of the lattice (owned layers plus ghosts).
struct Problem
{
  GridGeometry grid;          // the whole grid, world units
  RteLattice lattice{};       // stored part, solver units
  double lengthScale = 1.0;   // world units per solver length unit (smallest spacing)
  double powerScale = 1.0;    // world power per solver power unit (strongest light)
  std::vector<float> extinction; // sigma_t * lengthScale, per stored point
  std::vector<float> albedo;     // per stored point
  std::vector<float> anisotropy; // per stored point, or one value when uniform
  bool uniformAnisotropy = false;
  bool isotropic = false;        // g == 0 everywhere: the isotropic kernel applies
  std::vector<RteLight> lights;  // solver units
  std::vector<float> phaseTable; // RTE_PHASE_TABLE_SIZE * RTE_PHASE_TABLE_STRIDE

  std::size_t StoredPoints() const
  {
    return static_cast<std::size_t>(lattice.nx) * static_cast<std::size_t>(lattice.ny) *
      static_cast<std::size_t>(lattice.nz);
  }
  std::size_t LayerPoints() const
  {
    return static_cast<std::size_t>(lattice.nx) * static_cast<std::size_t>(lattice.ny);
  }
  // Factor from solver fluence/radiance to world units (power / length^2).
  double FluenceScale() const { return powerScale / (lengthScale * lengthScale); }
};

// Whether `problem` stores and owns the whole grid (one rank), not a slab of it.
inline bool StoresWholeGrid(const Problem& problem)
{
  const RteLattice& l = problem.lattice;
  return l.kGlobal == 0 && l.kBegin == 0 && l.kEnd == l.nz && l.nz == problem.grid.dims[2];
}

// The largest optical thickness of one grid step (sigma_t times the smallest spacing) over the
// stored points. Above about 2 the discretisation no longer conserves energy well (measured:
// up to 40% excess in the media term, 17% in the direct deposit; Kernels/tests/
// test_random_scenes.cpp): refine the grid.
double MaxOpticalThicknessPerStep(const Problem& problem);
constexpr double kResolvedOpticalThickness = 2.0;

// The accepted range of the fluence unit power / (smallest spacing)^2 (ValidateScene): the float
// outputs keep 1e8 of headroom on both sides.
constexpr double kMaxFluenceUnit = 1e30;
constexpr double kMinFluenceUnit = 1e-30;

// The transport (similarity) correction of a medium: the forward part g of each scattering
// event is treated as no scattering at all, sigma_t' = sigma_t (1 - a g), a' = a (1 - g) /
// (1 - a g), g' = 0 (exact for a phase function that is a forward delta of weight g plus an
// isotropic part; the delta-isotropic approximation of Henyey-Greenstein). sigma_a and the
// reduced scattering sigma_s (1 - g) are unchanged. The media term then runs on the corrected
// medium: the direct term carries the forward-scattered light with the uncollided light, and
// the 12 lattice directions no longer have to carry a forward peak they cannot resolve
// (docs/Accuracy.md: against Monte Carlo, tissue at g 0.9 from 92 % to 23 % iterated, 4.3 % to
// 1.9 % by the diffusion solve alone). Points with g <= 0, albedo 0 or sigma_t 0 are unchanged.
void ApplyTransportCorrection(Medium& medium);
// The largest g over the points that scatter (sigma_t > 0, albedo > 0); 0 when none has g > 0.
double MaxForwardAnisotropy(const Medium& medium);
inline bool HasForwardScattering(const Medium& medium) { return MaxForwardAnisotropy(medium) > 0.0; }
// TransportCorrection Auto corrects a medium whose largest g reaches this (tissue, g 0.8-0.9:
// measured better in fluence and absorbed power on every such Monte Carlo scene). At g 0.6 the
// fluence was better too (thin fog: 41 % to 14 %), but the image against Mitsuba 3 was better on
// a sphere (7.3 % to 5.2 %) and worse on the cloud (9.0 % to 11.7 %): Auto leaves g < 0.7 as it is.
constexpr double kTransportCorrectionAnisotropy = 0.7;
// InitialApproximation's TransportCorrection property.
enum class TransportCorrection
{
  Auto = 0,
  Off = 1,
  On = 2
};
// The rule, written once for the filter and rte_solve: On corrects any forward scattering; Auto
// where the largest g reaches kTransportCorrectionAnisotropy and the media term is computed (single
// scattering draws the real phase function exactly); Off never. `forwardScattering`: some point
// has g > 0 (MaxForwardAnisotropy > 0); `strongForward`: the largest g reaches the threshold
// (over all ranks in a distributed run).
inline bool TransportCorrectionApplies(TransportCorrection mode, bool forwardScattering,
                                       bool strongForward, bool mediaTerm)
{
  return forwardScattering &&
    (mode == TransportCorrection::On ||
      (mode == TransportCorrection::Auto && mediaTerm && strongForward));
}

// Check a scene: every precondition the solver relies on, each with its own error code and a
// message naming the offending quantity and value. Returns the first failure.
Status ValidateScene(const Scene& scene);

// Convert a validated scene to solver units for the given slab (default: the whole grid).
// The stored part includes one ghost layer towards each neighbouring slab.
Status MakeProblem(const Scene& scene, const Slab& slab, Problem& problem);

// Bytes of device (or host) memory each stage needs for `storedPoints` points of the local
// lattice, `globalPoints` of the whole grid and `numLights` lights (docs/Memory.md).
struct MemoryEstimate
{
  std::size_t initialApproximation = 0;
  std::size_t iteration = 0;
  std::size_t render = 0;
};
MemoryEstimate EstimateMemory(std::size_t storedPoints, std::size_t globalPoints,
                              int numLights);

} // namespace rte
