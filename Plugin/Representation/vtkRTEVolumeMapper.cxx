#include "vtkRTEVolumeMapper.h"

#include "vtkRTEImageCompositor.h"
#include "vtkRTEStageListener.h"
#include "vtkRTEVolumeRender.h"

#include "vtkCamera.h"
#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkMultiProcessController.h"
#include "vtkObjectFactory.h"
#include "vtkOpenGLRenderWindow.h"
#include "vtkOpenGLState.h"
#include "vtkPointData.h"
#include "vtkRenderer.h"
#include "vtkTextureObject.h"
#include "vtkTrivialProducer.h"
#include "vtkUnsignedCharArray.h"
#include "vtk_glew.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

vtkStandardNewMacro(vtkRTEVolumeMapper);

vtkRTEVolumeMapper::vtkRTEVolumeMapper()
{
  this->Image->SetCameraMode(1); // Custom: the view's camera
  this->Image->SetKeepSolution(true); // a frame for a new camera reads the solution once
  this->Image->SetInputConnection(this->Producer->GetOutputPort());
}

void vtkRTEVolumeMapper::SetWholeExtent(const int extent[6])
{
  if (!std::equal(extent, extent + 6, this->WholeExtent))
  {
    std::copy(extent, extent + 6, this->WholeExtent);
    this->Modified();
  }
}

void vtkRTEVolumeMapper::SetViewBackground(const double background[3],
  const double background2[3], bool gradient)
{
  std::copy(background, background + 3, this->ViewBackground);
  std::copy(background2, background2 + 3, this->ViewBackground2);
  this->ViewGradient = gradient;
}

void vtkRTEVolumeMapper::SetRanks(int ranks, int rank)
{
  if (ranks != this->Ranks || rank != this->Rank)
  {
    this->Ranks = ranks;
    this->Rank = rank;
    this->Modified();
  }
}

double* vtkRTEVolumeMapper::GetBounds()
{
  // the whole volume's bounds, the same on every rank (see the class comment)
  vtkImageData* input = vtkImageData::SafeDownCast(this->GetDataSetInput());
  const int* e = this->WholeExtent;
  if (input && e[1] >= e[0] && e[3] >= e[2] && e[5] >= e[4])
  {
    const double* o = input->GetOrigin();
    const double* sp = input->GetSpacing();
    // the renderer's domain box: half a spacing beyond the outer lattice points (what it draws
    // reaches that far; ParaView's compositing keeps only the pixels of the projected bounds)
    for (int a = 0; a < 3; ++a)
    {
      const double lo = o[a] + sp[a] * (e[2 * a] - 0.5), hi = o[a] + sp[a] * (e[2 * a + 1] + 0.5);
      this->WholeBounds[2 * a] = std::min(lo, hi);
      this->WholeBounds[2 * a + 1] = std::max(lo, hi);
    }
    return this->WholeBounds;
  }
  return this->Superclass::GetBounds();
}

vtkRTEVolumeMapper::~vtkRTEVolumeMapper()
{
  if (this->Texture)
  {
    this->Texture->Delete();
  }
}

int vtkRTEVolumeMapper::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  return 1;
}

void vtkRTEVolumeMapper::SetExposure(double v)
{
  this->Image->SetExposure(v);
}
double vtkRTEVolumeMapper::GetExposure()
{
  return this->Image->GetExposure();
}
void vtkRTEVolumeMapper::SetGamma(double v)
{
  this->Image->SetGamma(v);
}
double vtkRTEVolumeMapper::GetGamma()
{
  return this->Image->GetGamma();
}
void vtkRTEVolumeMapper::SetSampleDistance(double v)
{
  this->Image->SetSampleDistance(v);
}
double vtkRTEVolumeMapper::GetSampleDistance()
{
  return this->Image->GetSampleDistance();
}
void vtkRTEVolumeMapper::SetIncludeMediaTerm(bool v)
{
  this->Image->SetIncludeMediaTerm(v);
}
bool vtkRTEVolumeMapper::GetIncludeMediaTerm()
{
  return this->Image->GetIncludeMediaTerm();
}
void vtkRTEVolumeMapper::SetBackend(int v)
{
  this->Image->SetBackend(v);
}
int vtkRTEVolumeMapper::GetBackend()
{
  return this->Image->GetBackend();
}
vtkRTEVolumeRender* vtkRTEVolumeMapper::GetImageFilter()
{
  return this->Image;
}

void vtkRTEVolumeMapper::ReleaseGraphicsResources(vtkWindow* win)
{
  if (this->Texture)
  {
    this->Texture->ReleaseGraphicsResources(win);
    this->Texture->Delete();
    this->Texture = nullptr;
  }
  this->TextureTime = 0;
}

