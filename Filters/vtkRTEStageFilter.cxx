#include "vtkRTEStageFilter.h"

#include "vtkAlgorithm.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"

#include "vtkRTEAdapter.h"
#include "vtkRTEParallel.h"

vtkRTEStageFilter::vtkRTEStageFilter() = default;
vtkRTEStageFilter::~vtkRTEStageFilter() = default;

void vtkRTEStageFilter::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
}

int vtkRTEStageFilter::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  return 1;
}

int vtkRTEStageFilter::RequestUpdateExtent(
  vtkInformation* request, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  // each rank asks for its slab (and the ghost layers the stencil or the samples read); one
  // rank asks for the whole volume
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  rtevtk::RequestLatticeSlab(request, inInfo, outputVector->GetInformationObject(0),
    rtevtk::InputLatticeAssociation(inInfo));
  return 1;
}

int vtkRTEStageFilter::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  const rtevtk::InterruptScope interrupt; // Ctrl-C stops this stage (vtkRTEAdapter.h)
  vtkImageData* input = vtkImageData::GetData(inputVector[0]);
  vtkImageData* output = vtkImageData::GetData(outputVector, 0);
  if (!input || !output)
  {
    vtkErrorMacro(<< this->GetStageName() << " needs image data (vtkImageData) as input.");
    return 0;
  }
  if (!this->ExecuteStage(input, output, inputVector, outputVector))
  {
    return 0;
  }
  rtevtk::ClearReport(this);
  this->UpdateProgress(1.0);
  return 1;
}

bool vtkRTEStageFilter::InputsAgree(
  const rtevtk::Parallel& parallel, bool ok, const std::string& message)
{
  return rtevtk::AgreeOrReportInputError(this, parallel, ok, message);
}

bool vtkRTEStageFilter::ResultsAgree(
  const rtevtk::Parallel& parallel, bool ok, const std::string& message, bool secondary)
{
  if (rtevtk::AgreeAll(parallel, ok))
  {
    return true;
  }
  vtkErrorMacro(<< rtevtk::FailureMessage(parallel, ok, message, secondary));
  return false;
}
