// Helpers shared by the study harnesses (rte_study_timing, rte_scene_study).
#pragma once

#include "rte/Backend.h"

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace rtebench
{
// FNV-1a over raw bytes: two builds that compute the same bits print the same hash (the
// harnesses' check that a faster version of a step is the same computation).
struct Fnv1a
{
  unsigned long long value = 1469598103934665603ull;
  void Mix(const void* data, std::size_t bytes)
  {
    const unsigned char* c = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < bytes; ++i)
      this->value = (this->value ^ c[i]) * 1099511628211ull;
  }
  template <typename T>
  void Mix(const std::vector<T>& v)
  {
    this->Mix(v.data(), v.size() * sizeof(T));
  }
};

// The backend named on the command line (CPU, OpenCL or CUDA), exactly that one: a harness
// must not time a fallback. Null, with the message printed and *exitCode set (2: not a backend
// name; 77: not available here), otherwise.
inline std::unique_ptr<rte::Backend> RequireBackend(const std::string& name, int* exitCode)
{
  rte::BackendKind kind;
  if (name == "CPU")
    kind = rte::BackendKind::CPU;
  else if (name == "OpenCL")
    kind = rte::BackendKind::OpenCL;
  else if (name == "CUDA")
    kind = rte::BackendKind::CUDA;
  else
  {
    std::fprintf(stderr, "--backend %s: must be CPU, OpenCL or CUDA\n", name.c_str());
    *exitCode = 2;
    return nullptr;
  }
  std::string note;
  std::unique_ptr<rte::Backend> backend = rte::CreateBackend(kind, &note);
  if (!backend || backend->Kind() != kind)
  {
    std::fprintf(stderr, "backend %s not available: %s\n", name.c_str(), note.c_str());
    *exitCode = 77;
    return nullptr;
  }
  return backend;
}

// --quadrature NAME of the command-line tools: thick, midpoint or upstream. False (and a message
// on stderr naming the value) for anything else.
inline bool ParseQuadrature(const std::string& name, rte::InScatterQuadrature& quadrature)
{
  if (name == "thick")
    quadrature = rte::InScatterQuadrature::ThickStep;
  else if (name == "midpoint")
    quadrature = rte::InScatterQuadrature::Midpoint;
  else if (name == "upstream")
    quadrature = rte::InScatterQuadrature::Upstream;
  else
  {
    std::fprintf(stderr, "--quadrature is '%s': it must be thick, midpoint or upstream\n", name.c_str());
    return false;
  }
  return true;
}
} // namespace rtebench
