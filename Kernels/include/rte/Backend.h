// rte/Backend.h -- one interface for the CPU, OpenCL and CUDA backends.
//
// A backend runs the loops (threads, work-items, CUDA threads) around the functions of
// rte/Physics.h; it owns no physics of its own. The stages (rte/Stages.h) drive a backend.
#pragma once

#include "rte/CollidedKernels.h"
#include "rte/DecadeBins.h"
#include "rte/Problem.h"
#include "rte/Status.h"

#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace rte
{
class SyntheticDevice; // rte/Acceleration.h
struct DiffusionSystem; // rte/Diffusion.h

enum class BackendKind
{
  Auto = 0,
  CPU = 1,
  OpenCL = 2,
  CUDA = 3
};
const char* BackendKindName(BackendKind kind);

// Progress in [0, 1] of the current stage. Return false to abort.
using ProgressFunction = std::function<bool(double)>;

// How InitialApproximation guesses the media term.
enum class MediaGuess
{
  Analytic = 0,  // the paper's eqs. 8-9: infinite-medium diffusion with the local properties
  Diffusion = 1  // a numerical diffusion solve on the grid from the exact collided source
                 // (rte/Diffusion.h); needs the whole grid on one rank, else Analytic is used
};
const char* MediaGuessName(MediaGuess guess);

// How InitialApproximation gets the optical depth from each light to each point.
enum class OpticalDepthMethod
{
  Auto = 0,      // Propagated when rayMarchStep >= 1 (the Draft preset), else Exact
                 // (RunInitialApproximation)
  Exact = 1,     // a ray march from the light to every point: O(N^(4/3)) for N points
  Propagated = 2 // outward from the light, one short march per point from the points nearer the
                 // light (rtePropagatePointAt, shell by shell): O(N); every backend
};
const char* OpticalDepthMethodName(OpticalDepthMethod method);

// How the in-scattering along a step is evaluated (rteTransportUpdate in Physics.h).
enum class InScatterQuadrature
{
  Midpoint = 0, // from the radiance at the step's midpoint, (I + L)/2 (second order)
  Upstream = 1, // from the incoming radiance I, the paper's literal eq. 10 (first order)
  ThickStep = 2 // w I + (1 - w) L with w(tau) of the step (rteThickStepWeight): the midpoint
                // rule in thin steps, the right diffusion limit in thick ones (the default)
};
const char* InScatterQuadratureName(InScatterQuadrature q);

struct InitialApproximationOptions
{
  double rayMarchStep = 0.5; // ray-march step, in units of the smallest spacing
  OpticalDepthMethod opticalDepth = OpticalDepthMethod::Auto;
  // Set by RunInitialApproximation, not by callers: the backend computes the direct fluence and
  // optical depths only, where the source and the guess it would compute are replaced anyway
  // (the collided source always; the guess by the diffusion solve on a whole grid, or by zero),
  // and returns `source` and `mediaRadiance` empty (no device buffers, no download of them)
  bool directTermOnly = false;
  bool diffusionGuess = true; // false: start the media term from zero
  MediaGuess guess = MediaGuess::Diffusion;
  // Bootstrap the FCC iteration from the diffusion solve (rte/Diffusion.h): the source carries
  // the update's error on the diffusion solution, so that the iteration's discretisation error
  // falls on the correction only. Implies guess = Diffusion. Off by default: with the midpoint
  // update it is less accurate than the diffusion solve alone (docs/Accuracy.md).
  bool bootstrap = false;
  // The in-scatter rule of the iteration the bootstrap corrects (its IterationOptions::quadrature).
  InScatterQuadrature bootstrapQuadrature = InScatterQuadrature::ThickStep;
  // Near-light scattering (issue 13, docs/Accuracy.md "Ray effects"): the first collisions in the
  // cells around each light (those whose centres lie within nearLightCells + 1/2 grid steps of
  // the light along every axis: 0 the light's own cell, or the 8 around a cell corner) are
  // scattered by virtual isotropic point lights at the cells' centres, whose light is marched
  // exactly like the direct term's (no ray effects) and added to the media term's fluence
  // (`nearLightFluence`); only their collisions enter the lattice's source. Negative: off (the
  // core's default; RTEInitialApproximation and rte_solve default to 0). RunInitialApproximation
  // applies it on a whole grid; a slab of a distributed run gets it from the collective
  // ApplyNearLightScattering (rte/Stages.h), without which it is left off with a note.
  int nearLightCells = -1;
};
// The largest nearLightCells accepted: (2 x 4 + 2)^3 = 1000 virtual lights per light at most.
constexpr int kMaxNearLightCells = 4;

// Results per stored lattice point, in solver units.
struct InitialApproximationResult
{
  std::vector<float> directFluence; // sum over lights
  std::vector<float> opticalDepth;  // numLights values per point, interleaved
  RadianceField source;             // Q
  RadianceField mediaRadiance;      // the guess of L_m
  MediaGuess guessUsed = MediaGuess::Analytic;
  OpticalDepthMethod opticalDepthUsed = OpticalDepthMethod::Exact;
  std::string opticalDepthNote;     // why Propagated was not used, when it was asked for
  bool bootstrapped = false;        // the source carries the bootstrap correction
  std::string guessNote;            // why the diffusion solve was not used, when it was asked for
  int diffusionIterations = 0;      // conjugate-gradient iterations of the diffusion solve
  double diffusionSeconds = 0.0;
  std::string diffusionSolvedOn;    // "host", or the backend whose device ran its iterations
  std::string diffusionDeviceNote;  // why the backend's device did not (empty when it did)
  // Where RunInitialApproximation's time went (wall seconds): the backend's march of the direct
  // term (optical depths and direct fluence, downloads included), the collided source on the
  // host (the lights' first collisions, near-light scattering with its virtual lights' marches,
  // the 12 directions' shares), and the media guess (the diffusion solve, diffusionSeconds, with
  // its radiance and the bootstrap correction). 0 where a part did not run.
  double marchSeconds = 0.0;
  double collidedSeconds = 0.0;
  double guessSeconds = 0.0;
  // inside collidedSeconds: the face fluxes of every light and virtual light (on the backend's
  // device where it has them), the virtual lights' marches, and the 12 directions' shares
  double collidedFacesSeconds = 0.0;
  double collidedVirtualMarchSeconds = 0.0;
  double collidedSharesSeconds = 0.0;
  // why the backend's device did not compute the face fluxes where it was asked to (a failure:
  // out of memory, a device error; the host computed them); empty otherwise
  std::string collidedDeviceNote;
  std::vector<float> diffusionFluence; // phi of the diffusion solve per stored point
  std::vector<float> scatteredPower;   // albedo x the collided power per stored point (its source)
  // Near-light scattering (options.nearLightCells >= 0): the once-scattered fluence of the
  // collisions near the lights (cell averages, solver units; empty when off), part of the media
  // term (OutputMediaFluence adds it), how many virtual lights carried it, their share of the
  // scattered power, and why it was not applied when it was asked for
  std::vector<float> nearLightFluence;
  int nearLightVirtualLights = 0;
  double nearLightScatteredFraction = 0.0;
  std::string nearLightNote;
};


// L1 norms over the owned points of the last sweep's change and of the new field.
struct ResidualNorms
{
  double change = 0.0;
  double magnitude = 0.0;
};

// Sums per power-of-ten bin of the per-point mean radiance (bin floor(log10 value), values
// 1e-45 .. 1e38; rteDecadeBin, rte/DecadeBins.h): the change between two snapshots and the size,
// over owned points, for the per-decade stopping test (rte/Stages.h, StoppingTest::Decades).
// Summed over ranks as plain numbers, so the decades need no maximum reduction.
struct DecadeSums
{
  static constexpr int kBins = RTE_DECADE_BINS;
  static constexpr int kLowestExponent = RTE_DECADE_LOWEST_EXPONENT;
  double change[kBins] = {};
  double magnitude[kBins] = {};
};

// State of an FCC iteration living on a backend (two radiance buffers, the source, the medium).
class IterationSession
{
public:
  virtual ~IterationSession() = default;
  // `count` Jacobi sweeps; the residual of the last one if `residual` is not null.
  virtual Status Iterate(int count, ResidualNorms* residual) = 0;
  // The current media radiance of every stored point.
  virtual Status Download(RadianceField& radiance) = 0;
  // One storage layer (12 x nx*ny floats, direction-major) for halo exchange.
  virtual Status ReadLayer(int storageLayer, std::vector<float>& values) = 0;
  virtual Status WriteLayer(int storageLayer, const std::vector<float>& values) = 0;
  // The mean over the 12 directions of the current radiance per stored point (the scalar
  // moment the synthetic acceleration works on, rte/Acceleration.h). The default reads every
  // layer through ReadLayer; a backend may do it in place.
  virtual Status MeanRadiance(std::vector<float>& mean);
  // The per-decade stopping test's sums over the stored points [begin, end) (the owned layers):
  // |mean now - mean at the previous call| and |mean now| per decade bin of the mean radiance
  // (when `measure`; else only the snapshot is taken), then the mean now becomes the snapshot.
  // The default reads MeanRadiance back and sums on the host's threads (AccumulateDecades) and
  // fills every bin; a backend may sum on its device and fill only the bins of the
  // RTE_STOPPING_DECADES (kStoppingDecades) decades from its highest non-empty one down: all the test reads, also
  // after the sums of several ranks are added (each rank's highest bin is at most the global one).
  virtual Status AccumulateDecadeSums(std::size_t begin, std::size_t end, bool measure,
                                      DecadeSums& sums);
  // Add correction[p] to every direction of the current radiance at each stored point (ghost
  // layers included), as rte::CorrectedRadiance says (Acceleration.h; nonNegative: cut at 0).
  // The default goes through
  // ReadLayer / WriteLayer.
  virtual Status AddIsotropic(const std::vector<float>& correction, bool nonNegative);
  // A device-side solve of the synthetic correction next to the radiance (rte/Acceleration.h),
  // or null: the correction then goes through MeanRadiance / AddIsotropic and the host.
  virtual SyntheticDevice* SyntheticSolver() { return nullptr; }

private:
  std::vector<float> DecadeSnapshot, DecadeNow; // the default AccumulateDecadeSums's means
};

struct RenderInputs
{
  const std::vector<float>* opticalDepth = nullptr;  // numLights interleaved per stored point
  const RadianceField* mediaRadiance = nullptr;       // may be null: single scattering only
  float step = 0.5f;                                  // sampling step, solver units
  // Samples whose midpoint has solver z in [zOwnedLo, zOwnedHi) belong to this slab.
  float zOwnedLo = -3.0e38f, zOwnedHi = 3.0e38f;
};

struct RenderImage
{
  int width = 0, height = 0;
  std::vector<float> radiance; // premultiplied, solver units
  std::vector<float> opacity;  // 1 - transmittance
};

class Backend
{
public:
  virtual ~Backend() = default;
  virtual BackendKind Kind() const = 0;
  // Human-readable device description, e.g. "CPU, 2 threads".
  virtual std::string Description() const = 0;
  // Whether the device is the host's CPU (the CPU backend, or an OpenCL CPU device such as
  // PoCL's): Auto does not take OpenCL on a CPU, which is slower than the CPU backend.
  virtual bool OnHostCpu() const { return this->Kind() == BackendKind::CPU; }
  // Bytes the backend can allocate for fields (device memory, or host memory for the CPU).
  virtual std::size_t AvailableMemory() const = 0;
  // The practical peak: bytes read plus bytes written per second by a large copy on the
  // backend's memory (host memcpy, clEnqueueCopyBuffer, cudaMemcpy device to device).
  virtual double MeasureCopyBandwidth() { return 0.0; }

  virtual Status InitialApproximation(const Problem& problem, const std::vector<float>& marchField,
                                      const InitialApproximationOptions& options,
                                      InitialApproximationResult& result,
                                      const ProgressFunction& progress) = 0;

  virtual Status CreateIteration(const Problem& problem, const RadianceField& source,
                                 const RadianceField& initial, InScatterQuadrature quadrature,
                                 std::unique_ptr<IterationSession>& session) = 0;

  virtual Status Render(const Problem& problem, const RenderInputs& inputs,
                        const RteCamera& camera, RenderImage& image,
                        const ProgressFunction& progress) = 0;

  // The diffusion solve's linear system on the device (rte/Diffusion.h, DiffusionSystem): the
  // solution in `x` (one value per cell of the grid level), the iterations and the relative
  // residual reached. ErrorCode::NotConverged when the tolerance is not reached within
  // maxIterations. The default, for backends without one, returns ErrorCode::BackendUnavailable
  // and the host solves it.
  virtual Status SolveDiffusionSystem(const DiffusionSystem& system, std::vector<double>& x,
                                      int& iterations, double& relativeResidual);

  // The direct light's flux through every face of the stored lattice (rte/Collided.h), on the
  // device: flux[a] for the planes normal to axis a, [plane][v][u] as CollidedPower lays them out
  // (rteCollidedFaceFlux, rte/CollidedKernels.h), from `ratio` (tau / l per stored point): the
  // three axes' 8 bytes per face each come back together. The default returns
  // ErrorCode::BackendUnavailable and the host computes them (one axis at a time).
  virtual Status CollidedFaceFluxes(const RteCollidedGeometry& geometry, const std::vector<double>& ratio,
                                    std::vector<double> flux[3]);
};

// The backends compiled into this build, in Auto's order of preference.
std::vector<BackendKind> CompiledBackends();

// Create a backend. Auto takes CUDA when a GPU is usable, else OpenCL on a device that is not
// the host CPU (PoCL is slower than the CPU backend), else CPU. A requested
// backend that cannot run falls back the same way; `note` says what was taken and why.
std::unique_ptr<Backend> CreateBackend(BackendKind requested, std::string* note,
                                       int cpuThreads = 0);

// The CPU backend (always available). threads <= 0: hardware concurrency or RTE_NUM_THREADS.
std::unique_ptr<Backend> CreateCpuBackend(int threads);

// The number of CUDA devices (0 without CUDA), and the CUDA backend on device `device` of
// them (null with `why` when there is no such device): one slab per GPU.
int CudaDeviceCount();
std::unique_ptr<Backend> CreateCudaBackendOn(int device, std::string* why);

// The host's available memory in bytes (/proc/meminfo MemAvailable, capped by RTE_MAX_MEMORY
// when that is a valid number of bytes; 1 TiB when it cannot be read). For callers that size
// host arrays from user input (the VTK scene source) and must refuse before allocating.
std::size_t HostMemoryForInputs();

} // namespace rte
