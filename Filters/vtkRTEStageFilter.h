/**
 * @class vtkRTEStageFilter
 * @brief The base of the three stage filters (vtkRTEInitialApproximation, vtkRTEFCCIteration,
 * vtkRTEVolumeRender): what every stage does the same way, once.
 *
 * RequestData is fixed here (the role TTK's ttkAlgorithm plays): Ctrl-C is caught for the
 * stage's duration (rtevtk::InterruptScope), the input and the first output must be
 * vtkImageData (an error naming the stage otherwise), then the subclass's ExecuteStage runs its
 * named steps (validate -> prepare -> solve -> write outputs), and a stage that succeeded
 * forgets its last reported error and reports progress 1. The subclass's steps use the two
 * collective checks below, so that on several ranks every rank fails together and rank 0
 * reports what failed on which rank.
 *
 * Inputs: port 0 takes vtkImageData. RequestUpdateExtent asks upstream for this rank's slab of
 * the lattice with its ghost layers (rtevtk::RequestLatticeSlab), the association (points or
 * cells) passed down from vtkRTEInitialApproximation.
 */
#ifndef vtkRTEStageFilter_h
#define vtkRTEStageFilter_h

#include "RadiativeTransferFiltersModule.h"
#include "vtkImageAlgorithm.h"

#include <string>

namespace rtevtk
{
struct Parallel;
}
class vtkImageData;

class RADIATIVETRANSFERFILTERS_EXPORT vtkRTEStageFilter : public vtkImageAlgorithm
{
public:
  vtkTypeMacro(vtkRTEStageFilter, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

protected:
  vtkRTEStageFilter();
  ~vtkRTEStageFilter() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  // The fixed sequence (see above); not to be overridden: override ExecuteStage.
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  // The stage's name in messages ("FCCIteration").
  virtual const char* GetStageName() const = 0;
  // The stage's steps; `input` and `output` are the image data of port 0 (never null). Returns
  // 1 on success, 0 on failure (the steps have reported why).
  virtual int ExecuteStage(vtkImageData* input, vtkImageData* output,
    vtkInformationVector** inputVector, vtkInformationVector* outputVector) = 0;

  // The input check on all ranks: false on every rank when `ok` is false on any, the gathered
  // message reported once per change of the input or the properties.
  bool InputsAgree(const rtevtk::Parallel& parallel, bool ok, const std::string& message);
  // The stage's result on all ranks: false on every rank when `ok` is false on any, each
  // failing rank's message reported by rank 0 (`secondary`: this rank failed only because
  // another did, e.g. a failed exchange).
  bool ResultsAgree(const rtevtk::Parallel& parallel, bool ok, const std::string& message,
    bool secondary = false);

private:
  vtkRTEStageFilter(const vtkRTEStageFilter&) = delete;
  void operator=(const vtkRTEStageFilter&) = delete;
};

#endif
