#include "vtkSMRTEArrayListDomain.h"

#include "vtkObjectFactory.h"
#include "vtkPVXMLElement.h"
#include "vtkSMPropertyHelper.h"

vtkStandardNewMacro(vtkSMRTEArrayListDomain);

int vtkSMRTEArrayListDomain::ReadXMLAttributes(vtkSMProperty* property, vtkPVXMLElement* element)
{
  this->DefaultArray = element->GetAttribute("default_array") ? element->GetAttribute("default_array") : "";
  return this->Superclass::ReadXMLAttributes(property, element);
}

int vtkSMRTEArrayListDomain::SetDefaultValues(vtkSMProperty* property, bool useUncheckedValues)
{
  for (unsigned int i = 0; !this->DefaultArray.empty() && i < this->GetNumberOfStrings(); ++i)
  {
    if (this->DefaultArray == this->GetString(i))
    {
      vtkSMPropertyHelper helper(property);
      helper.SetUseUnchecked(useUncheckedValues);
      helper.SetInputArrayToProcess(this->GetFieldAssociation(i), this->GetString(i));
      return 1;
    }
  }
  return this->Superclass::SetDefaultValues(property, useUncheckedValues);
}
