# The solver core: plain C++ (and OpenCL / CUDA backends), no VTK.
# Builds as part of the whole project, or alone:  cmake -S Kernels -B build-kernels
cmake_minimum_required(VERSION 3.16)
if (CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(RadiativeTransferKernels LANGUAGES C CXX)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  if (NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif ()
  option(RTE_ENABLE_OPENCL "Build the OpenCL backend" ON)
  option(RTE_ENABLE_CUDA "Build the CUDA backend (when nvcc is found)" ON)
  include(CTest)
endif ()

find_package(Threads REQUIRED)

add_library(rteKernels STATIC
  src/PhaseTable.cpp
  src/Problem.cpp
  src/Stages.cpp
  src/Collided.cpp
  src/Diffusion.cpp
  src/Acceleration.cpp
  src/FaultInjection.cpp
  src/Scenes.cpp
  src/Pipeline.cpp
  src/Slabs.cpp
  src/Effects.cpp
  src/BackendFactory.cpp
  src/BackendCommon.cpp
  src/cpu/ThreadPool.cpp
  src/cpu/CpuBackend.cpp)
add_library(RTE::Kernels ALIAS rteKernels)
target_include_directories(rteKernels PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(rteKernels PUBLIC Threads::Threads)
# The CPU backend's threads (rte::ThreadPool's interface): an OpenMP team (OpenMP, the default)
# or the project's own pool of std::threads (Pool), kept so that the two can be measured against
# each other (BENCHMARKS.md: the same speed on the 2-core VM) and for a compiler without OpenMP.
set(RTE_THREADS "OpenMP" CACHE STRING "CPU threading: OpenMP or Pool")
set_property(CACHE RTE_THREADS PROPERTY STRINGS Pool OpenMP)
if (RTE_THREADS STREQUAL "OpenMP")
  find_package(OpenMP REQUIRED COMPONENTS CXX)
  target_link_libraries(rteKernels PUBLIC OpenMP::OpenMP_CXX)
  target_compile_definitions(rteKernels PRIVATE RTE_THREADS_OPENMP=1)
elseif (NOT RTE_THREADS STREQUAL "Pool")
  message(FATAL_ERROR "RTE_THREADS is '${RTE_THREADS}': use Pool or OpenMP")
endif ()
set_target_properties(rteKernels PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(rteKernels PUBLIC cxx_std_17)
if (CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(rteKernels PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wno-unused-parameter>)
  # SIMD loops of the CPU backend: sqrtf without errno and if-conversion of floating-point
  # selects, so that the per-point update (with its inflow terms) is one straight-line body
  # the compiler vectorises across points. Neither flag changes a result: the code never reads
  # errno or floating-point exception flags.
  set_source_files_properties(src/cpu/CpuBackend.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
endif ()

# ---------------------------------------------------------------- OpenCL backend
if (RTE_ENABLE_OPENCL)
  find_package(OpenCL)
  if (OpenCL_FOUND)
    set(rte_cl_inputs
      "${CMAKE_CURRENT_SOURCE_DIR}/include/rte/Portability.h"
      "${CMAKE_CURRENT_SOURCE_DIR}/include/rte/physics/Lattice.h"
      "${CMAKE_CURRENT_SOURCE_DIR}/include/rte/physics/Phase.h"
      "${CMAKE_CURRENT_SOURCE_DIR}/include/rte/physics/Transport.h"
      "${CMAKE_CURRENT_SOURCE_DIR}/include/rte/physics/Marching.h"
      "${CMAKE_CURRENT_SOURCE_DIR}/include/rte/physics/Render.h"
      "${CMAKE_CURRENT_SOURCE_DIR}/include/rte/physics/PerPoint.h"
      "${CMAKE_CURRENT_SOURCE_DIR}/include/rte/Physics.h"
      "${CMAKE_CURRENT_SOURCE_DIR}/include/rte/SyntheticKernels.h"
      "${CMAKE_CURRENT_SOURCE_DIR}/src/opencl/RteKernels.cl")
    set(rte_cl_embedded "${CMAKE_CURRENT_BINARY_DIR}/RteKernelsSource.cpp")
    string(REPLACE ";" "|" rte_cl_inputs_arg "${rte_cl_inputs}")
    add_custom_command(OUTPUT "${rte_cl_embedded}"
      COMMAND "${CMAKE_COMMAND}" "-DOUTPUT=${rte_cl_embedded}" -DSYMBOL=kOpenCLProgramSource
              "-DINPUTS=${rte_cl_inputs_arg}" -P "${CMAKE_CURRENT_SOURCE_DIR}/cmake/EmbedSource.cmake"
      DEPENDS ${rte_cl_inputs} "${CMAKE_CURRENT_SOURCE_DIR}/cmake/EmbedSource.cmake"
      COMMENT "Embedding the OpenCL program" VERBATIM)
    target_sources(rteKernels PRIVATE src/opencl/OpenCLBackend.cpp "${rte_cl_embedded}")
    target_link_libraries(rteKernels PRIVATE OpenCL::OpenCL)
    target_compile_definitions(rteKernels PRIVATE RTE_HAVE_OPENCL)
    message(STATUS "RTE: OpenCL backend enabled")
  else ()
    message(WARNING "RTE: OpenCL not found (install ocl-icd-opencl-dev opencl-headers): no OpenCL backend")
  endif ()
endif ()

# ---------------------------------------------------------------- CUDA backend
if (RTE_ENABLE_CUDA)
  include(CheckLanguage)
  check_language(CUDA)
  if (CMAKE_CUDA_COMPILER)
    if (NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      # Turing, Ampere, Hopper (the H100 is sm_90); CUDA 13 no longer targets older GPUs
      set(CMAKE_CUDA_ARCHITECTURES 75 80 90)
    endif ()
    enable_language(CUDA)
    find_package(CUDAToolkit REQUIRED)
    set(CMAKE_CUDA_STANDARD 17)
    set(CMAKE_CUDA_STANDARD_REQUIRED ON)
    target_sources(rteKernels PRIVATE src/cuda/CudaBackend.cu)
    # the static runtime: the plugin then loads on machines without the CUDA toolkit, and the
    # backend reports "no usable CUDA device" where there is no driver or GPU
    set_target_properties(rteKernels PROPERTIES CUDA_RUNTIME_LIBRARY Static
      CUDA_ARCHITECTURES "${CMAKE_CUDA_ARCHITECTURES}")
    target_link_libraries(rteKernels PRIVATE CUDA::cudart_static)
    target_compile_definitions(rteKernels PRIVATE RTE_HAVE_CUDA)
    target_compile_options(rteKernels PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:-Xptxas=-v --resource-usage>)
    message(STATUS "RTE: CUDA backend enabled for architectures ${CMAKE_CUDA_ARCHITECTURES}")
  else ()
    message(WARNING "RTE: no CUDA compiler found: no CUDA backend")
  endif ()
endif ()

if (BUILD_TESTING)
  add_subdirectory(tests)
endif ()
option(RTE_BUILD_FUZZERS "Build the libFuzzer harness (needs clang; build Kernels alone)" OFF)
if (RTE_BUILD_FUZZERS)
  # sanitize the library too, so that the fuzzer sees its memory errors
  target_compile_options(rteKernels PRIVATE -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=undefined)
  target_link_options(rteKernels PUBLIC -fsanitize=address,undefined)
  add_subdirectory(fuzz)
endif ()
add_subdirectory(bench)
