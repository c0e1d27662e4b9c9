# The ParaView side of VolumeRender's image compositing: ParaView's IceT, registered with the
# VTK-only filters (Filters/vtkRTEImageCompositor.h) when the plugin loads.
vtk_module_add_module(RadiativeTransfer::Compositing
  CLASSES vtkRTEIceTCompositor)
vtk_module_link(RadiativeTransfer::Compositing PRIVATE ParaView::icet)
