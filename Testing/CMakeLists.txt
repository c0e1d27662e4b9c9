# Tests of the whole product: an independent Monte Carlo reference and the pvbatch tests of the
# plugin (the core's own tests are in Kernels/tests).
find_package(Threads REQUIRED)
add_executable(rte_mc_reference Reference/MonteCarlo.cpp)
target_link_libraries(rte_mc_reference PRIVATE Threads::Threads)
add_executable(rte_mc_voxel Reference/MonteCarloVoxel.cpp)
target_link_libraries(rte_mc_voxel PRIVATE Threads::Threads)
if (CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(rte_mc_reference PRIVATE -O3)
  target_compile_options(rte_mc_voxel PRIVATE -O3)
endif ()
# The references checked on their own: the voxel Monte Carlo against the homogeneous one, the
# closed form and energy conservation; MCX-CL (pmcxcl, installed into .mcx/ by setup.sh when
# PyPI is reachable; skipped, 77, without it) against the voxel Monte Carlo.
find_program(RTE_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)

add_test(NAME Reference.VoxelMC COMMAND "${RTE_SYSTEM_PYTHON}"
  "${CMAKE_CURRENT_SOURCE_DIR}/Python/ref_check_voxel_mc.py"
  --mc-voxel "$<TARGET_FILE:rte_mc_voxel>" --mc "$<TARGET_FILE:rte_mc_reference>"
  --work "${CMAKE_CURRENT_BINARY_DIR}")
add_test(NAME Reference.MCX COMMAND "${RTE_SYSTEM_PYTHON}"
  "${CMAKE_CURRENT_SOURCE_DIR}/Python/ref_check_mcx.py" --mc-voxel "$<TARGET_FILE:rte_mc_voxel>"
  --mcx-path "${PROJECT_SOURCE_DIR}/.mcx" --work "${CMAKE_CURRENT_BINARY_DIR}")
# The solver against MCX (1e8 photons per scene, committed in Data/MCX/) on the scenes users
# bring (Reference/mcx_scenes.py): the errors printed next to the issue's targets, checked
# against regression bounds, on the CPU backend (the other backends agree with it to 1e-4:
# Kernels.Backends, Kernels.HardCases.*; on the GPU machine the script runs with --backend).
add_test(NAME Reference.MCXScenes.CPU COMMAND "${RTE_SYSTEM_PYTHON}"
  "${CMAKE_CURRENT_SOURCE_DIR}/Python/check_mcx_scenes.py" --solver "$<TARGET_FILE:rte_solve>"
  --backend CPU --check --work "${CMAKE_CURRENT_BINARY_DIR}/mcx_scenes_cpu")
set_tests_properties(Reference.MCXScenes.CPU PROPERTIES LABELS "reference;accuracy" TIMEOUT 900)
# The same scenes with the media term from the diffusion solve alone (InitialApproximation's
# guess, no iteration), with the iteration bootstrapped from it (rte/Diffusion.h), and with the
# first collisions of the light's own cell left to the lattice (no_near_light, the default before),
# and with the midpoint in-scatter rule (midpoint, the default before the thick-step rule).
foreach (mode diffusion bootstrap no_near_light midpoint)
  add_test(NAME Reference.MCXScenes.${mode}.CPU COMMAND "${RTE_SYSTEM_PYTHON}"
    "${CMAKE_CURRENT_SOURCE_DIR}/Python/check_mcx_scenes.py" --solver "$<TARGET_FILE:rte_solve>"
    --backend CPU --mode ${mode} --check --work "${CMAKE_CURRENT_BINARY_DIR}/mcx_scenes_${mode}_cpu")
  set_tests_properties(Reference.MCXScenes.${mode}.CPU PROPERTIES LABELS "reference;accuracy" TIMEOUT 900)
endforeach ()
# Accelerated and plain iteration reach the same solution on those scenes (issue 14: <= 1e-5).
add_test(NAME Reference.MCXScenes.acceleration.CPU COMMAND "${RTE_SYSTEM_PYTHON}"
  "${CMAKE_CURRENT_SOURCE_DIR}/Python/check_acceleration_mcx.py" --solver "$<TARGET_FILE:rte_solve>")
set_tests_properties(Reference.MCXScenes.acceleration.CPU PROPERTIES LABELS "reference;accuracy" TIMEOUT 1200)
set_tests_properties(Reference.VoxelMC Reference.MCX PROPERTIES LABELS "reference" TIMEOUT 900)
set_tests_properties(Reference.MCX PROPERTIES SKIP_RETURN_CODE 77)

# The fuzzer (scripts/fuzz.sh): a clang + sanitizer build of the core, the committed regression
# inputs replayed, then a short fuzzing session. Skipped (77) without clang.
add_test(NAME Kernels.Fuzz COMMAND bash "${PROJECT_SOURCE_DIR}/scripts/fuzz.sh" 60)
set_tests_properties(Kernels.Fuzz PROPERTIES LABELS "kernels;fuzz" TIMEOUT 1200
  SKIP_RETURN_CODE 77 ENVIRONMENT "RTE_FUZZ_BUILD_DIR=${PROJECT_BINARY_DIR}/fuzz-build")

if (NOT RTE_BUILD_PLUGIN)
  return()
endif ()

find_program(RTE_PVBATCH pvbatch REQUIRED)
find_program(RTE_XVFB_RUN xvfb-run)
set(rte_python_dir "${CMAKE_CURRENT_SOURCE_DIR}/Python")
set(rte_work_dir "${CMAKE_CURRENT_BINARY_DIR}/work")
file(MAKE_DIRECTORY "${rte_work_dir}")

# rte_add_pvbatch_test(NAME script [RENDERS] [ARGS ...]): run a pvbatch test script with the
# plugin; RENDERS runs it under xvfb-run (Debian's ParaView renders through X).
function (rte_add_pvbatch_test name script)
  cmake_parse_arguments(arg "RENDERS" "TIMEOUT" "ARGS;LABELS" ${ARGN})
  set(cmd "${RTE_PVBATCH}")
  if (arg_RENDERS)
    if (NOT RTE_XVFB_RUN)
      message(FATAL_ERROR "xvfb-run is needed for the rendering tests (apt install xvfb)")
    endif ()
    set(cmd bash "${rte_python_dir}/xvfb_retry.sh" "${RTE_XVFB_RUN}" "${RTE_PVBATCH}")
  endif ()
  add_test(NAME "${name}"
    COMMAND ${cmd} "${rte_python_dir}/${script}" --plugin "$<TARGET_FILE:RadiativeTransfer>"
            --work "${rte_work_dir}" ${arg_ARGS}
    WORKING_DIRECTORY "${rte_work_dir}")
  if (NOT arg_TIMEOUT)
    set(arg_TIMEOUT 600)
  endif ()
  set_tests_properties("${name}" PROPERTIES TIMEOUT ${arg_TIMEOUT} LABELS "pvbatch;${arg_LABELS}"
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
  if (arg_RENDERS)
    # xvfb-run -a picks "the first free display" without a lock: two started at once under
    # ctest -j can take the same one, and one of them aborts creating its window (seen in CI)
    set_tests_properties("${name}" PROPERTIES RESOURCE_LOCK xvfb)
  endif ()
endfunction ()

# rte_add_mpi_test(NAME script TIMEOUT LABELS [ARGS ...]): a driver run by Debian's python3 that
# starts mpirun itself, with the plugin, pvbatch and mpiexec (oversubscribed, as root)
function (rte_add_mpi_test name script timeout labels)
  add_test(NAME "${name}"
    COMMAND "${RTE_SYSTEM_PYTHON}" "${rte_python_dir}/${script}" ${ARGN}
            --plugin "$<TARGET_FILE:RadiativeTransfer>" --pvbatch "${RTE_PVBATCH}"
            --mpiexec "${RTE_MPIEXEC}" --work "${rte_work_dir}"
    WORKING_DIRECTORY "${rte_work_dir}")
  set_tests_properties("${name}" PROPERTIES TIMEOUT ${timeout} LABELS "${labels}"
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
endfunction ()

rte_add_pvbatch_test(Physics.PureAbsorber test_absorber.py)
rte_add_pvbatch_test(Physics.EnergyBalance test_energy_balance.py)
rte_add_pvbatch_test(Physics.MonteCarlo test_monte_carlo.py ARGS --mc "$<TARGET_FILE:rte_mc_reference>")
rte_add_pvbatch_test(Physics.Convergence test_convergence.py)
rte_add_pvbatch_test(Plugin.Pipeline test_pipeline.py RENDERS)
rte_add_pvbatch_test(Physics.Inputs test_inputs.py)
rte_add_pvbatch_test(Plugin.Effects test_effects.py)
rte_add_pvbatch_test(Plugin.Outputs test_outputs.py)
rte_add_pvbatch_test(Plugin.Representation test_representation.py RENDERS)
# RTE Volume Render's image against Mitsuba 3 (an independent path tracer; references committed
# in Testing/Data/Mitsuba, made by Testing/Reference/mitsuba_images.py)
rte_add_pvbatch_test(Reference.MitsubaImages test_mitsuba_images.py LABELS "reference;accuracy")
# the same bounds on the OpenCL backend (PoCL in CI), two scenes
rte_add_pvbatch_test(Reference.MitsubaImages.OpenCL test_mitsuba_images.py LABELS "reference;accuracy"
  ARGS --backend 2 --scenes sphere_g0,cube_g0 --json mitsuba_images_opencl.json)
foreach (group arrays values structure properties resources)
  rte_add_pvbatch_test(BadInput.${group} test_bad_input.py ARGS --group ${group} LABELS "badinput")
endforeach ()

# Distributed runs: mpirun -np 1, 2, 4 pvbatch (oversubscribed), driven by Debian's python3
find_program(RTE_MPIEXEC NAMES mpiexec mpirun REQUIRED)
find_program(RTE_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
rte_add_mpi_test(Distributed.Slabs test_distributed.py 1200 "distributed")

# The filters from plain VTK Python (no paraview.simple, no plugin), 1 process and mpirun -np 2,
# against the plugin's pipeline (pvbatch, 1 and 2 ranks: IceT against the VTK-only compositor)
if (RTE_WRAP_PYTHON)
  rte_add_mpi_test(Plugin.PlainVTK test_plain_vtk.py 600 "distributed;plugin" --rte-python "${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/rte-python")
endif ()

# Upstreams other than RTE Scene (a .pvti in pieces, ExtractSubset) under mpirun -np 2 and 4:
# the solution equals the one-rank run's
rte_add_mpi_test(Distributed.Upstream test_upstream.py 600 "distributed")

# Fault injection under MPI: mpirun -np 2, 4 pvbatch with one rank's backend failing on purpose
rte_add_mpi_test(Distributed.FaultInjection test_fault_injection.py 900 "distributed")

# Abort from a progress observer, Ctrl-C (SIGINT) and TimeLimit in every long stage, driven by
# Debian's python3 (it sends the signals)
add_test(NAME Plugin.Abort
  COMMAND "${RTE_SYSTEM_PYTHON}" "${rte_python_dir}/test_abort.py"
          --plugin "$<TARGET_FILE:RadiativeTransfer>" --pvbatch "${RTE_PVBATCH}" --work "${rte_work_dir}"
  WORKING_DIRECTORY "${rte_work_dir}")
set_tests_properties(Plugin.Abort PROPERTIES TIMEOUT 900 LABELS "pvbatch")

# The README's pvbatch snippet, as written
add_test(NAME Plugin.ReadmeSnippet
  COMMAND "${RTE_SYSTEM_PYTHON}" "${rte_python_dir}/test_readme_snippet.py"
          --plugin "$<TARGET_FILE:RadiativeTransfer>" --pvbatch "${RTE_PVBATCH}"
          --readme "${PROJECT_SOURCE_DIR}/README.md" --work "${rte_work_dir}"
  WORKING_DIRECTORY "${rte_work_dir}")
set_tests_properties(Plugin.ReadmeSnippet PROPERTIES TIMEOUT 900 LABELS "pvbatch")

# A pvserver session over loopback: mpirun -np 2 pvserver, driven by pvpython
find_program(RTE_PVSERVER pvserver REQUIRED)
find_program(RTE_PVPYTHON pvpython REQUIRED)
add_test(NAME Distributed.PVServer
  COMMAND "${RTE_SYSTEM_PYTHON}" "${rte_python_dir}/test_pvserver.py"
          --plugin "$<TARGET_FILE:RadiativeTransfer>" --pvserver "${RTE_PVSERVER}"
          --pvpython "${RTE_PVPYTHON}" --mpiexec "${RTE_MPIEXEC}"
  WORKING_DIRECTORY "${rte_work_dir}")
set_tests_properties(Distributed.PVServer PROPERTIES TIMEOUT 600 LABELS "distributed"
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")

# The RTE Volume representation on several ranks (mpirun pvbatch 2 and 4, pvserver -np 2)
# against one rank, all under one X server
add_test(NAME Distributed.Representation
  COMMAND bash "${rte_python_dir}/xvfb_retry.sh" "${RTE_XVFB_RUN}" "${RTE_SYSTEM_PYTHON}"
          "${rte_python_dir}/test_representation_dist.py"
          --plugin "$<TARGET_FILE:RadiativeTransfer>" --pvbatch "${RTE_PVBATCH}"
          --pvserver "${RTE_PVSERVER}" --pvpython "${RTE_PVPYTHON}" --mpiexec "${RTE_MPIEXEC}"
          --work "${rte_work_dir}"
  WORKING_DIRECTORY "${rte_work_dir}")
set_tests_properties(Distributed.Representation PROPERTIES TIMEOUT 900
  LABELS "distributed" RESOURCE_LOCK xvfb)

# ---------------------------------------------------------------------------------------------
# GUI and install tests (added by the GUI/install test work)
#   Plugin.GUI: the real paraview client (not pvbatch) under Xvfb runs gui_test.py
#     (--script ... --exit), which loads the plugin, runs the three filters on a 48 x 48 x 24
#     cloud, shows the image in the GUI's render view and compares a 320 x 240 screenshot with
#     Data/Baseline/gui.png; shows a pipeline made by the GUI's defaults only as RTE Volume at
#     three cameras (each frame against RTE Volume Render's image, the first against
#     Data/Baseline/gui_representation.png); it also presses ParaView's abort button (through
#     the plugin's test hook, as a click) 1 s into each long stage and checks that the stage
#     stops and runs again. paraview exits 0 after an exception in a --script, so gui_run.sh
#     decides from the status file the script writes (PASS/FAIL and the measured difference).
#     RTE_UPDATE_BASELINE=1 in ctest's environment writes a missing baseline.
#   Plugin.Install: cmake --install of this build into a temporary prefix under the work
#     folder, then pvbatch with PV_PLUGIN_PATH only (no LoadPlugin) runs RTE Scene and
#     RTE Initial Approximation and checks the DirectFluence array.
find_program(RTE_PARAVIEW_GUI paraview)
if (RTE_PARAVIEW_GUI AND RTE_XVFB_RUN)
  add_test(NAME Plugin.GUI
    COMMAND bash "${rte_python_dir}/gui_run.sh" --plugin "$<TARGET_FILE:RadiativeTransfer>"
            --work "${rte_work_dir}/gui" --paraview "${RTE_PARAVIEW_GUI}"
            --xvfb-run "${RTE_XVFB_RUN}" --timeout 300
    WORKING_DIRECTORY "${rte_work_dir}")
  set_tests_properties(Plugin.GUI PROPERTIES TIMEOUT 360 LABELS "gui" RESOURCE_LOCK xvfb
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
else ()
  message(WARNING "RTE: the paraview GUI client or xvfb-run not found: Plugin.GUI not registered")
endif ()
add_test(NAME Plugin.Install
  COMMAND bash "${rte_python_dir}/install_test.sh" --build "${PROJECT_BINARY_DIR}"
          --work "${rte_work_dir}/install" --cmake "${CMAKE_COMMAND}" --pvbatch "${RTE_PVBATCH}"
  WORKING_DIRECTORY "${rte_work_dir}")
set_tests_properties(Plugin.Install PROPERTIES TIMEOUT 300 LABELS "install"
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
# ------------------------------------------------------------- end of GUI and install tests

# The real-data example (Examples/brain.py) on a coarse grid; skipped (77) without PyPI.
if (RTE_XVFB_RUN)
  add_test(NAME Examples.Brain COMMAND bash "${rte_python_dir}/run_brain_example.sh"
    "${RTE_PVBATCH}" "${RTE_XVFB_RUN}" "$<TARGET_FILE:RadiativeTransfer>" "${rte_work_dir}")
  set_tests_properties(Examples.Brain PROPERTIES LABELS "examples" TIMEOUT 600 SKIP_RETURN_CODE 77
    RESOURCE_LOCK xvfb)
endif ()

