#include "vtkSMRTEArrayListDomain.h"

#include "vtkDataObject.h"
#include "vtkObjectFactory.h"
#include "vtkPVArrayInformation.h"
#include "vtkPVDataInformation.h"
#include "vtkPVDataSetAttributesInformation.h"
#include "vtkPVXMLElement.h"
#include "vtkSMPropertyHelper.h"
#include "vtkSMVectorProperty.h"

vtkStandardNewMacro(vtkSMRTEArrayListDomain);

namespace
{
std::string Attribute(vtkPVXMLElement* element, const char* name)
{
  const char* value = element->GetAttribute(name);
  return value ? value : "";
}
} // namespace

int vtkSMRTEArrayListDomain::ReadXMLAttributes(vtkSMProperty* property, vtkPVXMLElement* element)
{
  this->DefaultArray = Attribute(element, "default_array");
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
