/**
 * @class vtkRTEInitialApproximation
 * @brief Direct term, diffusion guess of the media term, and volumetric source (paper sec. 2).
 *
 * Input: vtkImageData whose point or cell arrays give the extinction sigma_t (1/world unit,
 * times DensityScale), and optionally the albedo and the Henyey-Greenstein anisotropy g (or
 * constants). Lights: LightPosition/LightPower plus any AdditionalLights, in world coordinates.
 *
 * Output: the input plus, on the association of the extinction array:
 * MediumExtinction, MediumAlbedo, MediumAnisotropy (the medium as solved), DirectFluence,
 * OpticalDepth (one component per light), Source (Q, 12 components), MediaRadiance (the guess
 * of L_m, 12 components), MediaFluence and TotalFluence; lights and timings in field data.
 * A thin adapter over rte::RunInitialApproximation (Kernels/).
 */
#ifndef vtkRTEInitialApproximation_h
#define vtkRTEInitialApproximation_h

#include "RadiativeTransferFiltersModule.h"
#include "vtkRTEStageFilter.h"

#include <cstddef>
#include <string>
#include <vector>

namespace rte
{
struct Scene;
}
class vtkDataArray;

class RADIATIVETRANSFERFILTERS_EXPORT vtkRTEInitialApproximation : public vtkRTEStageFilter
{
public:
  static vtkRTEInitialApproximation* New();
  vtkTypeMacro(vtkRTEInitialApproximation, vtkRTEStageFilter);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// Multiplies the extinction array (e.g. a density field to sigma_t). Default 1.
  vtkSetMacro(DensityScale, double);
  vtkGetMacro(DensityScale, double);
  ///@}

  ///@{
  /// Use the array selected as input array 1 for the albedo; otherwise the constant Albedo.
  vtkSetMacro(UseAlbedoArray, bool);
  vtkGetMacro(UseAlbedoArray, bool);
  vtkSetMacro(Albedo, double);
  vtkGetMacro(Albedo, double);
  ///@}

  ///@{
  /// Use the array selected as input array 2 for g; otherwise the constant Anisotropy.
  vtkSetMacro(UseAnisotropyArray, bool);
  vtkGetMacro(UseAnisotropyArray, bool);
  vtkSetMacro(Anisotropy, double);
  vtkGetMacro(Anisotropy, double);
  ///@}

  ///@{
  /// The main light: on or off, position (world coordinates) and power.
  vtkSetMacro(MainLight, bool);
  vtkGetMacro(MainLight, bool);
  vtkSetVector3Macro(LightPosition, double);
  vtkGetVector3Macro(LightPosition, double);
  vtkSetMacro(LightPower, double);
  vtkGetMacro(LightPower, double);
  ///@}

  ///@{
  /// Further lights, each x, y, z, power (superposed).
  void AddAdditionalLight(double x, double y, double z, double power);
  void RemoveAllAdditionalLights();
  int GetNumberOfAdditionalLights() const;
  /// The number of AdditionalLights values the user set (ParaView's server manager sends it
  /// before the lights, vtkSIRTECountedDoubleVectorProperty): RequestData refuses a count that
  /// is not 4 per light, since the server manager drops an incomplete last tuple. -1 (the
  /// default, for C++ callers of AddAdditionalLight): not checked.
  void SetAdditionalLightsValueCount(int count);
  ///@}

  ///@{
  /// Ray-march step of the direct term, in units of the smallest grid spacing. Default 0.5.
  vtkSetMacro(RayMarchStep, double);
  vtkGetMacro(RayMarchStep, double);
  ///@}

  ///@{
  /// Start the media term from the diffusion guess (default) or from zero.
  vtkSetMacro(DiffusionGuess, bool);
  vtkGetMacro(DiffusionGuess, bool);
  ///@}

  ///@{
  /// How the optical depth from each light to each point is found (rte::OpticalDepthMethod):
  /// 0 Auto (default: Propagated when the ray-march step is at least one grid step, as the
  /// Draft preset's is; otherwise Exact), 1 Exact (a ray march from the light to every point,
  /// O(N^(4/3))), 2 Propagated (outward from the light, a short march per point from the points
  /// nearer the light, O(N), on every backend; its error against Exact in docs/Accuracy.md).
  /// Other values are an error.
  vtkSetMacro(OpticalDepthMethod, int);
  vtkGetMacro(OpticalDepthMethod, int);
  ///@}

  ///@{
  /// The transport (similarity) correction of forward-scattering media
  /// (rte::ApplyTransportCorrection): the forward part g of each scattering event is kept on the
  /// direct beam, and the media term runs on sigma_t (1 - a g), albedo a (1 - g) / (1 - a g),
  /// g 0. 0 Auto (default: on where the largest g reaches rte::kTransportCorrectionAnisotropy,
  /// 0.7, and the media term is computed; off for single scattering, which draws the real phase
  /// function), 1 Off, 2 On. With it the output keeps the medium as given in MediumExtinction /
  /// MediumAlbedo / MediumAnisotropy (the render's), adds the corrected TransportExtinction /
  /// TransportAlbedo (FCCIteration's), DirectFluence and OpticalDepth include the
  /// forward-scattered light, and the field data TransportCorrection is 1. Other values are an
  /// error.
  vtkSetMacro(TransportCorrection, int);
  vtkGetMacro(TransportCorrection, int);
  ///@}

