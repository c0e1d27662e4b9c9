#include "vtkRTEVolumeRepresentation.h"

#include "vtkRTEVolumeMapper.h"

#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkMath.h"
#include "vtkMultiProcessController.h"
#include "vtkObjectFactory.h"
#include "vtkPVRenderView.h"
#include "vtkRenderer.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkVolume.h"

#include <algorithm>

vtkStandardNewMacro(vtkRTEVolumeRepresentation);

vtkRTEVolumeRepresentation::vtkRTEVolumeRepresentation()
{
  this->Volume->SetMapper(this->Mapper);
  vtkMath::UninitializeBounds(this->DataBounds);
}

vtkRTEVolumeRepresentation::~vtkRTEVolumeRepresentation() = default;

int vtkRTEVolumeRepresentation::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  info->Set(vtkAlgorithm::INPUT_IS_OPTIONAL(), 1);
  return 1;
}

void vtkRTEVolumeRepresentation::SetVisibility(bool val)
{
  this->Superclass::SetVisibility(val);
  this->Volume->SetVisibility(val ? 1 : 0);
}

void vtkRTEVolumeRepresentation::SetExposure(double v)
{
  this->Mapper->SetExposure(v);
}
void vtkRTEVolumeRepresentation::SetGamma(double v)
{
  this->Mapper->SetGamma(v);
}
void vtkRTEVolumeRepresentation::SetSampleDistance(double v)
{
  this->Mapper->SetSampleDistance(v);
}
void vtkRTEVolumeRepresentation::SetIncludeMediaTerm(bool v)
{
  this->Mapper->SetIncludeMediaTerm(v);
}
void vtkRTEVolumeRepresentation::SetBackend(int v)
{
  this->Mapper->SetBackend(v);
}
void vtkRTEVolumeRepresentation::SetInteractiveSubsample(int v)
{
  this->Mapper->SetInteractiveSubsample(v);
}
int* vtkRTEVolumeRepresentation::GetLastImageSize()
{
  return this->Mapper->GetLastImageSize();
}
vtkRTEVolumeMapper* vtkRTEVolumeRepresentation::GetMapper()
{
  return this->Mapper;
}
int vtkRTEVolumeRepresentation::GetFramesMade()
{
  return this->Mapper->GetFramesMade();
}
double vtkRTEVolumeRepresentation::GetLastFrameSeconds()
{
  return this->Mapper->GetLastRenderSeconds();
}

int vtkRTEVolumeRepresentation::RequestData(
  vtkInformation* request, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkMath::UninitializeBounds(this->DataBounds);
  this->Cache = nullptr;
  this->WholeExtent[0] = this->WholeExtent[2] = this->WholeExtent[4] = 0;
  this->WholeExtent[1] = this->WholeExtent[3] = this->WholeExtent[5] = -1;
  if (inputVector[0]->GetNumberOfInformationObjects() == 1)
  {
    vtkStreamingDemandDrivenPipeline::GetWholeExtent(
      inputVector[0]->GetInformationObject(0), this->WholeExtent);
    if (vtkImageData* input = vtkImageData::GetData(inputVector[0], 0))
    {
      this->Cache = vtkSmartPointer<vtkImageData>::New();
      this->Cache->ShallowCopy(input);
      // the renderer's domain box reaches half a spacing beyond the outer lattice points
      const double* o = this->Cache->GetOrigin();
      const double* sp = this->Cache->GetSpacing();
      const int* ext = this->Cache->GetExtent();
      for (int a = 0; a < 3; ++a)
      {
        double lo = o[a] + sp[a] * (this->WholeExtent[2 * a] - 0.5);
        double hi = o[a] + sp[a] * (this->WholeExtent[2 * a + 1] + 0.5);
        this->WholeBounds[2 * a] = std::min(lo, hi);
        this->WholeBounds[2 * a + 1] = std::max(lo, hi);
        if (this->Cache->GetNumberOfPoints() > 0)
        {
          lo = o[a] + sp[a] * (ext[2 * a] - 0.5);
          hi = o[a] + sp[a] * (ext[2 * a + 1] + 0.5);
          this->DataBounds[2 * a] = std::min(lo, hi);
          this->DataBounds[2 * a + 1] = std::max(lo, hi);
        }
      }
    }
  }
  return this->Superclass::RequestData(request, inputVector, outputVector);
}

