# The VTK layer: thin adapters that convert vtkImageData to the core's types (Kernels/) and back.
# VTK only (no ParaView): ParaView's IceT compositing comes in through vtkRTEImageCompositor.h
# from the plugin's Compositing module.
set(classes
  vtkRTEStageFilter
  vtkRTEInitialApproximation
  vtkRTEFCCIteration
  vtkRTEVolumeRender
  vtkRTESceneSource)

vtk_module_add_module(RadiativeTransfer::Filters
  CLASSES ${classes}
  SOURCES vtkRTEAdapter.cxx vtkRTEParallel.cxx vtkRTECompositing.cxx
  HEADERS vtkRTEImageCompositor.h vtkRTEStageListener.h
  PRIVATE_HEADERS vtkRTEAdapter.h vtkRTEParallel.h vtkRTECompositing.h)
vtk_module_link(RadiativeTransfer::Filters PRIVATE RTE::Kernels)
