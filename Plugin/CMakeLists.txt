# The ParaView layer: the plugin definition, its server-manager XML (no physics, no data
# conversion), one server-manager property class (ServerManager/) and the IceT image compositor
# (Compositing/: the filters themselves are VTK only). The scanned
# paraview.plugin here is a link to the top-level one (see README).
paraview_add_plugin(RadiativeTransfer
  REQUIRED_ON_SERVER
  REQUIRED_ON_CLIENT
  VERSION "${PROJECT_VERSION}"
  MODULES RadiativeTransfer::Filters RadiativeTransfer::ServerManager
    RadiativeTransfer::Compositing
  MODULE_FILES "${PROJECT_SOURCE_DIR}/Filters/vtk.module"
    "${CMAKE_CURRENT_SOURCE_DIR}/ServerManager/vtk.module"
    "${CMAKE_CURRENT_SOURCE_DIR}/Compositing/vtk.module"
  SERVER_MANAGER_XML RadiativeTransfer.xml)
