# Radiative transfer in participating media: a ParaView plugin suite.
#   Kernels/  solver core (C++, OpenCL, CUDA), no VTK; builds alone with RTE_BUILD_PLUGIN=OFF
#   Filters/  VTK algorithms, thin adapters over the core
#   Plugin/   the ParaView plugin: server-manager XML and the plugin definition
#   Testing/  ctest tests (core tests, pvbatch tests, an independent Monte Carlo reference)
#   Examples/ pvbatch scripts
cmake_minimum_required(VERSION 3.16)
project(RadiativeTransfer VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if (NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif ()

option(RTE_BUILD_PLUGIN "Build the ParaView plugin (needs the ParaView SDK); OFF builds the solver core alone" ON)
option(RTE_ENABLE_OPENCL "Build the OpenCL backend (when OpenCL is found)" ON)
option(RTE_ENABLE_CUDA "Build the CUDA backend (when nvcc is found)" ON)
include(CTest)

add_subdirectory(Kernels)

if (RTE_BUILD_PLUGIN)
  find_package(ParaView REQUIRED)
  include(GNUInstallDirs)
  set(BUILD_SHARED_LIBS ON)
  # Plugin/paraview.plugin is a link to the top-level paraview.plugin: ParaView's
  # paraview_plugin_build() adds the folder holding the scanned file as a subdirectory, which
  # cannot be the top level itself.
  paraview_plugin_scan(
    PLUGIN_FILES "${CMAKE_CURRENT_SOURCE_DIR}/Plugin/paraview.plugin"
    PROVIDES_PLUGINS plugins
    ENABLE_BY_DEFAULT ON)
  paraview_plugin_build(
    RUNTIME_DESTINATION "${CMAKE_INSTALL_BINDIR}"
    LIBRARY_DESTINATION "${CMAKE_INSTALL_LIBDIR}"
    LIBRARY_SUBDIRECTORY "paraview-${ParaView_VERSION_MAJOR}.${ParaView_VERSION_MINOR}/plugins"
    PLUGINS_FILE_NAME "rte.plugins.xml"
    PLUGINS ${plugins})

  # The VTK filters for plain VTK Python (vtkmodules, no paraview.simple): the package rtevtk,
  # e.g. `from rtevtk.RadiativeTransferFilters import vtkRTEFCCIteration` with the build's
  # lib/rte-python on PYTHONPATH (Testing: Plugin.PlainVTK).
  option(RTE_WRAP_PYTHON "Wrap the VTK filters for plain VTK Python" ON)
  if (RTE_WRAP_PYTHON)
    # the Python ParaView's VTK was built for (Debian's, not one earlier on PATH)
    if (NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
      set(Python3_EXECUTABLE /usr/bin/python3)
    endif ()
    find_package(Python3 3.11 EXACT COMPONENTS Interpreter Development.Module REQUIRED)
    if (NOT COMMAND vtk_module_wrap_python)
      include("${ParaView_DIR}/vtk/vtkModuleWrapPython.cmake")
    endif ()
    vtk_module_wrap_python(
      MODULES RadiativeTransfer::Filters
      TARGET RadiativeTransfer::Python
      WRAPPED_MODULES rte_python_modules
      BUILD_STATIC OFF
      INSTALL_HEADERS OFF
      PYTHON_PACKAGE "rtevtk"
      MODULE_DESTINATION "${CMAKE_INSTALL_LIBDIR}/rte-python"
      LIBRARY_DESTINATION "${CMAKE_INSTALL_LIBDIR}"
      CMAKE_DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/rte")
    set(rte_python_init "${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/rte-python/rtevtk/__init__.py")
    file(WRITE "${rte_python_init}"
      "\"\"\"The radiative-transfer VTK filters (RadiativeTransferFilters) for plain VTK Python.\"\"\"\n")
    install(FILES "${rte_python_init}" DESTINATION "${CMAKE_INSTALL_LIBDIR}/rte-python/rtevtk")
    # installed, the module finds the filters' library in the plugin's folder
    set_target_properties(RadiativeTransferFiltersPython PROPERTIES INSTALL_RPATH
      "$ORIGIN/../../paraview-${ParaView_VERSION_MAJOR}.${ParaView_VERSION_MINOR}/plugins/RadiativeTransfer")
  endif ()
endif ()

if (BUILD_TESTING)
  add_subdirectory(Testing)
endif ()
