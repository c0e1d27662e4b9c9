# The ParaView layer's server-manager classes: a server-side property that tells the filter how
# many values the user gave, so that a repeatable tuple property with an incomplete last tuple is
# an error instead of being cut to whole tuples by ParaView's server manager; and three domains
# that take the filters' defaults from the input's data (arrays by name, the suggested light).
vtk_module_add_module(RadiativeTransfer::ServerManager
  CLASSES vtkSIRTECountedDoubleVectorProperty vtkSMRTEArrayListDomain vtkSMRTEArrayPresentDomain
          vtkSMRTEFieldValueDomain)
