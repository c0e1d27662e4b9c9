#include "vtkSMRTEFieldValueDomain.h"

#include "vtkDataObject.h"
#include "vtkObjectFactory.h"
#include "vtkPVArrayInformation.h"
#include "vtkPVDataInformation.h"
#include "vtkPVDataSetAttributesInformation.h"
#include "vtkPVXMLElement.h"
#include "vtkSMPropertyHelper.h"
#include "vtkSMVectorProperty.h"

vtkStandardNewMacro(vtkSMRTEFieldValueDomain);

int vtkSMRTEFieldValueDomain::ReadXMLAttributes(vtkSMProperty* property, vtkPVXMLElement* element)
{
  this->Array = element->GetAttribute("array") ? element->GetAttribute("array") : "";
  return this->Superclass::ReadXMLAttributes(property, element);
}

int vtkSMRTEFieldValueDomain::SetDefaultValues(vtkSMProperty* property, bool useUncheckedValues)
{
  vtkPVDataInformation* info = this->GetInputDataInformation("Input");
  vtkSMVectorProperty* vp = vtkSMVectorProperty::SafeDownCast(property);
  if (!info || !vp || this->Array.empty())
  {
    return 0;
  }
  vtkPVDataSetAttributesInformation* field = info->GetAttributeInformation(vtkDataObject::FIELD);
  vtkPVArrayInformation* array = field ? field->GetArrayInformation(this->Array.c_str()) : nullptr;
  const int n = static_cast<int>(vp->GetNumberOfElements());
  if (!array || array->GetNumberOfComponents() != n || array->GetNumberOfTuples() != 1)
  {
    return 0; // the domains after this one (e.g. the bounds' centre) decide
  }
  vtkSMPropertyHelper helper(property);
  helper.SetUseUnchecked(useUncheckedValues);
  for (int c = 0; c < n; ++c)
  {
    helper.Set(c, array->GetComponentRange(c)[0]);
  }
  return 1;
}
