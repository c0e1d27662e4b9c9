# The "RTE Volume" representation of ParaView's render view: the solution rendered by this
# project's renderer (RTE Volume Render's physics) at the view's camera, every frame.
vtk_module_add_module(RadiativeTransfer::Representation
  CLASSES vtkRTEVolumeRepresentation vtkRTEVolumeMapper)
