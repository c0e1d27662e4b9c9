#include "vtkSIRTECountedDoubleVectorProperty.h"

#include "vtkClientServerStream.h"
#include "vtkObjectFactory.h"
#include "vtkPVXMLElement.h"
#include "vtkSMMessage.h"

vtkStandardNewMacro(vtkSIRTECountedDoubleVectorProperty);

vtkSIRTECountedDoubleVectorProperty::vtkSIRTECountedDoubleVectorProperty() = default;
vtkSIRTECountedDoubleVectorProperty::~vtkSIRTECountedDoubleVectorProperty() = default;

bool vtkSIRTECountedDoubleVectorProperty::ReadXMLAttributes(
  vtkSIProxy* proxy, vtkPVXMLElement* element)
{
  if (!this->Superclass::ReadXMLAttributes(proxy, element))
  {
    return false;
  }
  const char* command = element->GetAttribute("count_command");
  if (!command || !*command)
  {
    vtkErrorMacro("property " << (this->GetXMLName() ? this->GetXMLName() : "?")
                              << " uses vtkSIRTECountedDoubleVectorProperty without count_command");
    return false;
  }
  this->CountCommand = command;
  return true;
}

bool vtkSIRTECountedDoubleVectorProperty::Push(vtkSMMessage* message, int offset)
{
  if (!this->GetInformationOnly() && message->ExtensionSize(ProxyState::property) > offset)
  {
    const ProxyState_Property& prop = message->GetExtension(ProxyState::property, offset);
    vtkClientServerStream stream;
    stream << vtkClientServerStream::Invoke << this->GetVTKObject() << this->CountCommand.c_str()
           << static_cast<int>(prop.value().float64_size()) << vtkClientServerStream::End;
    if (!this->ProcessMessage(stream))
    {
      return false;
    }
  }
  return this->Superclass::Push(message, offset);
}

void vtkSIRTECountedDoubleVectorProperty::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "CountCommand: " << this->CountCommand << "\n";
}
