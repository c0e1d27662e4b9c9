#include "rte/Backend.h"

#include <memory>
#include <string>

namespace rte
{

#ifdef RTE_HAVE_OPENCL
std::unique_ptr<Backend> CreateOpenCLBackend(std::string* why);
#endif
#ifdef RTE_HAVE_CUDA
std::unique_ptr<Backend> CreateCudaBackend(std::string* why, int device);
int CountCudaDevices();
#endif

const char* BackendKindName(BackendKind kind)
{
  switch (kind)
  {
    case BackendKind::Auto: return "Auto";
    case BackendKind::CPU: return "CPU";
    case BackendKind::OpenCL: return "OpenCL";
    case BackendKind::CUDA: return "CUDA";
  }
  return "Unknown";
}

const char* InScatterQuadratureName(InScatterQuadrature q)
{
  switch (q)
  {
    case InScatterQuadrature::Upstream:
      return "Upstream";
    case InScatterQuadrature::ThickStep:
      return "Thick step";
    case InScatterQuadrature::Midpoint:
      break;
  }
  return "Midpoint";
}

std::vector<BackendKind> CompiledBackends()
{
  std::vector<BackendKind> kinds;
#ifdef RTE_HAVE_CUDA
  kinds.push_back(BackendKind::CUDA);
#endif
#ifdef RTE_HAVE_OPENCL
  kinds.push_back(BackendKind::OpenCL);
#endif
  kinds.push_back(BackendKind::CPU);
  return kinds;
}

namespace
{
std::unique_ptr<Backend> TryCreate(BackendKind kind, std::string* why, int cpuThreads)
{
  switch (kind)
  {
    case BackendKind::CPU: return CreateCpuBackend(cpuThreads);
    case BackendKind::OpenCL:
#ifdef RTE_HAVE_OPENCL
      return CreateOpenCLBackend(why);
#else
      *why = "this build has no OpenCL backend (configure with RTE_ENABLE_OPENCL=ON)";
      return nullptr;
#endif
    case BackendKind::CUDA:
#ifdef RTE_HAVE_CUDA
      return CreateCudaBackend(why, -1);
#else
      *why = "this build has no CUDA backend (configure with RTE_ENABLE_CUDA=ON)";
      return nullptr;
#endif
    case BackendKind::Auto: break;
  }
  return nullptr;
}
} // namespace

std::unique_ptr<Backend> CreateBackend(BackendKind requested, std::string* note, int cpuThreads)
{
  std::string log;
  if (requested != BackendKind::Auto)
  {
    std::string why;
    std::unique_ptr<Backend> b = TryCreate(requested, &why, cpuThreads);
    if (b)
    {
      if (note)
      {
        *note = std::string("requested ") + BackendKindName(requested) + ": using " +
          b->Description();
      }
      return b;
    }
    log = std::string("requested backend ") + BackendKindName(requested) +
      " is not available (" + why + "); falling back. ";
  }
  for (BackendKind kind : CompiledBackends())
  {
    if (kind == requested)
    {
      continue;
    }
    std::string why;
    std::unique_ptr<Backend> b = TryCreate(kind, &why, cpuThreads);
    if (b && kind != BackendKind::CPU && b->OnHostCpu())
    {
      // OpenCL on the host's CPU (PoCL) runs the iteration at about a tenth of the CPU backend's
      // speed (BENCHMARKS.md): Auto goes on to the CPU backend; asking for OpenCL still works
      log += b->Description() + " skipped (a CPU device: the CPU backend is faster); ";
      continue;
    }
    if (b)
    {
      if (note)
      {
        *note = log + "Auto: using " + b->Description();
      }
      return b;
    }
    log += std::string(BackendKindName(kind)) + " unavailable (" + why + "); ";
  }
  if (note)
  {
    *note = log;
  }
  return nullptr;
}

int CudaDeviceCount()
{
#ifdef RTE_HAVE_CUDA
  return CountCudaDevices();
#else
  return 0;
#endif
}

std::unique_ptr<Backend> CreateCudaBackendOn(int device, std::string* why)
{
#ifdef RTE_HAVE_CUDA
  return CreateCudaBackend(why, device);
#else
  (void)device;
  if (why)
    *why = "this build has no CUDA backend (configure with RTE_ENABLE_CUDA=ON)";
  return nullptr;
#endif
}

} // namespace rte