  ///@{
  /// Near-light scattering (rte::InitialApproximationOptions::nearLightCells): the first
  /// collisions in the cells whose centres lie within NearLightCells + 1/2 grid steps of a light
  /// (per axis) are scattered by virtual point lights at the cells' centres, whose light is ray
  /// marched as the direct term is, instead of by the 12 lattice directions, which concentrate it
  /// on 12 rays (ray effects). 0 (default): the light's own cell (1 virtual light on a lattice
  /// point, 8 at a cell corner); 1: also its neighbours (27 or 64; each costs about one light's
  /// march); -1 off. At most 4; other values are an error. Applied where the media term is
  /// computed and a light lies in the medium; the once-scattered fluence is the output array
  /// NearLightFluence, included in MediaFluence and TotalFluence and rendered (isotropically).
  vtkSetMacro(NearLightCells, int);
  vtkGetMacro(NearLightCells, int);
  ///@}

  ///@{
  /// How the media term is guessed (rte::MediaGuess): 0 Analytic (the paper's eqs. 8-9,
  /// infinite-medium diffusion with the local properties), 1 Diffusion (default: a numerical
  /// diffusion solve on the grid from the exact collided source, rte/Diffusion.h; distributed
  /// runs gather the medium on every rank and repeat the solve, rte::ApplyMediaGuess).
  vtkSetClampMacro(MediaGuess, int, 0, 1);
  vtkGetMacro(MediaGuess, int);
  ///@}

  ///@{
  /// Bootstrap the FCC iteration from the diffusion solve (rte/Diffusion.h): the source carries
  /// the iteration's error on the diffusion solution. Default off (measured less accurate than
  /// the diffusion solve alone with the current update, docs/Accuracy.md).
  vtkSetMacro(Bootstrap, bool);
  vtkGetMacro(Bootstrap, bool);
  ///@}

  ///@{
  /// Accuracy preset: 0 Custom (default: GridRefinement, RayMarchStep and the iteration's own
  /// properties as set), 1 Draft, 2 Balanced, 3 Reference (rte/Accuracy.h): grid refinement and
  /// ray-march step here, tolerance and iteration limit for a downstream FCCIteration whose
  /// UseAccuracyPreset is on.
  vtkSetMacro(Accuracy, int);
  vtkGetMacro(Accuracy, int);
  ///@}

  ///@{
  /// Resample the medium by this factor per axis over the same box (voxel convention: each
  /// point stands for the cell around it) before
  /// solving (trilinear; 1: the input grid, the default). Single-rank runs, point data.
  vtkSetMacro(GridRefinement, double);
  vtkGetMacro(GridRefinement, double);
  ///@}

  ///@{
  /// Which effects to simulate: 0 Auto (default: decided from a scene analysis, see
  /// rte/Effects.h), 1 direct term only, 2 single scattering, 3 multiple scattering.
  vtkSetMacro(Effects, int);
  vtkGetMacro(Effects, int);
  ///@}

  ///@{
  /// 0 Auto, 1 CPU, 2 OpenCL, 3 CUDA.
  vtkSetMacro(Backend, int);
  vtkGetMacro(Backend, int);
  ///@}

protected:
  vtkRTEInitialApproximation();
  ~vtkRTEInitialApproximation() override;

  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  const char* GetStageName() const override { return "InitialApproximation"; }
  int ExecuteStage(vtkImageData* input, vtkImageData* output, vtkInformationVector** inputVector,
    vtkInformationVector* outputVector) override;

  // Read the medium and the lights into `scene`, checking every property and array.
  bool BuildScene(vtkImageData* input, const int wholeExtent[6], rte::Scene& scene, int& association,
                  std::string& message);
  void AddLights(rte::Scene& scene);
  // BuildScene's steps: the properties alone; the extinction array (its association out); an
  // optional albedo (index 1) or anisotropy (index 2) array, looked up by `names` when none is
  // selected
  bool CheckSceneProperties(std::string& message) const;
  vtkDataArray* FindExtinctionArray(vtkImageData* input, int& association, std::string& message);
  bool ReadMediumArray(vtkImageData* input, int index, const std::vector<std::string>& names,
                       int association, std::size_t n, std::vector<float>& values,
                       std::string& message);

  double DensityScale = 1.0;
  bool UseAlbedoArray = false;
  double Albedo = 0.9;
  bool UseAnisotropyArray = false;
  double Anisotropy = 0.0;
  bool MainLight = true;
  double LightPosition[3] = { 0.0, 0.0, 0.0 };
  double LightPower = 1.0;
  std::vector<double> AdditionalLights;
  int AdditionalLightsValueCount = -1;
  double RayMarchStep = 0.5;
  int OpticalDepthMethod = 0;
  int TransportCorrection = 0;
  int NearLightCells = 0;
  bool DiffusionGuess = true;
  int MediaGuess = 1;
  bool Bootstrap = false;
  int Effects = 0;
  int Accuracy = 0;
  double GridRefinement = 1.0;
  // the refinement in effect (Accuracy preset or GridRefinement), 1 when none applies
  double EffectiveRefinement() const;
  int Backend = 0;

private:
  struct Run; // ExecuteStage's steps (vtkRTEInitialApproximation.cxx)
  vtkRTEInitialApproximation(const vtkRTEInitialApproximation&) = delete;
  void operator=(const vtkRTEInitialApproximation&) = delete;
};

#endif