// The image at the view's camera, iw x ih pixels: vtkRTEVolumeRender does nothing when nothing
// changed (LastRenderSeconds and FramesMade count the frames it made)
void vtkRTEVolumeMapper::MakeImage(vtkRenderer* ren, vtkImageData* input, int iw, int ih)
{
  const bool distributed = this->Ranks > 1;
  vtkCamera* camera = ren->GetActiveCamera();
  vtkRTEVolumeRender* f = this->Image;
  if (this->Producer->GetOutputDataObject(0) != input)
  {
    this->Producer->SetOutput(input);
  }
  const int* e = this->WholeExtent;
  if (e[1] >= e[0] && e[3] >= e[2] && e[5] >= e[4])
  {
    this->Producer->SetWholeExtent(this->WholeExtent);
  }
  else
  {
    this->Producer->SetWholeExtent(input->GetExtent());
  }
  f->SetCameraPosition(camera->GetPosition());
  f->SetCameraFocalPoint(camera->GetFocalPoint());
  f->SetCameraViewUp(camera->GetViewUp());
  f->SetCameraViewAngle(camera->GetViewAngle());
  f->SetCameraParallelProjection(camera->GetParallelProjection() != 0);
  f->SetCameraParallelScale(camera->GetParallelScale());
  f->SetImageResolution(iw, ih);
  {
    // an image made inside a render pass: the GUI's abort button must not process events here,
    // and ParaView's IceT is compositing the frame (the ranks' images go through VTK's messages)
    const rtevtk::QuietStageScope quiet;
    const rtevtk::GatherCompositingScope gather;
    const auto t0 = std::chrono::steady_clock::now();
    const vtkMTimeType before = f->GetOutput()->GetMTime();
    if (distributed)
    {
      f->UpdatePiece(this->Rank, this->Ranks, 0);
    }
    else
    {
      f->Update();
    }
    if (f->GetOutput()->GetMTime() != before)
    {
      this->LastRenderSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      ++this->FramesMade;
    }
  }
}

// The image as a texture (uploaded when it changed or, on several ranks, when the view's
// background did); factor > 1 draws it scaled up with linear filtering
void vtkRTEVolumeMapper::UploadTexture(vtkOpenGLRenderWindow* win, vtkImageData* image,
  vtkUnsignedCharArray* color, vtkDataArray* opacity, int iw, int ih, int factor)
{
  const bool distributed = this->Ranks > 1;
  // the image as a texture, premultiplied colour and opacity (uploaded when it changed). On
  // several ranks the frame's compositing (IceT, 8 bits) does not keep premultiplied colours
  // brighter than their opacity (a thin, bright medium), so rank 0 blends the image over the
  // view's background itself and draws the medium's footprint opaque.
  if (!this->Texture)
  {
    this->Texture = vtkTextureObject::New();
  }
  this->Texture->SetContext(win);
  // (ParaView's compositing of the frame renders the ranks over black and puts the view's
  // background in afterwards, so the representation passes it: SetViewBackground)
  double background[3], background2[3];
  std::copy(this->ViewBackground, this->ViewBackground + 3, background);
  std::copy(this->ViewBackground2, this->ViewBackground2 + 3, background2);
  const bool gradient = this->ViewGradient;
  if (this->TextureTime != image->GetMTime() || this->Texture->GetWidth() != static_cast<unsigned>(iw) ||
    this->Texture->GetHeight() != static_cast<unsigned>(ih) ||
    (distributed && (!std::equal(background, background + 3, this->DrawnBackground) ||
      !std::equal(background2, background2 + 3, this->DrawnBackground2) ||
      gradient != this->DrawnGradient)))
  {
    const std::size_t pixels = static_cast<std::size_t>(iw) * ih;
    std::vector<unsigned char> rgba(4 * pixels);
    const unsigned char* rgb = color->GetPointer(0);
    for (std::size_t p = 0; p < pixels; ++p)
    {
      const double a = std::min(1.0, std::max(0.0, opacity->GetTuple1(static_cast<vtkIdType>(p))));
      if (!distributed)
      {
        rgba[4 * p + 0] = rgb[3 * p + 0];
        rgba[4 * p + 1] = rgb[3 * p + 1];
        rgba[4 * p + 2] = rgb[3 * p + 2];
        rgba[4 * p + 3] = static_cast<unsigned char>(std::lround(255.0 * a));
        continue;
      }
      const bool footprint = a > 0.0 || rgb[3 * p] || rgb[3 * p + 1] || rgb[3 * p + 2];
      // the background behind this pixel: a colour, or a gradient from bottom to top
      const double t = ih > 1 ? static_cast<double>(p / iw) / (ih - 1) : 0.0;
      for (int c = 0; c < 3; ++c)
      {
        const double b = gradient ? (1.0 - t) * background[c] + t * background2[c] : background[c];
        const double v = rgb[3 * p + c] + (1.0 - a) * 255.0 * b;
        rgba[4 * p + c] = footprint ? static_cast<unsigned char>(std::min(255.0, std::max(0.0, std::round(v)))) : 0;
      }
      rgba[4 * p + 3] = footprint ? 255 : 0;
    }
    std::copy(background, background + 3, this->DrawnBackground);
    std::copy(background2, background2 + 3, this->DrawnBackground2);
    this->DrawnGradient = gradient;
    const int filter = factor > 1 ? vtkTextureObject::Linear : vtkTextureObject::Nearest;
    this->Texture->SetMinificationFilter(filter);
    this->Texture->SetMagnificationFilter(filter);
    this->Texture->SetWrapS(vtkTextureObject::ClampToEdge);
    this->Texture->SetWrapT(vtkTextureObject::ClampToEdge);
    this->Texture->Create2DFromRaw(iw, ih, 4, VTK_UNSIGNED_CHAR, rgba.data());
    this->TextureTime = image->GetMTime();
  }

}

