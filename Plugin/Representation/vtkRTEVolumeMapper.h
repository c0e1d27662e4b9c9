/**
 * @class vtkRTEVolumeMapper
 * @brief Draws the radiative transfer solution at the renderer's camera (RTE Volume).
 *
 * The input is the output of vtkRTEFCCIteration (or vtkRTEInitialApproximation). At each render
 * the image is made by vtkRTEVolumeRender at the active camera and the viewport's size in
 * pixels (so it is exactly RTE Volume Render's image at that camera), then drawn into the
 * viewport pixel for pixel, blended over what is behind as premultiplied colour with the
 * rendered opacity. The image is made again only when the camera, the viewport, the input or
 * a property changed.
 *
 * Not depth-correct: the volume is drawn over the opaque geometry of the view (ParaView draws
 * volumes after it), also where that geometry is in front of the medium.
 */
#ifndef vtkRTEVolumeMapper_h
#define vtkRTEVolumeMapper_h

#include "RadiativeTransferRepresentationModule.h"
#include "vtkAbstractVolumeMapper.h"
#include "vtkNew.h"

#include <memory>

class vtkRTEVolumeRender;
class vtkTextureObject;
class vtkWindow;

class RADIATIVETRANSFERREPRESENTATION_EXPORT vtkRTEVolumeMapper : public vtkAbstractVolumeMapper
{
public:
  static vtkRTEVolumeMapper* New();
  vtkTypeMacro(vtkRTEVolumeMapper, vtkAbstractVolumeMapper);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  void Render(vtkRenderer* ren, vtkVolume* vol) override;
  void ReleaseGraphicsResources(vtkWindow*) override;

  ///@{
  /// vtkRTEVolumeRender's options (same names and defaults, but Exposure: 0 automatic).
  void SetExposure(double v);
  double GetExposure();
  void SetGamma(double v);
  double GetGamma();
  void SetSampleDistance(double v);
  double GetSampleDistance();
  void SetIncludeMediaTerm(bool v);
  bool GetIncludeMediaTerm();
  void SetBackend(int v);
  int GetBackend();
  ///@}

  /// The filter that makes the image (for tests: its output is the last image drawn).
  vtkRTEVolumeRender* GetImageFilter();

  /// Seconds the last image took to make (0 when it was reused), and how many were made.
  vtkGetMacro(LastRenderSeconds, double);
  vtkGetMacro(FramesMade, int);

protected:
  vtkRTEVolumeMapper();
  ~vtkRTEVolumeMapper() override;
  int FillInputPortInformation(int port, vtkInformation* info) override;

  double LastRenderSeconds = 0.0;
  int FramesMade = 0;

private:
  vtkNew<vtkRTEVolumeRender> Image;
  vtkTextureObject* Texture = nullptr;
  vtkMTimeType TextureTime = 0; // the filter output's MTime when the texture was uploaded

  vtkRTEVolumeMapper(const vtkRTEVolumeMapper&) = delete;
  void operator=(const vtkRTEVolumeMapper&) = delete;
};

#endif
