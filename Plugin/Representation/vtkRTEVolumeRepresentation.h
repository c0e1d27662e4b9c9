/**
 * @class vtkRTEVolumeRepresentation
 * @brief "RTE Volume" in ParaView's render view: the radiative transfer solution rendered by
 * this project's renderer at the view's camera, every frame (vtkRTEVolumeMapper).
 *
 * Chosen on the output of RTE FCC Iteration (or RTE Initial Approximation) like any other
 * representation; it coexists with the others (an outline, slices, surfaces), drawn over them
 * (not depth-correct: see vtkRTEVolumeMapper). On a pvserver or under mpirun every rank renders
 * its slab, the ranks' images are composited before the tone mapping and rank 0 draws the result
 * (vtkRTEVolumeMapper); ParaView composites the frame in visibility order.
 */
#ifndef vtkRTEVolumeRepresentation_h
#define vtkRTEVolumeRepresentation_h

#include "RadiativeTransferRepresentationModule.h"
#include "vtkNew.h"
#include "vtkPVDataRepresentation.h"
#include "vtkSmartPointer.h"

class vtkImageData;
class vtkRTEVolumeMapper;
class vtkVolume;

class RADIATIVETRANSFERREPRESENTATION_EXPORT vtkRTEVolumeRepresentation
  : public vtkPVDataRepresentation
{
public:
  static vtkRTEVolumeRepresentation* New();
  vtkTypeMacro(vtkRTEVolumeRepresentation, vtkPVDataRepresentation);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  int ProcessViewRequest(vtkInformationRequestKey* request_type, vtkInformation* inInfo,
    vtkInformation* outInfo) override;
  void SetVisibility(bool val) override;

  ///@{
  /// The renderer's options (RTE Volume Render's): Exposure (0: automatic, per frame), Gamma,
  /// SampleDistance (smallest spacings), IncludeMediaTerm, Backend (0 Auto, 1 CPU, 2 OpenCL,
  /// 3 CUDA).
  void SetExposure(double v);
  void SetGamma(double v);
  void SetSampleDistance(double v);
  void SetIncludeMediaTerm(bool v);
  void SetBackend(int v);
  void SetInteractiveSubsample(int v);
  ///@}

  /// The size in pixels of the image last drawn (information property RTELastImageSize).
  int* GetLastImageSize() VTK_SIZEHINT(2);

  /// The mapper (its image filter holds the last image drawn).
  vtkRTEVolumeMapper* GetMapper();

  /// Images made so far (a render at an unchanged camera, size and input makes none) and the
  /// seconds the last one took (information properties RTEFramesMade, RTELastFrameSeconds).
  int GetFramesMade();
  double GetLastFrameSeconds();

protected:
  vtkRTEVolumeRepresentation();
  ~vtkRTEVolumeRepresentation() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  bool AddToView(vtkView* view) override;
  bool RemoveFromView(vtkView* view) override;

  vtkSmartPointer<vtkImageData> Cache;
  vtkNew<vtkRTEVolumeMapper> Mapper;
  vtkNew<vtkVolume> Volume;
  double DataBounds[6];
  int WholeExtent[6] = { 0, -1, 0, -1, 0, -1 };
  double WholeBounds[6] = { 0.0, -1.0, 0.0, -1.0, 0.0, -1.0 }; // of the whole grid
  bool ReportedNoParallelRendering = false; // the error of a view without parallel rendering

private:
  vtkRTEVolumeRepresentation(const vtkRTEVolumeRepresentation&) = delete;
  void operator=(const vtkRTEVolumeRepresentation&) = delete;
};

#endif
