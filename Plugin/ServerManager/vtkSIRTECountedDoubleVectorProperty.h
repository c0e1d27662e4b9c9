/**
 * @class vtkSIRTECountedDoubleVectorProperty
 * @brief A double vector property that first tells the VTK object how many values it holds.
 *
 * ParaView's server manager pushes a repeatable property (repeat_command="1") as whole tuples of
 * number_of_elements_per_command values and silently drops an incomplete last tuple: a pvbatch
 * `AdditionalLights=[x, y, z, power, x2, y2, z2]` arrives as one light. With
 * `si_class="vtkSIRTECountedDoubleVectorProperty"` and `count_command="SetFoo"` on the
 * property's XML element, the object's SetFoo(int) receives the number of values the user set
 * before the usual clean and per-tuple commands, so the filter can refuse an incomplete tuple
 * with a message that names the property. Everything else is vtkSIDoubleVectorProperty's.
 */
#ifndef vtkSIRTECountedDoubleVectorProperty_h
#define vtkSIRTECountedDoubleVectorProperty_h

#include "RadiativeTransferServerManagerModule.h"
#include "vtkSIDoubleVectorProperty.h"

#include <string>

class RADIATIVETRANSFERSERVERMANAGER_EXPORT vtkSIRTECountedDoubleVectorProperty
  : public vtkSIDoubleVectorProperty
{
public:
  static vtkSIRTECountedDoubleVectorProperty* New();
  vtkTypeMacro(vtkSIRTECountedDoubleVectorProperty, vtkSIDoubleVectorProperty);
  void PrintSelf(ostream& os, vtkIndent indent) override;

protected:
  vtkSIRTECountedDoubleVectorProperty();
  ~vtkSIRTECountedDoubleVectorProperty() override;

  bool Push(vtkSMMessage* message, int offset) override;
  bool ReadXMLAttributes(vtkSIProxy* proxy, vtkPVXMLElement* element) override;

private:
  vtkSIRTECountedDoubleVectorProperty(const vtkSIRTECountedDoubleVectorProperty&) = delete;
  void operator=(const vtkSIRTECountedDoubleVectorProperty&) = delete;

  std::string CountCommand;
};

#endif