// Drawn pixel for pixel over the viewport (x0, y0, width, height)
void vtkRTEVolumeMapper::DrawTexture(vtkOpenGLRenderWindow* win, int width, int height, int x0,
  int y0, int iw, int ih, int factor)
{
  // out = colour + (1 - opacity) x what is there
  vtkOpenGLState* state = win->GetState();
  vtkOpenGLState::ScopedglEnableDisable blend(state, GL_BLEND);
  vtkOpenGLState::ScopedglEnableDisable depth(state, GL_DEPTH_TEST);
  vtkOpenGLState::ScopedglBlendFuncSeparate blendFunc(state);
  vtkOpenGLState::ScopedglDepthMask depthMask(state);
  state->vtkglEnable(GL_BLEND);
  state->vtkglDisable(GL_DEPTH_TEST);
  state->vtkglDepthMask(GL_FALSE);
  state->vtkglBlendFuncSeparate(GL_ONE, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  this->Texture->Activate();
  if (factor == 1)
  {
    this->Texture->CopyToFrameBuffer(0, 0, width - 1, height - 1, x0, y0, width, height, nullptr, nullptr);
  }
  else
  {
    this->Texture->CopyToFrameBuffer(0, 0, iw - 1, ih - 1, x0, y0, x0 + width - 1, y0 + height - 1,
      width, height, nullptr, nullptr);
  }
  this->Texture->Deactivate();
}

void vtkRTEVolumeMapper::Render(vtkRenderer* ren, vtkVolume*)
{
  this->LastRenderSeconds = 0.0;
  vtkImageData* input = vtkImageData::SafeDownCast(this->GetDataSetInput());
  vtkOpenGLRenderWindow* win = vtkOpenGLRenderWindow::SafeDownCast(ren->GetRenderWindow());
  const bool distributed = this->Ranks > 1;
  // on one rank nothing to draw is a reason to stop; on several every rank takes part (collective)
  if (!input || !win || (!distributed && input->GetNumberOfPoints() == 0))
  {
    return;
  }
  int width = 0, height = 0, x0 = 0, y0 = 0;
  ren->GetTiledSizeAndOrigin(&width, &height, &x0, &y0);
  if (width < 1 || height < 1)
  {
    return;
  }
  // an interactive frame (the user drags the camera: ParaView raises the update rate) is made
  // at 1/InteractiveSubsample of the viewport's pixels and drawn scaled up
  const int factor = win->GetDesiredUpdateRate() > 1.0 ? std::max(1, this->InteractiveSubsample) : 1;
  const int iw = std::max(1, (width + factor - 1) / factor);
  const int ih = std::max(1, (height + factor - 1) / factor);
  this->MakeImage(ren, input, iw, ih);
  // making the image may have let the application draw elsewhere (the GUI's progress bar):
  // this window's context is the one to draw in
  win->MakeCurrent();
  vtkImageData* image = this->Image->GetOutput();
  int dims[3];
  image->GetDimensions(dims);
  vtkUnsignedCharArray* color =
    vtkUnsignedCharArray::SafeDownCast(image->GetPointData()->GetArray("Color"));
  vtkDataArray* opacity = image->GetPointData()->GetArray("Opacity");
  if (!color || !opacity || dims[0] != iw || dims[1] != ih)
  {
    return; // the filter reported why (bad input or options)
  }
  this->UploadTexture(win, image, color, opacity, iw, ih, factor);
  this->DrawTexture(win, width, height, x0, y0, iw, ih, factor);
  this->LastImageSize[0] = iw;
  this->LastImageSize[1] = ih;
}

void vtkRTEVolumeMapper::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "LastRenderSeconds: " << this->LastRenderSeconds << "\n";
}
