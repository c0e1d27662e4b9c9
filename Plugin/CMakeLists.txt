# The ParaView layer: the plugin definition, its server-manager XML (no physics, no data
# conversion), server-manager property and domain classes (ServerManager/), the IceT image
# compositor (Compositing/: the filters themselves are VTK only) and, in the GUI client, the
# abort button (Abort/). The scanned paraview.plugin here is a link to the top-level one (see
# README).
set(rte_ui_interfaces)
set(rte_ui_sources)
if (PARAVIEW_USE_QT)
  paraview_plugin_add_auto_start(
    CLASS_NAME pqRTEAbortButton
    INTERFACES rte_abort_interfaces
    SOURCES rte_abort_sources)
  list(APPEND rte_ui_interfaces ${rte_abort_interfaces})
  list(APPEND rte_ui_sources ${rte_abort_sources}
    Abort/pqRTEAbortButton.h Abort/pqRTEAbortButton.cxx)
endif ()
paraview_add_plugin(RadiativeTransfer
  REQUIRED_ON_SERVER
  REQUIRED_ON_CLIENT
  VERSION "${PROJECT_VERSION}"
  MODULES RadiativeTransfer::Filters RadiativeTransfer::ServerManager
    RadiativeTransfer::Compositing RadiativeTransfer::Representation
  MODULE_FILES "${PROJECT_SOURCE_DIR}/Filters/vtk.module"
    "${CMAKE_CURRENT_SOURCE_DIR}/ServerManager/vtk.module"
    "${CMAKE_CURRENT_SOURCE_DIR}/Compositing/vtk.module"
    "${CMAKE_CURRENT_SOURCE_DIR}/Representation/vtk.module"
  SERVER_MANAGER_XML RadiativeTransfer.xml
  UI_INTERFACES ${rte_ui_interfaces}
  SOURCES ${rte_ui_sources})
if (PARAVIEW_USE_QT)
  target_include_directories(RadiativeTransfer PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/Abort")
  target_link_libraries(RadiativeTransfer PRIVATE RadiativeTransfer::Filters)
endif ()
