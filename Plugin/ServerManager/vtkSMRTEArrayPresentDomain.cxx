#include "vtkSMRTEArrayPresentDomain.h"

#include "vtkObjectFactory.h"
#include "vtkPVDataInformation.h"
#include "vtkPVDataSetAttributesInformation.h"
#include "vtkPVXMLElement.h"
#include "vtkSMPropertyHelper.h"

vtkStandardNewMacro(vtkSMRTEArrayPresentDomain);

int vtkSMRTEArrayPresentDomain::ReadXMLAttributes(
  vtkSMProperty* property, vtkPVXMLElement* element)
{
  this->Array = element->GetAttribute("array") ? element->GetAttribute("array") : "";
  return this->Superclass::ReadXMLAttributes(property, element);
}

int vtkSMRTEArrayPresentDomain::SetDefaultValues(vtkSMProperty* property, bool useUncheckedValues)
{
  vtkPVDataInformation* info = this->GetInputDataInformation("Input");
  if (!info || info->GetNumberOfPoints() == 0 || this->Array.empty())
  {
    return 0; // nothing known about the input yet: the XML default
  }
  const bool present =
    info->GetPointDataInformation()->GetArrayInformation(this->Array.c_str()) ||
    info->GetCellDataInformation()->GetArrayInformation(this->Array.c_str());
  vtkSMPropertyHelper helper(property);
  helper.SetUseUnchecked(useUncheckedValues);
  helper.Set(present ? 1 : 0);
  return 1;
}
