// Host-side pieces shared by the backends (not installed): the kernel parameter block and the
// checks every backend makes before it allocates.
#pragma once

#include "rte/Backend.h"
#include "rte/Physics.h"
#include "rte/Problem.h"

#include <string>

namespace rte
{

// The scalars of Physics.h's per-point bodies for a problem.
RteParams MakeParams(const Problem& problem, bool midpoint, bool diffusionGuess,
                     float marchStep);

// Refuse a run that needs more memory than the device has, naming both numbers. The environment
// variable RTE_MAX_MEMORY (a positive number of bytes, e.g. 8e9) caps what is assumed available;
// a value that is not one is an error that names it.
Status CheckMemory(const Backend& backend, const char* stage, std::size_t needed);

// The same against the host's available memory (/proc/meminfo MemAvailable), for what the
// stages keep on the host whatever the backend (the synthetic acceleration's operator).
Status CheckHostMemory(const char* what, std::size_t needed);

// The host's available memory in bytes (MemAvailable; 1 TiB if it cannot be read).
std::size_t HostAvailableMemory();

// The same with one buffer against the device's largest single allocation (OpenCL).
Status CheckAllocation(const Backend& backend, const char* what, std::size_t bytes,
                       std::size_t maxAllocation);

// Human-readable byte counts ("2.50 GB").
std::string FormatBytes(std::size_t bytes);

} // namespace rte
