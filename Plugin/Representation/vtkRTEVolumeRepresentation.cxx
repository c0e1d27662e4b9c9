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
#include "vtkVolume.h"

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
  if (inputVector[0]->GetNumberOfInformationObjects() == 1)
  {
    if (vtkImageData* input = vtkImageData::GetData(inputVector[0], 0))
    {
      this->Cache = vtkSmartPointer<vtkImageData>::New();
      this->Cache->ShallowCopy(input);
      if (this->Cache->GetNumberOfPoints() > 0)
      {
        this->Cache->GetBounds(this->DataBounds);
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
  if (request_type == vtkPVView::REQUEST_UPDATE())
  {
    vtkPVRenderView::SetPiece(inInfo, this, this->Cache);
    // the volume stays where it was computed (never delivered to a remote client)
    vtkPVRenderView::SetDeliverToClientAndRenderingProcesses(inInfo, this, false, false);
    vtkPVRenderView::SetGeometryBounds(inInfo, this, this->DataBounds);
    vtkPVRenderView::SetRequiresDistributedRendering(inInfo, this, true);
  }
  else if (request_type == vtkPVView::REQUEST_UPDATE_LOD())
  {
    vtkPVRenderView::SetRequiresDistributedRenderingLOD(inInfo, this, true);
  }
  else if (request_type == vtkPVView::REQUEST_RENDER())
  {
    vtkMultiProcessController* controller = vtkMultiProcessController::GetGlobalController();
    const int ranks = controller ? controller->GetNumberOfProcesses() : 1;
    if (ranks > 1)
    {
      if (!this->WarnedRanks && controller->GetLocalProcessId() == 0)
      {
        vtkWarningMacro("The RTE Volume representation renders in one process only; this server "
                        "has "
          << ranks << " ranks: it draws nothing. Use RTE Volume Render (an image as data) there.");
      }
      this->WarnedRanks = true;
      this->Mapper->SetInputDataObject(nullptr);
    }
    else
    {
      this->Mapper->SetInputDataObject(vtkPVView::GetDeliveredPiece(inInfo, this));
    }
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
