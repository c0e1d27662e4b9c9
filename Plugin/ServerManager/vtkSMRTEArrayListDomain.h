/**
 * @class vtkSMRTEArrayListDomain
 * @brief Domains that take a filter's defaults from its input's data (GUI, and pvbatch once the
 * input has been updated): ParaView calls a property's domains in order and keeps the first
 * default one gives, so each of these falls back to the domains after it (or the XML default)
 * when the input lacks what it looks for.
 *
 * - vtkSMRTEArrayListDomain (`<RTEArrayListDomain default_array="Albedo" ...>`): an
 *   ArrayListDomain that selects the array of that name when the input has one.
 * - vtkSMRTEArrayPresentDomain (`<RTEArrayPresentDomain array="Albedo">`): a boolean that
 *   defaults to on when the input has a point or cell array of that name (UseAlbedoArray).
 * - vtkSMRTEFieldValueDomain (`<RTEFieldValueDomain array="SuggestedLightPosition">`): the
 *   values of a one-tuple field-data array of the input with as many components as the
 *   property has elements (LightPosition, LightPower from RTE Scene's suggestions).
 * ParaView tries a property's domains in the order of their names: name these before the
 * fallback ("input_suggestion" sorts before a BoundsDomain "range"), and keep the standard
 * domain beside them (an ArrayListDomain "array_list", a BooleanDomain "bool"): paraview.simple
 * and the GUI find the property's kind through it, also where these classes are missing (a
 * client that loaded the plugin on the server only: the defaults then come from the XML).
 */
#ifndef vtkSMRTEArrayListDomain_h
#define vtkSMRTEArrayListDomain_h

#include "RadiativeTransferServerManagerModule.h"
#include "vtkSMArrayListDomain.h"

#include <string>

class RADIATIVETRANSFERSERVERMANAGER_EXPORT vtkSMRTEArrayListDomain : public vtkSMArrayListDomain
{
public:
  static vtkSMRTEArrayListDomain* New();
  vtkTypeMacro(vtkSMRTEArrayListDomain, vtkSMArrayListDomain);
  int SetDefaultValues(vtkSMProperty* property, bool useUncheckedValues) override;

protected:
  vtkSMRTEArrayListDomain() = default;
  ~vtkSMRTEArrayListDomain() override = default;
  int ReadXMLAttributes(vtkSMProperty* property, vtkPVXMLElement* element) override;

private:
  vtkSMRTEArrayListDomain(const vtkSMRTEArrayListDomain&) = delete;
  void operator=(const vtkSMRTEArrayListDomain&) = delete;
  std::string DefaultArray;
};

#endif
