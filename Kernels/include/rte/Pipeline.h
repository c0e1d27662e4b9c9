// rte/Pipeline.h -- the three stages in sequence on one rank, for programs without VTK (the
// benchmark, the core's tests, the standalone command-line solver).
#pragma once

#include "rte/Stages.h"

namespace rte
{

struct PipelineOptions
{
  InitialApproximationOptions initial;
  IterationOptions iteration;
};

struct PipelineResult
{
  Problem problem;
  InitialApproximationResult initial;
  RadianceField radiance; // media radiance after the iteration
  IterationReport report;
  double initialSeconds = 0.0;
};

// Validate, convert, run InitialApproximation then FCCIteration. The options' own defaults are
// the core's (near-light scattering off, no transport correction, the global stopping test:
// what the core's tests pin down); FilterDefaultOptions / PrepareFilterScene give what the filters do by default.
Status RunPipeline(Backend& backend, const Scene& scene, const PipelineOptions& options,
                   PipelineResult& result);

// The options RTEInitialApproximation and RTEFCCIteration default to, where they differ from the
// structs' own: near-light scattering on (nearLightCells 0) and the per-decade stopping test
// (StoppingTest::Decades). The benchmarks and studies that are
// meant to reproduce the filters' numbers without ParaView start from these.
PipelineOptions FilterDefaultOptions();

// The medium as RTEInitialApproximation iterates it: the transport correction applied where
// TransportCorrectionApplies says (Auto: the largest g reaches kTransportCorrectionAnisotropy;
// the media term is computed). Returns whether it was applied.
bool PrepareFilterScene(Scene& scene, TransportCorrection mode = TransportCorrection::Auto);

// The total fluence per stored point in world units (power / length^2), as the filters write
// it: OutputMediaFluence (the iterated media term, or the diffusion solve's with no iteration,
// plus near-light scattering) plus the direct term.
std::vector<double> TotalFluence(const PipelineResult& result,
                                 InScatterQuadrature quadrature = InScatterQuadrature::ThickStep);

} // namespace rte
