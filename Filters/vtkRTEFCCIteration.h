/**
 * @class vtkRTEFCCIteration
 * @brief Refine the media term by iterating the discretised transfer equation (paper eq. 10)
 * on the face-centred cubic lattice (12 neighbour directions).
 *
 * Input: the output of vtkRTEInitialApproximation (or of another vtkRTEFCCIteration, which
 * then continues). Jacobi iteration with two buffers, vacuum boundary, stopping at
 * NumberOfIterations or when the relative residual ||L_k - L_k-1||_1 / ||L_k||_1 falls to
 * Tolerance, whichever comes first.
 *
 * Output port 0: the input with MediaRadiance (12 components) updated and MediaFluence and
 * TotalFluence recomputed, in physical units; field data IterationsRun, FinalResidual,
 * StopReason, timings and the energy balance. Output port 1: the convergence table
 * (iteration, residual, change, elapsed seconds, media power proxy).
 */
#ifndef vtkRTEFCCIteration_h
#define vtkRTEFCCIteration_h

#include "RadiativeTransferFiltersModule.h"
#include "vtkRTEStageFilter.h"

class RADIATIVETRANSFERFILTERS_EXPORT vtkRTEFCCIteration : public vtkRTEStageFilter
{
public:
  static vtkRTEFCCIteration* New();
  vtkTypeMacro(vtkRTEFCCIteration, vtkRTEStageFilter);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// Upper limit of Jacobi iterations. Default 200.
  vtkSetMacro(NumberOfIterations, int);
  vtkGetMacro(NumberOfIterations, int);
  ///@}

  ///@{
  /// Stop when the relative residual is at most this (0: always run NumberOfIterations).
  vtkSetMacro(Tolerance, double);
  vtkGetMacro(Tolerance, double);
  ///@}

  ///@{
  /// Stop iterating after this many seconds (at the next residual), keeping the solution so
  /// far (StopReason TimeLimit; a later update continues it). 0 (default): no limit.
  vtkSetMacro(TimeLimit, double);
  vtkGetMacro(TimeLimit, double);
  ///@}

  ///@{
  /// Distributed runs: exchange slab boundary layers every K iterations. Default 1.
  vtkSetMacro(HaloExchangePeriod, int);
  vtkGetMacro(HaloExchangePeriod, int);
  ///@}

  ///@{
  /// How the in-scattering along a lattice step is evaluated (rte::InScatterQuadrature):
  /// 0 midpoint (second order); 1 upstream (the paper's literal eq. 10); 2 thick step (default:
  /// the midpoint rule in thin steps, less of the upstream radiance in thick ones, so that the
  /// update's diffusion limit does not depend on the step's optical depth).
  vtkSetMacro(InScatterQuadrature, int);
  vtkGetMacro(InScatterQuadrature, int);

  /// When the iteration stops (rte::StoppingTest): 0 Global, the relative L1 residual of the
  /// whole grid at most Tolerance; 1 Decades (default), also the mean radiance's change per
  /// sweep relative to its size in each of the 6 decades of magnitude below the brightest, so
  /// that the dim far field is converged as well (docs/Accuracy.md, "The stopping test and the
  /// far field"). The field data StoppingTest and DecadeResidual say what was applied.
  vtkSetMacro(StoppingTest, int);
  vtkGetMacro(StoppingTest, int);

  // Diffusion synthetic acceleration (rte/Acceleration.h): 0 Off, 1 Diffusion synthetic,
  // 2 Auto (default: on for a backend on the host's CPU when at least 1% of the medium is thick
  // and scattering enough to gain). The field data Acceleration / AccelerationNote say which ran.
  vtkSetMacro(Acceleration, int);
  vtkGetMacro(Acceleration, int);
  ///@}

  ///@{
  /// When on (default) and the input comes from an InitialApproximation with an Accuracy
  /// preset other than Custom, the preset's tolerance and iteration limit replace
  /// NumberOfIterations and Tolerance (the field data says which were used).
  vtkSetMacro(UseAccuracyPreset, bool);
  vtkGetMacro(UseAccuracyPreset, bool);
  ///@}

  ///@{
  /// Where the iteration starts. 0 (default) Auto: continue the previous run when only
  /// NumberOfIterations was raised (N to N + M runs M more), start from the previous solution
  /// when the input changed but the lattice and lights did not (a moved light, an edited
  /// medium), else from the input's media term (the initial approximation). 1: always from
  /// the input's media term.
  vtkSetMacro(StartFrom, int);
  vtkGetMacro(StartFrom, int);
  ///@}

  ///@{
  /// When on (default) the output carries the 12-direction media radiance and the source
  /// (MediaRadiance, Source: 48 bytes per point each in memory, 96 together in a written file),
  /// which RTE Volume Render's media term reads. Off: fluence only (MediaFluence,
  /// TotalFluence and the rest); the field data RadianceOmitted says so.
  vtkSetMacro(OutputRadiance, bool);
  vtkGetMacro(OutputRadiance, bool);
  vtkBooleanMacro(OutputRadiance, bool);
  ///@}

  ///@{
  /// 0 Auto, 1 CPU, 2 OpenCL, 3 CUDA.
  vtkSetMacro(Backend, int);
  vtkGetMacro(Backend, int);
  ///@}

protected:
  vtkRTEFCCIteration();
  ~vtkRTEFCCIteration() override;

  int FillOutputPortInformation(int port, vtkInformation* info) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  const char* GetStageName() const override { return "FCCIteration"; }
  int ExecuteStage(vtkImageData* input, vtkImageData* output, vtkInformationVector** inputVector,
    vtkInformationVector* outputVector) override;

  int NumberOfIterations = 200;
  double Tolerance = 1.0e-4;
  int HaloExchangePeriod = 1;
  double TimeLimit = 0.0;
  int InScatterQuadrature = 2;
  int StoppingTest = 1;
  int Acceleration = 2;
  int Backend = 0;
  int StartFrom = 0;
  bool UseAccuracyPreset = true;
  bool OutputRadiance = true;

private:
  struct Cache;
  struct Run; // ExecuteStage's steps (vtkRTEFCCIteration.cxx)
  Cache* Previous;
  vtkRTEFCCIteration(const vtkRTEFCCIteration&) = delete;
  void operator=(const vtkRTEFCCIteration&) = delete;
};

#endif
