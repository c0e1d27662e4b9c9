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
 *
 * Distributed (a pvserver or mpirun pvbatch, one slab per rank, as FCCIteration left them): every
 * rank renders its slab and the ranks' partial images are composited in visibility order in
 * float before the tone mapping (vtkRTEVolumeRender's own distributed render); rank 0 draws the
 * image (blended over the view's background by itself, opaque where the medium is: the frame's
 * 8-bit compositing does not keep premultiplied colours brighter than their opacity), the other
 * ranks nothing, and ParaView's compositing of the frame carries it. So Render
 * is collective: every rank must render every frame, which the bounds make sure of (the whole
 * volume's on every rank, so that no rank culls the volume while another draws it).
 */
#ifndef vtkRTEVolumeMapper_h
#define vtkRTEVolumeMapper_h

#include "RadiativeTransferRepresentationModule.h"
#include "vtkAbstractVolumeMapper.h"
#include "vtkNew.h"

#include <memory>

class vtkDataArray;
class vtkImageData;
class vtkOpenGLRenderWindow;
class vtkRTEVolumeRender;
class vtkUnsignedCharArray;
class vtkTextureObject;
class vtkTrivialProducer;
class vtkWindow;

class RADIATIVETRANSFERREPRESENTATION_EXPORT vtkRTEVolumeMapper : public vtkAbstractVolumeMapper
{
public:
  static vtkRTEVolumeMapper* New();
  vtkTypeMacro(vtkRTEVolumeMapper, vtkAbstractVolumeMapper);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  void Render(vtkRenderer* ren, vtkVolume* vol) override;
  double* GetBounds() override;
  using Superclass::GetBounds;

  /// The whole grid's extent (the pipeline's WHOLE_EXTENT): the input is this rank's slab of it.
  /// Empty (the default): the input is the whole grid.
  void SetWholeExtent(const int extent[6]);
  /// Number of ranks rendering together (1: this process alone) and this one's index.
  void SetRanks(int ranks, int rank);
  /// The view's background (a colour, or a gradient from `background` at the bottom to
  /// `background2` at the top), which rank 0 blends the image over when several ranks render.
  void SetViewBackground(const double background[3], const double background2[3], bool gradient);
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

  ///@{
  /// Interactive frames (ParaView's update rate above 1 per second: the camera being dragged)
  /// are made at 1/InteractiveSubsample of the viewport's width and height and drawn scaled up
  /// (linear filtering); still frames at every pixel. 1: every frame at every pixel. Default 2.
  vtkSetClampMacro(InteractiveSubsample, int, 1, 16);
  vtkGetMacro(InteractiveSubsample, int);
  ///@}

  /// The size in pixels of the image last drawn.
  vtkGetVector2Macro(LastImageSize, int);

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
  int InteractiveSubsample = 2;
  int LastImageSize[2] = { 0, 0 };

private:
  // Render's steps
  void MakeImage(vtkRenderer* ren, vtkImageData* input, int iw, int ih);
  void UploadTexture(vtkOpenGLRenderWindow* win, vtkImageData* image, vtkUnsignedCharArray* color,
                     vtkDataArray* opacity, int iw, int ih, int factor);
  void DrawTexture(vtkOpenGLRenderWindow* win, int width, int height, int x0, int y0, int iw,
                   int ih, int factor);

  vtkNew<vtkRTEVolumeRender> Image;
  vtkNew<vtkTrivialProducer> Producer; // the input, with the whole extent of the grid
  int WholeExtent[6] = { 0, -1, 0, -1, 0, -1 };
  int Ranks = 1;
  int Rank = 0;
  double WholeBounds[6] = { 0.0, -1.0, 0.0, -1.0, 0.0, -1.0 };
  vtkTextureObject* Texture = nullptr;
  vtkMTimeType TextureTime = 0; // the filter output's MTime when the texture was uploaded
  double DrawnBackground[3] = { -1.0, -1.0, -1.0 }; // the view's background the texture has
  double DrawnBackground2[3] = { -1.0, -1.0, -1.0 };
  bool DrawnGradient = false;
  double ViewBackground[3] = { 0.0, 0.0, 0.0 };
  double ViewBackground2[3] = { 0.0, 0.0, 0.0 };
  bool ViewGradient = false;

  vtkRTEVolumeMapper(const vtkRTEVolumeMapper&) = delete;
  void operator=(const vtkRTEVolumeMapper&) = delete;
};

#endif
