#include "vtkRTEVolumeMapper.h"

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

void vtkRTEVolumeMapper::Render(vtkRenderer* ren, vtkVolume*)
{
  this->LastRenderSeconds = 0.0;
  vtkImageData* input = vtkImageData::SafeDownCast(this->GetDataSetInput());
  vtkOpenGLRenderWindow* win = vtkOpenGLRenderWindow::SafeDownCast(ren->GetRenderWindow());
  if (!input || !win || input->GetNumberOfPoints() == 0)
  {
    return;
  }
  int width = 0, height = 0, x0 = 0, y0 = 0;
  ren->GetTiledSizeAndOrigin(&width, &height, &x0, &y0);
  if (width < 1 || height < 1)
  {
    return;
  }

  // the image at the view's camera: vtkRTEVolumeRender does nothing when nothing changed
  vtkCamera* camera = ren->GetActiveCamera();
  vtkRTEVolumeRender* f = this->Image;
  if (f->GetInput() != input)
  {
    f->SetInputData(input);
  }
  f->SetCameraPosition(camera->GetPosition());
  f->SetCameraFocalPoint(camera->GetFocalPoint());
  f->SetCameraViewUp(camera->GetViewUp());
  f->SetCameraViewAngle(camera->GetViewAngle());
  f->SetCameraParallelProjection(camera->GetParallelProjection() != 0);
  f->SetCameraParallelScale(camera->GetParallelScale());
  f->SetImageResolution(width, height);
  {
    // an image made inside a render pass: the GUI's abort button must not process events here
    const rtevtk::QuietStageScope quiet;
    const auto t0 = std::chrono::steady_clock::now();
    const vtkMTimeType before = f->GetOutput()->GetMTime();
    f->Update();
    if (f->GetOutput()->GetMTime() != before)
    {
      this->LastRenderSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      ++this->FramesMade;
    }
  }
  vtkImageData* image = f->GetOutput();
  int dims[3];
  image->GetDimensions(dims);
  vtkUnsignedCharArray* color =
    vtkUnsignedCharArray::SafeDownCast(image->GetPointData()->GetArray("Color"));
  vtkDataArray* opacity = image->GetPointData()->GetArray("Opacity");
  if (!color || !opacity || dims[0] != width || dims[1] != height)
  {
    return; // the filter reported why (bad input or options)
  }

  // the image as a texture, premultiplied colour and opacity (uploaded when it changed)
  if (!this->Texture)
  {
    this->Texture = vtkTextureObject::New();
  }
  this->Texture->SetContext(win);
  if (this->TextureTime != image->GetMTime() || this->Texture->GetWidth() != static_cast<unsigned>(width) ||
    this->Texture->GetHeight() != static_cast<unsigned>(height))
  {
    const std::size_t pixels = static_cast<std::size_t>(width) * height;
    std::vector<unsigned char> rgba(4 * pixels);
    const unsigned char* rgb = color->GetPointer(0);
    for (std::size_t p = 0; p < pixels; ++p)
    {
      rgba[4 * p + 0] = rgb[3 * p + 0];
      rgba[4 * p + 1] = rgb[3 * p + 1];
      rgba[4 * p + 2] = rgb[3 * p + 2];
      const double a = std::min(1.0, std::max(0.0, opacity->GetTuple1(static_cast<vtkIdType>(p))));
      rgba[4 * p + 3] = static_cast<unsigned char>(std::lround(255.0 * a));
    }
    this->Texture->SetMinificationFilter(vtkTextureObject::Nearest);
    this->Texture->SetMagnificationFilter(vtkTextureObject::Nearest);
    this->Texture->SetWrapS(vtkTextureObject::ClampToEdge);
    this->Texture->SetWrapT(vtkTextureObject::ClampToEdge);
    this->Texture->Create2DFromRaw(width, height, 4, VTK_UNSIGNED_CHAR, rgba.data());
    this->TextureTime = image->GetMTime();
  }

  // drawn pixel for pixel over the viewport: out = colour + (1 - opacity) x what is there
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
  this->Texture->CopyToFrameBuffer(0, 0, width - 1, height - 1, x0, y0, width, height, nullptr, nullptr);
  this->Texture->Deactivate();
}

void vtkRTEVolumeMapper::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "LastRenderSeconds: " << this->LastRenderSeconds << "\n";
}
