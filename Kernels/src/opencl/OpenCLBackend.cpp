// The OpenCL backend: buffers, program build and kernel launches around the per-point bodies of
// rte/Physics.h (compiled from the same source as the CPU backend: the kernel program is
// Portability.h + Physics.h + RteKernels.cl, embedded at build time).
//
// Device choice: the first GPU of any platform, else the first device; RTE_OPENCL_DEVICE=text
// picks the first device whose name contains `text`.
#define CL_TARGET_OPENCL_VERSION 120
#include <CL/cl.h>

#include "rte/Acceleration.h"
#include "rte/Backend.h"
#include "rte/Physics.h"

#include "../BackendCommon.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace rte
{
extern const char* const kOpenCLProgramSource; // generated: RteKernelsSource.cpp

namespace
{
std::string ClError(cl_int e)
{
  switch (e)
  {
    case CL_MEM_OBJECT_ALLOCATION_FAILURE: return "CL_MEM_OBJECT_ALLOCATION_FAILURE";
    case CL_OUT_OF_RESOURCES: return "CL_OUT_OF_RESOURCES";
    case CL_OUT_OF_HOST_MEMORY: return "CL_OUT_OF_HOST_MEMORY";
    case CL_INVALID_BUFFER_SIZE: return "CL_INVALID_BUFFER_SIZE";
    case CL_INVALID_WORK_GROUP_SIZE: return "CL_INVALID_WORK_GROUP_SIZE";
    case CL_INVALID_KERNEL_ARGS: return "CL_INVALID_KERNEL_ARGS";
    case CL_BUILD_PROGRAM_FAILURE: return "CL_BUILD_PROGRAM_FAILURE";
    case CL_DEVICE_NOT_FOUND: return "CL_DEVICE_NOT_FOUND";
    case -1001: return "no OpenCL platform (CL_PLATFORM_NOT_FOUND_KHR)";
    default: return "OpenCL error " + std::to_string(e);
  }
}

// RAII for cl_mem.
struct Buffer
{
  cl_mem mem = nullptr;
  std::size_t bytes = 0;
  Buffer() = default;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  ~Buffer() { Release(); }
  void Release()
  {
    if (mem)
    {
      clReleaseMemObject(mem);
      mem = nullptr;
    }
  }
};

class OpenCLContext
{
public:
  ~OpenCLContext()
  {
    for (cl_kernel k : { this->Initial, this->Propagate, this->Iterate, this->MediaView, this->Render })
    {
      if (k)
        clReleaseKernel(k);
    }
    if (this->Program)
      clReleaseProgram(this->Program);
    if (this->Queue)
      clReleaseCommandQueue(this->Queue);
    if (this->Context)
      clReleaseContext(this->Context);
  }

  bool Init(std::string* why)
  {
    cl_device_id chosen = ChooseDevice(why);
    return chosen && this->DescribeDevice(chosen) && this->CreateQueue(why) &&
      this->BuildProgram(why) && this->CreateKernels(why);
  }

private:
  // RTE_OPENCL_DEVICE's device (a part of its name), else the first GPU, else the first device
  static cl_device_id ChooseDevice(std::string* why)
  {
    cl_uint np = 0;
    cl_int e = clGetPlatformIDs(0, nullptr, &np);
    if (e != CL_SUCCESS || np == 0)
    {
      *why = "no OpenCL platform found (" + ClError(e) + ")";
      return nullptr;
    }
    std::vector<cl_platform_id> platforms(np);
    clGetPlatformIDs(np, platforms.data(), nullptr);
    const char* want = std::getenv("RTE_OPENCL_DEVICE");
    cl_device_id chosen = nullptr, firstAny = nullptr;
    for (cl_platform_id pl : platforms)
    {
      cl_uint nd = 0;
      if (clGetDeviceIDs(pl, CL_DEVICE_TYPE_ALL, 0, nullptr, &nd) != CL_SUCCESS || nd == 0)
        continue;
      std::vector<cl_device_id> devices(nd);
      clGetDeviceIDs(pl, CL_DEVICE_TYPE_ALL, nd, devices.data(), nullptr);
      for (cl_device_id d : devices)
      {
        char name[256] = { 0 };
        clGetDeviceInfo(d, CL_DEVICE_NAME, sizeof(name) - 1, name, nullptr);
        cl_device_type type = 0;
        clGetDeviceInfo(d, CL_DEVICE_TYPE, sizeof(type), &type, nullptr);
        if (want && *want)
        {
          if (!chosen && std::strstr(name, want))
            chosen = d;
          continue;
        }
        if (!firstAny)
          firstAny = d;
        if (!chosen && (type & CL_DEVICE_TYPE_GPU))
          chosen = d;
      }
    }
    if (!chosen)
      chosen = (want && *want) ? nullptr : firstAny;
    if (!chosen)
      *why = want && *want ? std::string("no OpenCL device matches RTE_OPENCL_DEVICE=") + want
                           : "no OpenCL device found";
    return chosen;
  }

  bool DescribeDevice(cl_device_id chosen)
  {
    this->Device = chosen;
    char name[256] = { 0 };
    clGetDeviceInfo(chosen, CL_DEVICE_NAME, sizeof(name) - 1, name, nullptr);
    this->Name = name;
    cl_device_type chosenType = 0;
    clGetDeviceInfo(chosen, CL_DEVICE_TYPE, sizeof(chosenType), &chosenType, nullptr);
    this->IsCpu = (chosenType & CL_DEVICE_TYPE_CPU) != 0;
    clGetDeviceInfo(chosen, CL_DEVICE_GLOBAL_MEM_SIZE, sizeof(cl_ulong), &this->GlobalMemory, nullptr);
    clGetDeviceInfo(chosen, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof(cl_ulong), &this->MaxAllocation, nullptr);
    return true;
  }

  bool CreateQueue(std::string* why)
  {
    cl_int e = CL_SUCCESS;
    this->Context = clCreateContext(nullptr, 1, &this->Device, nullptr, nullptr, &e);
    if (e != CL_SUCCESS)
    {
      *why = "clCreateContext failed: " + ClError(e);
      return false;
    }
    this->Queue = clCreateCommandQueue(this->Context, this->Device, 0, &e);
    if (e != CL_SUCCESS)
    {
      *why = "clCreateCommandQueue failed: " + ClError(e);
      return false;
    }
    return true;
  }

  // the program from the one physics source, built for this device (its build log on failure)
  bool BuildProgram(std::string* why)
  {
    cl_int e = CL_SUCCESS;
    const char* src = kOpenCLProgramSource;
    this->Program = clCreateProgramWithSource(this->Context, 1, &src, nullptr, &e);
    if (e != CL_SUCCESS)
    {
      *why = "clCreateProgramWithSource failed: " + ClError(e);
      return false;
    }
    // OpenCL allows 3 ulp for float sqrt and 2.5 ulp for division unless correctly rounded
    // ones are asked for; the physics is written for IEEE results (as C++ and CUDA give them:
    // a light 1e6 spacings away differed by 1.2% on NVIDIA's OpenCL without this).
    std::string buildOptions = "-cl-std=CL1.2";
    cl_device_fp_config fp = 0;
    clGetDeviceInfo(this->Device, CL_DEVICE_SINGLE_FP_CONFIG, sizeof(fp), &fp, nullptr);
    if (fp & CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT)
    {
      buildOptions += " -cl-fp32-correctly-rounded-divide-sqrt";
    }
    // the residual's work-group sums in double where the device has it (as the CPU and CUDA
    // backends sum in double); float sums otherwise
    cl_device_fp_config fp64 = 0;
    clGetDeviceInfo(this->Device, CL_DEVICE_DOUBLE_FP_CONFIG, sizeof(fp64), &fp64, nullptr);
    this->ResidualFp64 = fp64 != 0;
    if (this->ResidualFp64)
    {
      buildOptions += " -DRTE_RESIDUAL_FP64";
    }
    e = clBuildProgram(this->Program, 1, &this->Device, buildOptions.c_str(), nullptr, nullptr);
    if (e != CL_SUCCESS)
    {
      std::size_t len = 0;
      clGetProgramBuildInfo(this->Program, this->Device, CL_PROGRAM_BUILD_LOG, 0, nullptr, &len);
      std::string log(len, '\0');
      clGetProgramBuildInfo(this->Program, this->Device, CL_PROGRAM_BUILD_LOG, len, &log[0], nullptr);
      *why = "the OpenCL program did not build on " + this->Name + ": " + ClError(e) + "\n" +
        log.substr(0, 4000);
      return false;
    }
    return true;
  }

  // the stage kernels, and the sweep's work-group size (a power of two, at most 256)
  bool CreateKernels(std::string* why)
  {
    cl_int e = CL_SUCCESS;
    this->Initial = clCreateKernel(this->Program, "rteInitialApproximationKernel", &e);
    if (e == CL_SUCCESS)
      this->Propagate = clCreateKernel(this->Program, "rtePropagateKernel", &e);
    if (e == CL_SUCCESS)
      this->Iterate = clCreateKernel(this->Program, "rteIterateKernel", &e);
    if (e == CL_SUCCESS)
      this->MediaView = clCreateKernel(this->Program, "rteMediaViewKernel", &e);
    if (e == CL_SUCCESS)
      this->Render = clCreateKernel(this->Program, "rteRenderKernel", &e);
    if (e != CL_SUCCESS)
    {
      *why = "clCreateKernel failed: " + ClError(e);
      return false;
    }
    std::size_t wg = 256;
    clGetKernelWorkGroupInfo(this->Iterate, this->Device, CL_KERNEL_WORK_GROUP_SIZE, sizeof(wg), &wg, nullptr);
    this->GroupSize = 1;
    while (this->GroupSize * 2 <= std::min<std::size_t>(wg, 256))
      this->GroupSize *= 2;
    return true;
  }

public:
  Status Alloc(Buffer& b, std::size_t bytes, const void* host, const char* what)
  {
    b.Release();
    if (bytes == 0)
    {
      bytes = 4; // an empty slab: a valid buffer, nothing to copy
      host = nullptr;
    }
    if (this->MaxAllocation && bytes > this->MaxAllocation)
    {
      return Status::Error(ErrorCode::OutOfMemory,
        std::string(what) + " needs one buffer of " + FormatBytes(bytes) + " but the OpenCL " +
          "device " + this->Name + " allocates at most " + FormatBytes(this->MaxAllocation) +
          " in one buffer");
    }
    cl_int e;
    b.mem = clCreateBuffer(this->Context,
      CL_MEM_READ_WRITE | (host ? CL_MEM_COPY_HOST_PTR : 0), bytes, const_cast<void*>(host), &e);
    if (e != CL_SUCCESS)
    {
      return Status::Error(ErrorCode::OutOfMemory,
        std::string("could not allocate ") + what + " (" + FormatBytes(bytes) + ") on " +
          this->Name + ": " + ClError(e));
    }
    b.bytes = bytes;
    return Status::Success();
  }

  // Zero-byte transfers (a slab that owns nothing) are no-ops: OpenCL rejects them.
  Status Read(const Buffer& b, std::size_t offset, std::size_t bytes, void* host)
  {
    if (bytes == 0)
      return Status::Success();
    cl_int e = clEnqueueReadBuffer(this->Queue, b.mem, CL_TRUE, offset, bytes, host, 0, nullptr, nullptr);
    return e == CL_SUCCESS ? Status::Success()
                           : Status::Error(ErrorCode::BackendError, "clEnqueueReadBuffer: " + ClError(e));
  }

  Status Write(const Buffer& b, std::size_t offset, std::size_t bytes, const void* host)
  {
    if (bytes == 0)
      return Status::Success();
    cl_int e = clEnqueueWriteBuffer(this->Queue, b.mem, CL_TRUE, offset, bytes, host, 0, nullptr, nullptr);
    return e == CL_SUCCESS ? Status::Success()
                           : Status::Error(ErrorCode::BackendError, "clEnqueueWriteBuffer: " + ClError(e));
  }

  // `bytes` of `from` into `to` on the device (queued: the next blocking read or write waits).
  Status CopyBuffer(const Buffer& from, const Buffer& to, std::size_t bytes, const char* what)
  {
    if (bytes == 0)
      return Status::Success();
    cl_int e = clEnqueueCopyBuffer(this->Queue, from.mem, to.mem, 0, 0, bytes, 0, nullptr, nullptr);
    return e == CL_SUCCESS ? Status::Success()
                           : Status::Error(ErrorCode::BackendError, std::string(what) + ": clEnqueueCopyBuffer: " + ClError(e));
  }

  // Enqueue and wait for the queue to finish.
  Status Run1D(cl_kernel k, std::size_t count, const char* what)
  {
    Status st = this->Enqueue1D(k, count, what);
    if (!st || count == 0)
      return st;
    const cl_int e = clFinish(this->Queue);
    return e == CL_SUCCESS ? Status::Success()
                           : Status::Error(ErrorCode::BackendError, std::string(what) + ": " + ClError(e));
  }

  // Enqueue without waiting (the sweeps and the synthetic correction's chain of small kernels:
  // the queue is in order, and the next blocking read waits for all of them).
  Status Enqueue1D(cl_kernel k, std::size_t count, const char* what)
  {
    if (count == 0)
      return Status::Success();
    const std::size_t local = this->GroupSize;
    const std::size_t global = (count + local - 1) / local * local;
    cl_int e = clEnqueueNDRangeKernel(this->Queue, k, 1, nullptr, &global, &local, 0, nullptr, nullptr);
    return e == CL_SUCCESS ? Status::Success()
                           : Status::Error(ErrorCode::BackendError, std::string(what) + ": " + ClError(e));
  }

  cl_device_id Device = nullptr;
  cl_context Context = nullptr;
  cl_command_queue Queue = nullptr;
  cl_program Program = nullptr;
  cl_kernel Initial = nullptr, Propagate = nullptr, Iterate = nullptr, MediaView = nullptr,
            Render = nullptr;
  std::string Name;
  bool IsCpu = false;
  cl_ulong GlobalMemory = 0, MaxAllocation = 0;
  std::size_t GroupSize = 64;
  bool ResidualFp64 = false; // the residual's partial sums are doubles (else floats)
};

template <typename T>
cl_int Arg(cl_kernel k, cl_uint i, const T& v)
{
  return clSetKernelArg(k, i, sizeof(T), &v);
}

// The synthetic correction solved on the OpenCL device (rte/Acceleration.h, SyntheticDevice):
// the element loops of rte/SyntheticKernels.h on buffers next to the session's radiance.
class OpenCLSynthetic : public SyntheticDevice, private SyntheticBuffers<Buffer>
{
public:
  OpenCLSynthetic(OpenCLContext& cl, Buffer& radiance, std::size_t points)
    : CL(cl)
    , Radiance(radiance)
    , Points(points)
  {
  }
  ~OpenCLSynthetic() override
  {
    for (cl_kernel k : this->Kernels)
      if (k)
        clReleaseKernel(k);
  }

  Status Upload(const SyntheticOperator& op) override
  {
    const char* names[] = { "rteSynSnapshotKernel", "rteSynMeanChangeKernel", "rteSynStencilKernel",
      "rteSynRowKernel", "rteSynJacobiKernel", "rteSynRestrictKernel", "rteSynProlongKernel",
      "rteSynDenseKernel", "rteSynAxpyKernel", "rteSynXpayKernel", "rteSynDotKernel",
      "rteSynFinishKernel" };
    for (int i = 0; i < kKernels; ++i)
    {
      cl_int e = CL_SUCCESS;
      this->Kernels[i] = clCreateKernel(this->CL.Program, names[i], &e);
      if (e != CL_SUCCESS)
        return Status::Error(ErrorCode::BackendError, std::string("clCreateKernel ") + names[i] + ": " + ClError(e));
    }
    this->Op = &op;
    return this->Allocate(op, this->Points, kDotGroups,
      [this](Buffer& b, std::size_t bytes, const void* host, const char* what)
      { return this->CL.Alloc(b, bytes, host, what); });
  }

  Status Snapshot() override
  {
    cl_kernel k = this->Kernels[kSnapshot];
    const cl_long n = this->N(0), stride = n;
    cl_int e = Arg(k, 0, n) | Arg(k, 1, stride) | Arg(k, 2, this->Radiance.mem) | Arg(k, 3, this->Before.mem);
    return this->Go(e, k, this->N(0), "the acceleration's mean radiance");
  }

  Status MeanChange() override
  {
    cl_kernel k = this->Kernels[kMeanChange];
    const cl_long n = this->N(0), stride = n;
    cl_int e = Arg(k, 0, n) | Arg(k, 1, stride) | Arg(k, 2, this->Radiance.mem) |
      Arg(k, 3, this->Active.mem) | Arg(k, 4, this->Before.mem) | Arg(k, 5, this->Vec(0, SynVec::Change));
    return this->Go(e, k, this->N(0), "the acceleration's mean change");
  }

  Status Apply(int level, SynVec in, SynVec out) override
  {
    if (level == 0)
    {
      cl_kernel k = this->Kernels[kStencil];
      cl_int e = Arg(k, 0, this->Op->stencil) | Arg(k, 1, this->G.mem) | Arg(k, 2, this->Diag.mem) |
        Arg(k, 3, this->Vec(0, in)) | Arg(k, 4, this->Vec(0, out));
      return this->Go(e, k, this->N(0), "the acceleration's operator");
    }
    const Level& L = *this->Levels[level];
    cl_kernel k = this->Kernels[kRow];
    const cl_long n = this->N(level);
    cl_int e = Arg(k, 0, n) | Arg(k, 1, L.RowStart.mem) | Arg(k, 2, L.Col.mem) | Arg(k, 3, L.Cond.mem) |
      Arg(k, 4, L.Diag.mem) | Arg(k, 5, this->Vec(level, in)) | Arg(k, 6, this->Vec(level, out));
    return this->Go(e, k, this->N(level), "the acceleration's coarse operator");
  }

  Status Jacobi(int level, float omega) override
  {
    cl_kernel k = this->Kernels[kJacobi];
    const cl_long n = this->N(level);
    cl_mem diag = level == 0 ? this->Diag.mem : this->Levels[level]->Diag.mem;
    cl_int e = Arg(k, 0, n) | Arg(k, 1, omega) | Arg(k, 2, this->Vec(level, SynVec::X)) |
      Arg(k, 3, this->Vec(level, SynVec::B)) | Arg(k, 4, this->Vec(level, SynVec::R)) | Arg(k, 5, diag);
    return this->Go(e, k, this->N(level), "the acceleration's smoother");
  }

  Status Restrict(int level) override
  {
    const Level& C = *this->Levels[level + 1];
    cl_kernel k = this->Kernels[kRestrict];
    const cl_long n = this->N(level + 1);
    cl_int e = Arg(k, 0, n) | Arg(k, 1, C.MemberStart.mem) | Arg(k, 2, C.Members.mem) |
      Arg(k, 3, this->Vec(level, SynVec::B)) | Arg(k, 4, this->Vec(level, SynVec::R)) |
      Arg(k, 5, this->Vec(level + 1, SynVec::B));
    return this->Go(e, k, this->N(level + 1), "the acceleration's restriction");
  }

  Status Prolong(int level) override
  {
    const Level& C = *this->Levels[level + 1];
    cl_kernel k = this->Kernels[kProlong];
    const cl_long n = this->N(level);
    cl_int e = Arg(k, 0, n) | Arg(k, 1, C.ParentAggregate.mem) | Arg(k, 2, this->Vec(level, SynVec::X)) |
      Arg(k, 3, this->Vec(level + 1, SynVec::X));
    return this->Go(e, k, this->N(level), "the acceleration's prolongation");
  }

  Status SolveCoarsest(int level) override
  {
    cl_kernel k = this->Kernels[kDense];
    const cl_long n = this->N(level);
    cl_int e = Arg(k, 0, n) | Arg(k, 1, this->Inverse.mem) | Arg(k, 2, this->Vec(level, SynVec::B)) |
      Arg(k, 3, this->Vec(level, SynVec::X));
    return this->Go(e, k, this->N(level), "the acceleration's coarsest solve");
  }

  Status Zero(int level, SynVec v) override
  {
    const float zero = 0.0f;
    cl_int e = clEnqueueFillBuffer(this->CL.Queue, this->Vec(level, v), &zero, sizeof(zero), 0,
      this->N(level) * 4, 0, nullptr, nullptr);
    return e == CL_SUCCESS ? Status::Success()
      : Status::Error(ErrorCode::BackendError, "clEnqueueFillBuffer (the acceleration): " + ClError(e));
  }

  Status Copy(int level, SynVec to, SynVec from) override
  {
    cl_int e = clEnqueueCopyBuffer(this->CL.Queue, this->Vec(level, from), this->Vec(level, to), 0, 0,
      this->N(level) * 4, 0, nullptr, nullptr);
    return e == CL_SUCCESS ? Status::Success()
      : Status::Error(ErrorCode::BackendError, "clEnqueueCopyBuffer (the acceleration): " + ClError(e));
  }

  Status Axpy(int level, SynVec y, float a, SynVec x) override
  {
    cl_kernel k = this->Kernels[kAxpy];
    const cl_long n = this->N(level);
    cl_int e = Arg(k, 0, n) | Arg(k, 1, this->Vec(level, y)) | Arg(k, 2, a) | Arg(k, 3, this->Vec(level, x));
    return this->Go(e, k, this->N(level), "the acceleration's axpy");
  }

  Status Xpay(int level, SynVec y, SynVec x, float b) override
  {
    cl_kernel k = this->Kernels[kXpay];
    const cl_long n = this->N(level);
    cl_int e = Arg(k, 0, n) | Arg(k, 1, this->Vec(level, y)) | Arg(k, 2, this->Vec(level, x)) | Arg(k, 3, b);
    return this->Go(e, k, this->N(level), "the acceleration's xpay");
  }

  Status Dot(int level, SynVec a, SynVec b, double& out) override
  {
    cl_kernel k = this->Kernels[kDot];
    const cl_long n = this->N(level);
    cl_int e = Arg(k, 0, n) | Arg(k, 1, this->Vec(level, a)) | Arg(k, 2, this->Vec(level, b)) |
      Arg(k, 3, this->Partials.mem) | clSetKernelArg(k, 4, this->CL.GroupSize * sizeof(float), nullptr);
    Status st = this->Go(e, k, kDotGroups * this->CL.GroupSize, "the acceleration's dot product");
    std::vector<float> partials(kDotGroups);
    if (st)
      st = this->CL.Read(this->Partials, 0, partials.size() * 4, partials.data());
    out = 0.0;
    for (float v : partials)
      out += v;
    return st;
  }

  Status Finish(bool nonNegative) override
  {
    cl_kernel k = this->Kernels[kFinish];
    const cl_long n = this->N(0), stride = n;
    const cl_int cut = nonNegative ? 1 : 0;
    cl_int e = Arg(k, 0, n) | Arg(k, 1, stride) | Arg(k, 2, this->Active.mem) |
      Arg(k, 3, this->Vec(0, SynVec::Solution)) | Arg(k, 4, this->Vec(0, SynVec::Change)) |
      Arg(k, 5, this->Before.mem) | Arg(k, 6, this->Radiance.mem) | Arg(k, 7, cut);
    Status st = this->Go(e, k, this->N(0), "the acceleration's correction");
    if (st)
    {
      const cl_int f = clFinish(this->CL.Queue);
      if (f != CL_SUCCESS)
        st = Status::Error(ErrorCode::BackendError, "the acceleration's correction: " + ClError(f));
    }
    return st;
  }

private:
  enum { kSnapshot, kMeanChange, kStencil, kRow, kJacobi, kRestrict, kProlong, kDense, kAxpy, kXpay,
         kDot, kFinish, kKernels };
  static constexpr std::size_t kDotGroups = 256; // work groups of the dot products
  cl_mem Vec(int level, SynVec v)
  {
    const int i = static_cast<int>(v);
    return level == 0 ? this->Grid[i].mem : this->Levels[level]->V[i].mem;
  }
  Status Go(cl_int argError, cl_kernel k, std::size_t count, const char* what)
  {
    if (argError != CL_SUCCESS)
      return Status::Error(ErrorCode::BackendError, std::string("setting the arguments of ") + what + " failed");
    return this->CL.Enqueue1D(k, count, what);
  }

  OpenCLContext& CL;
  Buffer& Radiance;
  std::size_t Points;
  const SyntheticOperator* Op = nullptr;
  cl_kernel Kernels[kKernels] = {};
};

class OpenCLIteration : public IterationSession
{
public:
  OpenCLIteration(OpenCLContext& cl, const Problem& problem, int inScatterRule)
    : CL(cl)
    , Params(MakeParams(problem, inScatterRule, true, 0.0f))
    , Points(problem.StoredPoints())
    , Layer(problem.LayerPoints())
  {
  }
  ~OpenCLIteration() override
  {
    if (this->MeanKernel)
      clReleaseKernel(this->MeanKernel);
  }
  OpenCLIteration(const OpenCLIteration&) = delete;
  OpenCLIteration& operator=(const OpenCLIteration&) = delete;

  Status Setup(const Problem& problem, const RadianceField& source, const RadianceField& initial)
  {
    const std::size_t field = this->Points * RTE_NUM_DIRS * sizeof(float);
    Status st = this->CL.Alloc(this->Cur, field, initial.data.data(), "the media radiance");
    // the second buffer (its ghost layers are read after the first swap) copied on the device,
    // not uploaded a second time
    if (st)
      st = this->CL.Alloc(this->Next, field, nullptr, "the media radiance");
    if (st && field > 0)
      st = this->CL.CopyBuffer(this->Cur, this->Next, field, "the media radiance");
    if (st)
      st = this->CL.Alloc(this->Source, field, source.data.data(), "the source");
    if (st)
      st = this->CL.Alloc(this->Extinction, this->Points * sizeof(float), problem.extinction.data(), "the extinction");
    if (st)
      st = this->CL.Alloc(this->Albedo, this->Points * sizeof(float), problem.albedo.data(), "the albedo");
    if (st)
      st = this->CL.Alloc(this->Anisotropy, problem.anisotropy.size() * sizeof(float), problem.anisotropy.data(), "the anisotropy");
    if (st)
      st = this->CL.Alloc(this->Phase, problem.phaseTable.size() * sizeof(float), problem.phaseTable.data(), "the phase table");
    this->Owned = static_cast<std::size_t>(this->Params.lat.kEnd - this->Params.lat.kBegin) * this->Layer;
    this->Groups = (this->Owned + this->CL.GroupSize - 1) / this->CL.GroupSize;
    if (st)
      st = this->CL.Alloc(this->Partials, std::max<std::size_t>(1, this->Groups) * 2 * this->SumBytes(), nullptr, "the residual");
    return st;
  }

  std::size_t SumBytes() const { return this->CL.ResidualFp64 ? sizeof(double) : sizeof(float); }

  Status Iterate(int count, ResidualNorms* residual) override
  {
    for (int c = 0; c < count; ++c)
    {
      const int want = (residual && c == count - 1) ? 1 : 0;
      if (this->Owned > 0)
      {
        cl_kernel k = this->CL.Iterate;
        const cl_long n = static_cast<cl_long>(this->Owned);
        const cl_long offset = static_cast<cl_long>(this->Params.lat.kBegin) * static_cast<cl_long>(this->Layer);
        cl_int e = Arg(k, 0, n);
        e |= Arg(k, 1, offset);
        e |= Arg(k, 2, this->Params);
        e |= Arg(k, 3, this->Cur.mem);
        e |= Arg(k, 4, this->Next.mem);
        e |= Arg(k, 5, this->Source.mem);
        e |= Arg(k, 6, this->Extinction.mem);
        e |= Arg(k, 7, this->Albedo.mem);
        e |= Arg(k, 8, this->Anisotropy.mem);
        e |= Arg(k, 9, this->Phase.mem);
        e |= Arg(k, 10, want);
        e |= Arg(k, 11, this->Partials.mem);
        e |= clSetKernelArg(k, 12, 2 * this->CL.GroupSize * this->SumBytes(), nullptr);
        if (e != CL_SUCCESS)
          return Status::Error(ErrorCode::BackendError, "setting the iteration kernel's arguments failed");
        // queued without waiting: the blocking read of the residual (or of a layer, or the
        // download) waits for the sweeps before it
        Status st = this->CL.Enqueue1D(k, this->Owned, "the iteration kernel");
        if (!st)
          return st;
      }
      std::swap(this->Cur.mem, this->Next.mem);
      if (want)
      {
        residual->change = residual->magnitude = 0.0;
        if (this->Owned > 0)
        {
          // the groups' sums added in group order: the same bits every run on one device
          std::vector<double> partials(2 * this->Groups);
          Status st;
          if (this->CL.ResidualFp64)
          {
            st = this->CL.Read(this->Partials, 0, partials.size() * sizeof(double), partials.data());
          }
          else
          {
            std::vector<float> f(2 * this->Groups);
            st = this->CL.Read(this->Partials, 0, f.size() * sizeof(float), f.data());
            std::copy(f.begin(), f.end(), partials.begin());
          }
          if (!st)
            return st;
          for (std::size_t g = 0; g < this->Groups; ++g)
          {
            residual->change += partials[2 * g];
            residual->magnitude += partials[2 * g + 1];
          }
        }
      }
    }
    return Status::Success();
  }

  Status Download(RadianceField& radiance) override
  {
    radiance.Resize(this->Points);
    return this->CL.Read(this->Cur, 0, radiance.data.size() * sizeof(float), radiance.data.data());
  }

  // On the device (rteSynMean, the default's sum): one value per point comes back instead of
  // the 12-direction field (the per-decade stopping test reads it at every check)
  Status MeanRadiance(std::vector<float>& mean) override
  {
    mean.resize(this->Points);
    if (this->Points == 0)
      return Status::Success();
    if (!this->MeanKernel)
    {
      cl_int e = CL_SUCCESS;
      this->MeanKernel = clCreateKernel(this->CL.Program, "rteSynSnapshotKernel", &e);
      if (e != CL_SUCCESS)
      {
        this->MeanKernel = nullptr;
        return Status::Error(ErrorCode::BackendError, "clCreateKernel rteSynSnapshotKernel: " + ClError(e));
      }
    }
    if (!this->Mean.mem)
    {
      // (apart from the kernel: a failed allocation is tried again on the next call)
      const Status st = this->CL.Alloc(this->Mean, this->Points * sizeof(float), nullptr, "the mean radiance");
      if (!st)
        return st;
    }
    const cl_long n = static_cast<cl_long>(this->Points), stride = n;
    cl_kernel k = this->MeanKernel;
    const cl_int e = Arg(k, 0, n) | Arg(k, 1, stride) | Arg(k, 2, this->Cur.mem) | Arg(k, 3, this->Mean.mem);
    if (e != CL_SUCCESS)
      return Status::Error(ErrorCode::BackendError, "setting the mean-radiance kernel's arguments failed");
    const Status st = this->CL.Enqueue1D(k, this->Points, "the mean-radiance kernel");
    if (!st)
      return st;
    return this->CL.Read(this->Mean, 0, this->Points * sizeof(float), mean.data());
  }

  Status ReadLayer(int storageLayer, std::vector<float>& values) override
  {
    values.resize(RTE_NUM_DIRS * this->Layer);
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
    {
      Status st = this->CL.Read(this->Cur, (d * this->Points + storageLayer * this->Layer) * sizeof(float),
        this->Layer * sizeof(float), values.data() + d * this->Layer);
      if (!st)
        return st;
    }
    return Status::Success();
  }

  Status WriteLayer(int storageLayer, const std::vector<float>& values) override
  {
    if (values.size() != RTE_NUM_DIRS * this->Layer)
      return Status::Error(ErrorCode::InvalidState, "halo layer has the wrong size");
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
    {
      for (Buffer* b : { &this->Cur, &this->Next })
      {
        Status st = this->CL.Write(*b, (d * this->Points + storageLayer * this->Layer) * sizeof(float),
          this->Layer * sizeof(float), values.data() + d * this->Layer);
        if (!st)
          return st;
      }
    }
    return Status::Success();
  }

  SyntheticDevice* SyntheticSolver() override
  {
    if (!this->Synthetic)
      this->Synthetic.reset(new OpenCLSynthetic(this->CL, this->Cur, this->Points));
    return this->Synthetic.get();
  }

private:
  OpenCLContext& CL;
  RteParams Params;
  std::size_t Points, Layer, Owned = 0, Groups = 0;
  Buffer Cur, Next, Source, Extinction, Albedo, Anisotropy, Phase, Partials;
  Buffer Mean;                      // MeanRadiance's values (allocated on its first call)
  cl_kernel MeanKernel = nullptr;
  std::unique_ptr<OpenCLSynthetic> Synthetic;
};

class OpenCLBackend : public Backend
{
public:
  explicit OpenCLBackend(std::unique_ptr<OpenCLContext> cl)
    : CL(std::move(cl))
  {
  }

  BackendKind Kind() const override { return BackendKind::OpenCL; }
  std::string Description() const override { return "OpenCL, " + this->CL->Name; }
  bool OnHostCpu() const override { return this->CL->IsCpu; }
  std::size_t AvailableMemory() const override { return this->CL->GlobalMemory; }

  double MeasureCopyBandwidth() override
  {
    std::size_t bytes = static_cast<std::size_t>(1) << 30;
    if (this->CL->MaxAllocation && bytes > this->CL->MaxAllocation / 2)
      bytes = this->CL->MaxAllocation / 2;
    Buffer a, b;
    if (!this->CL->Alloc(a, bytes, nullptr, "copy") || !this->CL->Alloc(b, bytes, nullptr, "copy"))
      return 0.0;
    const float zero = 1.0f;
    clEnqueueFillBuffer(this->CL->Queue, a.mem, &zero, sizeof(zero), 0, bytes, 0, nullptr, nullptr);
    clFinish(this->CL->Queue);
    double best = 0.0;
    for (int rep = 0; rep < 6; ++rep)
    {
      const auto t0 = std::chrono::steady_clock::now();
      clEnqueueCopyBuffer(this->CL->Queue, a.mem, b.mem, 0, 0, bytes, 0, nullptr, nullptr);
      clFinish(this->CL->Queue);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (rep > 0)
        best = std::max(best, 2.0 * bytes / s);
    }
    return best;
  }

  Status InitialApproximation(const Problem& problem, const std::vector<float>& marchField,
                              const InitialApproximationOptions& options,
                              InitialApproximationResult& result,
                              const ProgressFunction& progress) override
  {
    const std::size_t n = problem.StoredPoints();
    const int numLights = static_cast<int>(problem.lights.size());
    RteParams prm = MakeParams(problem, RTE_INSCATTER_MIDPOINT, options.diffusionGuess,
      static_cast<float>(options.rayMarchStep));
    prm.directOnly = options.directTermOnly ? 1 : 0;
    Buffer ext, alb, ani, march, lights, phase, direct, depth, source, guess, depths;
    Status st = this->CL->Alloc(ext, n * 4, problem.extinction.data(), "the extinction");
    if (st) st = this->CL->Alloc(alb, n * 4, problem.albedo.data(), "the albedo");
    if (st) st = this->CL->Alloc(ani, problem.anisotropy.size() * 4, problem.anisotropy.data(), "the anisotropy");
    if (st) st = this->CL->Alloc(march, marchField.size() * 4, marchField.data(), "the ray-march field");
    if (st) st = this->CL->Alloc(lights, problem.lights.size() * sizeof(RteLight), problem.lights.data(), "the lights");
    if (st) st = this->CL->Alloc(phase, problem.phaseTable.size() * 4, problem.phaseTable.data(), "the phase table");
    if (st) st = this->CL->Alloc(direct, n * 4, nullptr, "the direct fluence");
    if (st) st = this->CL->Alloc(depth, n * numLights * 4, nullptr, "the optical depth");
    // (the direct term only: no source and guess on the device, nothing to read back of them)
    const std::size_t field = options.directTermOnly ? 0 : n * RTE_NUM_DIRS * 4;
    if (st && field) st = this->CL->Alloc(source, field, nullptr, "the source");
    if (st && field) st = this->CL->Alloc(guess, field, nullptr, "the media radiance");
    if (!st)
      return st;
    // Propagated: every light's (tau, tauE) over the whole grid first, shell by shell, in the
    // first 80 % of the progress; then the per-point bodies read them instead of marching
    const bool propagated = options.opticalDepth == OpticalDepthMethod::Propagated;
    const double bodyStart = propagated ? 0.8 : 0.0;
    if (propagated)
    {
      st = this->PropagatedDepths(problem, march, prm.marchStep, depths, progress);
      if (!st)
        return st;
    }
    // in chunks of layers, so that progress is reported and abort honoured between them
    const std::size_t layer = problem.LayerPoints();
    const int batch = std::max(1, problem.lattice.nz / 10);
    for (int k0 = 0; k0 < problem.lattice.nz; k0 += batch)
    {
      const int k1 = std::min(problem.lattice.nz, k0 + batch);
      const cl_long count = static_cast<cl_long>((k1 - k0) * layer);
      const cl_long offset = static_cast<cl_long>(k0 * layer);
      cl_kernel k = this->CL->Initial;
      cl_int e = Arg(k, 0, count);
      e |= Arg(k, 1, offset);
      e |= Arg(k, 2, prm);
      e |= Arg(k, 3, ext.mem);
      e |= Arg(k, 4, alb.mem);
      e |= Arg(k, 5, ani.mem);
      e |= Arg(k, 6, march.mem);
      // a null buffer (no propagated depths): the kernel marches
      e |= propagated ? Arg(k, 7, depths.mem) : clSetKernelArg(k, 7, sizeof(cl_mem), nullptr);
      e |= Arg(k, 8, lights.mem);
      e |= Arg(k, 9, phase.mem);
      e |= Arg(k, 10, direct.mem);
      e |= Arg(k, 11, depth.mem);
      e |= field ? Arg(k, 12, source.mem) : clSetKernelArg(k, 12, sizeof(cl_mem), nullptr);
      e |= field ? Arg(k, 13, guess.mem) : clSetKernelArg(k, 13, sizeof(cl_mem), nullptr);
      if (e != CL_SUCCESS)
        return Status::Error(ErrorCode::BackendError, "setting the initial-approximation kernel's arguments failed");
      st = this->CL->Run1D(k, static_cast<std::size_t>(count), "the initial-approximation kernel");
      if (!st)
        return st;
      if (progress && !progress(bodyStart + (1.0 - bodyStart) * static_cast<double>(k1) / problem.lattice.nz))
        return Status::Error(ErrorCode::Aborted, "InitialApproximation aborted");
    }
    result.directFluence.resize(n);
    result.opticalDepth.resize(n * numLights);
    result.source.Resize(field ? n : 0);
    result.mediaRadiance.Resize(field ? n : 0);
    st = this->CL->Read(direct, 0, n * 4, result.directFluence.data());
    if (st) st = this->CL->Read(depth, 0, n * numLights * 4, result.opticalDepth.data());
    if (st && field) st = this->CL->Read(source, 0, field, result.source.data.data());
    if (st && field) st = this->CL->Read(guess, 0, field, result.mediaRadiance.data.data());
    return st;
  }

  // (tau, tauE) of every light over the whole grid on the device (RunPropagation: one
  // rtePropagateKernel launch per shell, in order on the in-order queue); light l's at
  // depths[(l * whole points + q) * 2 + {0, 1}]
  Status PropagatedDepths(const Problem& problem, const Buffer& march, float maxStep,
                          Buffer& depths, const ProgressFunction& progress)
  {
    const RteLattice& lat = problem.lattice;
    const std::size_t points = static_cast<std::size_t>(lat.nx) * lat.ny * lat.nzGlobal;
    Status st = this->CL->Alloc(depths, 2 * points * problem.lights.size() * 4, nullptr,
                                "the propagated optical depths");
    if (!st)
      return st;
    Buffer order;
    auto upload = [&](int l, const PropagationOrder& po) {
      return l == 0 ? this->CL->Alloc(order, points * 4, po.order.data(), "the propagation order")
                    : this->CL->Write(order, 0, points * 4, po.order.data());
    };
    auto shell = [&](int l, const PropagationOrder& po, std::size_t first, std::size_t count) {
      const RteLight light = problem.lights[l];
      const cl_long lightBase = static_cast<cl_long>(2 * points * static_cast<std::size_t>(l));
      cl_kernel k = this->CL->Propagate;
      cl_int e = Arg(k, 0, static_cast<cl_long>(count));
      e |= Arg(k, 1, static_cast<cl_long>(first));
      e |= Arg(k, 2, order.mem);
      e |= Arg(k, 3, po.whole);
      e |= Arg(k, 4, light.x);
      e |= Arg(k, 5, light.y);
      e |= Arg(k, 6, light.z);
      e |= Arg(k, 7, po.back);
      e |= Arg(k, 8, maxStep);
      e |= Arg(k, 9, po.spread);
      e |= Arg(k, 10, march.mem);
      e |= Arg(k, 11, depths.mem);
      e |= Arg(k, 12, lightBase);
      if (e != CL_SUCCESS)
        return Status::Error(ErrorCode::BackendError, "setting the propagation kernel's arguments failed");
      return this->CL->Enqueue1D(k, count, "the propagation kernel");
    };
    auto wait = [&] {
      const cl_int e = clFinish(this->CL->Queue);
      return e == CL_SUCCESS ? Status::Success()
                             : Status::Error(ErrorCode::BackendError, "the propagation kernel: " + ClError(e));
    };
    return RunPropagation(problem, progress, upload, shell, wait);
  }

  Status CreateIteration(const Problem& problem, const RadianceField& source,
                         const RadianceField& initial, InScatterQuadrature quadrature,
                         std::unique_ptr<IterationSession>& session) override
  {
    const std::size_t n = problem.StoredPoints();
    if (source.points != n || initial.points != n)
      return Status::Error(ErrorCode::InvalidState, "source and media radiance do not match the lattice");
    std::unique_ptr<OpenCLIteration> it(
      new OpenCLIteration(*this->CL, problem, InScatterRule(quadrature)));
    Status st = it->Setup(problem, source, initial);
    if (!st)
      return st;
    session = std::move(it);
    return Status::Success();
  }

  Status Render(const Problem& problem, const RenderInputs& inputs, const RteCamera& camera,
                RenderImage& image, const ProgressFunction& progress) override
  {
    const std::size_t n = problem.StoredPoints();
    const int numLights = static_cast<int>(problem.lights.size());
    if (!inputs.opticalDepth || inputs.opticalDepth->size() != n * numLights)
      return Status::Error(ErrorCode::InvalidState, "the optical depth of the lights is missing");
    const RteParams prm = MakeParams(problem, RTE_INSCATTER_MIDPOINT, true, 0.0f);
    const std::size_t pixels = static_cast<std::size_t>(camera.width) * camera.height;
    Buffer ext, alb, ani, depth, lights, phase, view, rad, radiance, opacity;
    Status st = this->CL->Alloc(ext, n * 4, problem.extinction.data(), "the extinction");
    if (st) st = this->CL->Alloc(alb, n * 4, problem.albedo.data(), "the albedo");
    if (st) st = this->CL->Alloc(ani, problem.anisotropy.size() * 4, problem.anisotropy.data(), "the anisotropy");
    if (st) st = this->CL->Alloc(depth, n * numLights * 4, inputs.opticalDepth->data(), "the optical depth");
    if (st) st = this->CL->Alloc(lights, problem.lights.size() * sizeof(RteLight), problem.lights.data(), "the lights");
    if (st) st = this->CL->Alloc(phase, problem.phaseTable.size() * 4, problem.phaseTable.data(), "the phase table");
    if (st) st = this->CL->Alloc(view, n * 4, nullptr, "the media view");
    if (st) st = this->CL->Alloc(radiance, pixels * 4, nullptr, "the image");
    if (st) st = this->CL->Alloc(opacity, pixels * 4, nullptr, "the image");
    if (!st)
      return st;
    if (inputs.mediaRadiance)
    {
      st = this->CL->Alloc(rad, n * RTE_NUM_DIRS * 4, inputs.mediaRadiance->data.data(), "the media radiance");
      if (!st)
        return st;
      cl_kernel k = this->CL->MediaView;
      const cl_long count = static_cast<cl_long>(n);
      cl_int e = Arg(k, 0, count);
      e |= Arg(k, 1, prm);
      e |= Arg(k, 2, camera);
      e |= Arg(k, 3, rad.mem);
      e |= Arg(k, 4, ani.mem);
      e |= Arg(k, 5, phase.mem);
      e |= Arg(k, 6, view.mem);
      if (e != CL_SUCCESS)
        return Status::Error(ErrorCode::BackendError, "setting the media-view kernel's arguments failed");
      st = this->CL->Run1D(k, n, "the media-view kernel");
      if (!st)
        return st;
    }
    else
    {
      std::vector<float> zero(n, 0.0f);
      st = this->CL->Write(view, 0, n * 4, zero.data());
      if (!st)
        return st;
    }
    const RteRenderParams rp = rteMakeRenderParams(prm, inputs.step, inputs.zOwnedLo, inputs.zOwnedHi);
    cl_kernel k = this->CL->Render;
    cl_int e = Arg(k, 0, camera);
    e |= Arg(k, 1, rp);
    e |= Arg(k, 2, ext.mem);
    e |= Arg(k, 3, alb.mem);
    e |= Arg(k, 4, ani.mem);
    e |= Arg(k, 5, depth.mem);
    e |= Arg(k, 6, view.mem);
    e |= Arg(k, 7, lights.mem);
    e |= Arg(k, 8, radiance.mem);
    e |= Arg(k, 9, opacity.mem);
    if (e != CL_SUCCESS)
      return Status::Error(ErrorCode::BackendError, "setting the render kernel's arguments failed");
    if (pixels == 0)
      return Status::Error(ErrorCode::InvalidState, "the image has no pixels");
    const std::size_t local[2] = { 16, 8 };
    const std::size_t global[2] = { (camera.width + 15) / 16 * 16u, (camera.height + 7) / 8 * 8u };
    e = clEnqueueNDRangeKernel(this->CL->Queue, k, 2, nullptr, global, local, 0, nullptr, nullptr);
    if (e == CL_SUCCESS)
      e = clFinish(this->CL->Queue);
    if (e != CL_SUCCESS)
      return Status::Error(ErrorCode::BackendError, "the render kernel: " + ClError(e));
    if (progress && !progress(1.0))
      return Status::Error(ErrorCode::Aborted, "VolumeRender aborted");
    image.width = camera.width;
    image.height = camera.height;
    image.radiance.resize(pixels);
    image.opacity.resize(pixels);
    st = this->CL->Read(radiance, 0, pixels * 4, image.radiance.data());
    if (st)
      st = this->CL->Read(opacity, 0, pixels * 4, image.opacity.data());
    return st;
  }

private:
  std::unique_ptr<OpenCLContext> CL;
};

} // namespace

std::unique_ptr<Backend> CreateOpenCLBackend(std::string* why)
{
  std::unique_ptr<OpenCLContext> cl(new OpenCLContext);
  std::string reason;
  if (!cl->Init(&reason))
  {
    if (why)
      *why = reason;
    return nullptr;
  }
  return std::unique_ptr<Backend>(new OpenCLBackend(std::move(cl)));
}

} // namespace rte