int vtkRTEVolumeRepresentation::ProcessViewRequest(
  vtkInformationRequestKey* request_type, vtkInformation* inInfo, vtkInformation* outInfo)
{
  if (!this->Superclass::ProcessViewRequest(request_type, inInfo, outInfo))
  {
    return 0;
  }
  vtkMultiProcessController* controller = vtkMultiProcessController::GetGlobalController();
  const int ranks = controller ? controller->GetNumberOfProcesses() : 1;
  if (request_type == vtkPVView::REQUEST_UPDATE())
  {
    vtkPVRenderView::SetPiece(inInfo, this, this->Cache);
    // the volume stays where it was computed (never delivered to a remote client)
    vtkPVRenderView::SetDeliverToClientAndRenderingProcesses(inInfo, this, false, false);
    vtkPVRenderView::SetGeometryBounds(inInfo, this, this->DataBounds);
    vtkPVRenderView::SetRequiresDistributedRendering(inInfo, this, true);
    vtkPVRenderView* rview = vtkPVRenderView::SafeDownCast(this->GetView());
    if (ranks > 1 && rview && rview->GetRemoteRenderingAvailable())
    {
      // translucent: ParaView composites the ranks' frames in visibility order (rank 0 holds
      // the whole image, the others transparent pixels)
      outInfo->Set(vtkPVRenderView::NEED_ORDERED_COMPOSITING(), 1);
      vtkPVRenderView::SetOrderedCompositingConfiguration(
        inInfo, this, vtkPVRenderView::USE_BOUNDS_FOR_REDISTRIBUTION, this->WholeBounds);
    }
  }
  else if (request_type == vtkPVView::REQUEST_UPDATE_LOD())
  {
    vtkPVRenderView::SetRequiresDistributedRenderingLOD(inInfo, this, true);
  }
  else if (request_type == vtkPVView::REQUEST_RENDER())
  {
    this->Mapper->SetWholeExtent(this->WholeExtent);
    vtkPVRenderView* rview = vtkPVRenderView::SafeDownCast(this->GetView());
    if (rview)
    {
      // the view's background as the renderer has it before the frame's compositing
      vtkRenderer* renderer = rview->GetRenderer();
      this->Mapper->SetViewBackground(renderer->GetBackground(), renderer->GetBackground2(),
        renderer->GetGradientBackground());
    }
    if (ranks > 1 && rview && !rview->GetRemoteRenderingAvailable())
    {
      // ParaView renders this frame on rank 0 alone (a rank could not open a display when the
      // view was made): its slab is not the volume, and the other ranks take no part in the
      // frame, so the representation draws nothing rather than a part, and says why (once)
      if (!this->ReportedNoParallelRendering)
      {
        vtkErrorMacro("RTE Volume draws nothing: the view renders on rank 0 alone (ParaView "
                      "found no OpenGL on some of the "
          << ranks
          << " ranks when the view was made), and this rank holds only its slab of the "
             "volume. Check that every rank can open a display (DISPLAY, Xvfb; pvbatch and "
             "pvserver skip that probe with --disable-xdisplay-test), or use RTE Volume "
             "Render, which composites without the view. ParaView 5.11 may then wait for the "
             "other ranks in its compositing (docs/Distributed.md).");
        this->ReportedNoParallelRendering = true;
      }
      this->Mapper->SetRanks(1, 0);
      this->Mapper->SetInputDataObject(nullptr);
      return 1;
    }
    this->ReportedNoParallelRendering = false;
    this->Mapper->SetRanks(ranks, controller ? controller->GetLocalProcessId() : 0);
    this->Mapper->SetInputDataObject(vtkPVView::GetDeliveredPiece(inInfo, this));
  }
  return 1;
}

bool vtkRTEVolumeRepresentation::AddToView(vtkView* view)
{
  vtkPVRenderView* rview = vtkPVRenderView::SafeDownCast(view);
  if (rview)
  {
    rview->GetRenderer()->AddVolume(this->Volume);
    return this->Superclass::AddToView(view);
  }
  return false;
}

bool vtkRTEVolumeRepresentation::RemoveFromView(vtkView* view)
{
  vtkPVRenderView* rview = vtkPVRenderView::SafeDownCast(view);
  if (rview)
  {
    rview->GetRenderer()->RemoveVolume(this->Volume);
    return this->Superclass::RemoveFromView(view);
  }
  return false;
}

void vtkRTEVolumeRepresentation::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
}
