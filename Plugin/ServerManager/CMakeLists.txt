# The ParaView layer's one C++ class: a server-side property that tells the filter how many values
# the user gave, so that a repeatable tuple property with an incomplete last tuple is an error
# instead of being cut to whole tuples by ParaView's server manager (see the class).
vtk_module_add_module(RadiativeTransfer::ServerManager
  CLASSES vtkSIRTECountedDoubleVectorProperty)
