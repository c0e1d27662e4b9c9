// rte/Effects.h -- simulate only the effects a scene calls for.
//
// Before solving, AnalyzeScene measures what matters for the choice (per light: its power, the
// distance and optical depth to the medium, an upper bound of what it can contribute; the
// albedo and anisotropy ranges; the occupied part of the volume; the optical extent of the
// medium) and DecideEffects turns it into the work to do:
//
//   nothing to solve      no medium (sigma_t = 0 everywhere) or no light reaching it
//   direct term only      albedo 0 everywhere: nothing scatters (exact)
//   single scattering     optically thin: the estimated multiply-scattered share of the
//                         scattered light is below kSingleScatteringThreshold; the render
//                         scatters the direct term once towards the eye, no media term
//   multiple scattering   the full method (diffusion guess, FCC iteration)
//
// and, whatever the effects: the isotropic kernel where g = 0 everywhere (exact), the iteration
// cropped to the bounding box of the medium plus one layer (exact inside the box: a lattice
// line that leaves a box never re-enters it), and lights whose direct fluence in the medium is
// bounded below kNegligibleLight of the strongest light's are dropped. The thresholds are
// justified by the measurements in docs/Effects.md (Kernels/tests/test_effects.cpp).
#pragma once

#include "rte/Pipeline.h"

#include <string>
#include <vector>

namespace rte
{

enum class Effects
{
  Auto = 0,
  DirectOnly = 1,
  SingleScattering = 2,
  MultipleScattering = 3,
  Nothing = 4 // only as a decision: no medium or no light reaching it
};
const char* EffectsName(Effects e);

// Auto takes single scattering when the estimated multiply-scattered share is below this.
constexpr double kSingleScatteringThreshold = 0.05;
// A light is dropped when an upper bound of its direct fluence anywhere in the medium is below
// this fraction of an estimate of the strongest light's peak direct fluence in the medium.
constexpr double kNegligibleLight = 1.0e-4;
// The iteration is cropped when the box holds at most this fraction of the grid's points.
constexpr double kCropFraction = 0.8;

struct LightAnalysis
{
  double power = 0.0;
  double distanceToMedium = 0.0;  // world units, to the nearest occupied point
  double opticalDepthToMedium = 0.0; // along the straight line to that point
  double fluenceUpperBound = 0.0; // P / (4 pi max(d, h/2)^2): no point of the medium gets more
  double fluenceEstimate = 0.0;   // P exp(-tau) / (4 pi max(d, h/2)^2) at the nearest point
  bool negligible = false;
};

// The transport optical extents of the MCX reference scenes that bound the measured regimes:
// at 12.8 and above the diffusion solve alone beat the converged iteration on every scene, at 3.2
// and below it did not (docs/Accuracy.md); in between nothing was measured.
constexpr double kDiffusiveTransportExtent = 10.0;
constexpr double kThinTransportExtent = 4.0;

struct SceneAnalysis
{
  std::size_t points = 0;
  std::size_t occupiedPoints = 0;       // sigma_t > 0
  int occupiedBox[6] = { 0, -1, 0, -1, 0, -1 }; // point index ranges [i0, i1] x [j0, j1] x [k0, k1]
  double albedoMin = 0.0, albedoMax = 0.0;        // over occupied points
  double anisotropyMin = 0.0, anisotropyMax = 0.0; // over occupied points
  double maxOpticalThicknessPerStep = 0.0;
  double opticalExtent = 0.0; // the largest optical depth along a grid line (any axis)
  // the same with the transport-corrected extinction sigma_t (1 - albedo g): how diffusive the
  // medium is (where the diffusion solve alone beats the iteration, docs/Accuracy.md)
  double transportOpticalExtent = 0.0;
  // estimated share of the scattered light that scatters again: albedo_max (1 - e^-extent)
  double multipleScatteringEstimate = 0.0;
  std::vector<LightAnalysis> lights;
};

// Analyse a validated scene (whole grid; the medium must cover every layer).
SceneAnalysis AnalyzeScene(const Scene& scene);

struct EffectsDecision
{
  Effects requested = Effects::Auto;
  Effects chosen = Effects::MultipleScattering;
  bool diffusionGuess = true; // InitialApproximation computes the guess and Q
  bool iterate = true;        // FCCIteration runs
  bool mediaTerm = true;      // the render adds the media term
  bool isotropicKernel = false;
  bool crop = false;          // iterate on cropBox only
  int cropBox[6] = { 0, -1, 0, -1, 0, -1 };
  std::vector<int> droppedLights; // indices into scene.lights
  double estimatedError = 0.0;    // relative, of the rendered radiance, from what is left out
  std::vector<std::string> notes; // why, one line each
  std::string Report() const;     // the notes as one text
};

// The work to do. A requested effect other than Auto is honoured (the notes then say what
// Auto would have estimated); lights are dropped and the iteration cropped under Auto only.
EffectsDecision DecideEffects(const Scene& scene, const SceneAnalysis& analysis,
                              Effects requested);

// The work for an effect chosen without an analysis (distributed runs, whose ranks each hold
// a slab only): Auto means multiple scattering; `note` says why.
EffectsDecision FixedEffects(Effects requested, const std::string& note);

// The scene restricted to the point box [i0, i1] x [j0, j1] x [k0, k1] (lights unchanged).
Scene CropScene(const Scene& scene, const int box[6]);
// A direction-major field of the whole grid restricted to the box, and back (points outside
// the box are set to `fill`).
RadianceField CropField(const RadianceField& field, const std::array<int, 3>& dims,
                        const int box[6]);
void PasteField(const RadianceField& cropped, const std::array<int, 3>& dims, const int box[6],
                RadianceField& whole, float fill = 0.0f);

// The scene without the lights the decision dropped.
Scene WithoutDroppedLights(const Scene& scene, const EffectsDecision& decision);

// FCCIteration on decision.cropBox of a whole-grid problem: the scene, source and guess are
// cropped, iterated, and the result pasted back (0 outside the box). `scene` is the whole
// scene the problem was made from.
Status RunFCCIterationCropped(Backend& backend, const Scene& scene, const RadianceField& source,
                              RadianceField& radiance, const IterationOptions& options,
                              const int box[6], IterationReport& report,
                              const ProgressFunction& progress = ProgressFunction());

// The whole single-rank pipeline under an Effects setting (the core's tests and benchmarks;
// the filters apply the same pieces stage by stage).
struct EffectsRun
{
  SceneAnalysis analysis;
  EffectsDecision decision;
  PipelineResult result; // result.radiance is the media term (0 when not computed)
  double analysisSeconds = 0.0;
  double totalSeconds = 0.0;
};
Status RunPipelineWithEffects(Backend& backend, const Scene& scene, const PipelineOptions& options,
                              Effects effects, EffectsRun& run);

} // namespace rte
