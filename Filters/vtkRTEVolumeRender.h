/**
 * @class vtkRTEVolumeRender
 * @brief Ray cast the solution with alpha blending into an image (paper, Fig. 1 step 5).
 *
 * Input: the output of vtkRTEFCCIteration (or of vtkRTEInitialApproximation: then the media
 * term is the initial guess). Along each eye ray the radiance towards the eye is accumulated
 * front to back: single scattering of the direct term (exact distance to each light, HG phase
 * function towards the eye) plus the media term scattered towards the eye through the same
 * discretised phase function the iteration used, with per-step opacity 1 - exp(-sigma_t h).
 *
 * Output: a 2D vtkImageData of ImageResolution pixels with point arrays Radiance (physical
 * units, premultiplied), Opacity (1 - transmittance) and Color (8-bit RGB, tone mapped with
 * Exposure and Gamma, for display and PNG files).
 */
#ifndef vtkRTEVolumeRender_h
#define vtkRTEVolumeRender_h

#include "RadiativeTransferFiltersModule.h"
#include "vtkRTEStageFilter.h"

#include <memory> // for std::unique_ptr

class RADIATIVETRANSFERFILTERS_EXPORT vtkRTEVolumeRender : public vtkRTEStageFilter
{
public:
  static vtkRTEVolumeRender* New();
  vtkTypeMacro(vtkRTEVolumeRender, vtkRTEStageFilter);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// 0 Auto: look at the volume's centre from ViewDirection, fitting its bounds;
  /// 1 Custom: CameraPosition, CameraFocalPoint, CameraViewUp.
  vtkSetMacro(CameraMode, int);
  vtkGetMacro(CameraMode, int);
  vtkSetVector3Macro(ViewDirection, double);
  vtkGetVector3Macro(ViewDirection, double);
  vtkSetVector3Macro(CameraPosition, double);
  vtkGetVector3Macro(CameraPosition, double);
  vtkSetVector3Macro(CameraFocalPoint, double);
  vtkGetVector3Macro(CameraFocalPoint, double);
  vtkSetVector3Macro(CameraViewUp, double);
  vtkGetVector3Macro(CameraViewUp, double);
  vtkSetMacro(CameraViewAngle, double);
  vtkGetMacro(CameraViewAngle, double);
  vtkSetMacro(CameraParallelProjection, bool);
  vtkGetMacro(CameraParallelProjection, bool);
  vtkSetMacro(CameraParallelScale, double);
  vtkGetMacro(CameraParallelScale, double);
  ///@}

  ///@{
  /// Image size in pixels. Default 512 x 512.
  vtkSetVector2Macro(ImageResolution, int);
  vtkGetVector2Macro(ImageResolution, int);
  ///@}

  ///@{
  /// Distance between samples along a ray, in units of the smallest spacing. Default 0.5.
  vtkSetMacro(SampleDistance, double);
  vtkGetMacro(SampleDistance, double);
  ///@}

  ///@{
  /// Include the media term (multiple scattering); off shows single scattering only.
  vtkSetMacro(IncludeMediaTerm, bool);
  vtkGetMacro(IncludeMediaTerm, bool);
  ///@}

  ///@{
  /// Tone mapping of Color: (Exposure * Radiance)^(1/Gamma). Exposure 0 picks one so that the
  /// 99.5th percentile of the radiance maps to white.
  vtkSetMacro(Exposure, double);
  vtkGetMacro(Exposure, double);
  vtkSetMacro(Gamma, double);
  vtkGetMacro(Gamma, double);
  ///@}

  ///@{
  /// 0 Auto, 1 CPU, 2 OpenCL, 3 CUDA.
  vtkSetMacro(Backend, int);
  vtkGetMacro(Backend, int);
  ///@}

  ///@{
  /// Keep the solution read from the input (the optical depths, the media radiance, the
  /// problem and the backend) between runs, so that a run for a new camera or image size on the
  /// same input skips reading it again. Off by default: it holds about 52 bytes per grid point
  /// (the RTE Volume representation, which renders every frame, turns it on).
  vtkSetMacro(KeepSolution, bool);
  vtkGetMacro(KeepSolution, bool);
  ///@}

protected:
  vtkRTEVolumeRender();
  ~vtkRTEVolumeRender() override;

  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  const char* GetStageName() const override { return "VolumeRender"; }
  int ExecuteStage(vtkImageData* input, vtkImageData* output, vtkInformationVector** inputVector,
    vtkInformationVector* outputVector) override;

  int CameraMode = 0;
  double ViewDirection[3] = { 1.0, -1.4, 0.9 };
  double CameraPosition[3] = { 0.0, 0.0, 1.0 };
  double CameraFocalPoint[3] = { 0.0, 0.0, 0.0 };
  double CameraViewUp[3] = { 0.0, 0.0, 1.0 };
  double CameraViewAngle = 30.0;
  bool CameraParallelProjection = false;
  double CameraParallelScale = 1.0;
  int ImageResolution[2] = { 512, 512 };
  double SampleDistance = 0.5;
  bool IncludeMediaTerm = true;
  double Exposure = 0.0;
  double Gamma = 2.2;
  int Backend = 0;
  bool KeepSolution = false;

private:
  struct Run;      // ExecuteStage's steps (vtkRTEVolumeRender.cxx)
  struct Solution; // what Run reads from the input, kept with KeepSolution
  std::unique_ptr<Solution> Kept;
  vtkRTEVolumeRender(const vtkRTEVolumeRender&) = delete;
  void operator=(const vtkRTEVolumeRender&) = delete;
};

#endif
