// Fault injection for the failure paths of a distributed FCCIteration (rte/FaultInjection.h).
#include "rte/FaultInjection.h"

#include "rte/Acceleration.h"

#include <cerrno>
#include <cstdlib>
#include <utility>

namespace rte
{
namespace
{
Status Refuse(const std::string& text, const std::string& why)
{
  return Status::Error(ErrorCode::InvalidProperty,
    "RTE_FAULT_INJECTION is '" + text + "': " + why +
      " (expected <call>:<rank>:<n>, call Iterate, ReadLayer, WriteLayer or Correction, rank >= 0, n >= 1)");
}

bool ParseInteger(const std::string& s, long long minimum, long long& value)
{
  if (s.empty())
    return false;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (errno != 0 || end == nullptr || *end != '\0' || v < minimum)
    return false;
  value = v;
  return true;
}

const char* CallName(FaultInjection::Call call)
{
  switch (call)
  {
    case FaultInjection::Call::Iterate: return "Iterate";
    case FaultInjection::Call::ReadLayer: return "ReadLayer";
    case FaultInjection::Call::WriteLayer: return "WriteLayer";
    case FaultInjection::Call::Correction: return "Correction";
    default: return "none";
  }
}

// Forwards every call to the real session; the fault's call fails at its n-th use.
class FaultySession : public IterationSession
{
public:
  FaultySession(std::unique_ptr<IterationSession> inner, FaultInjection fault, int rank)
    : Inner(std::move(inner))
    , Fault(std::move(fault))
    , Rank(rank)
  {
  }
  Status Iterate(int count, ResidualNorms* residual) override
  {
    if (this->Fails(FaultInjection::Call::Iterate))
      return this->Failure();
    return this->Inner->Iterate(count, residual);
  }
  Status Download(RadianceField& radiance) override { return this->Inner->Download(radiance); }
  Status ReadLayer(int storageLayer, std::vector<float>& values) override
  {
    if (this->Fails(FaultInjection::Call::ReadLayer))
      return this->Failure();
    return this->Inner->ReadLayer(storageLayer, values);
  }
  Status WriteLayer(int storageLayer, const std::vector<float>& values) override
  {
    if (this->Fails(FaultInjection::Call::WriteLayer))
      return this->Failure();
    return this->Inner->WriteLayer(storageLayer, values);
  }
  Status MeanRadiance(std::vector<float>& mean) override { return this->Inner->MeanRadiance(mean); }
  Status AccumulateDecadeSums(std::size_t begin, std::size_t end, bool measure, DecadeSums& sums) override
  {
    return this->Inner->AccumulateDecadeSums(begin, end, measure, sums);
  }
  SyntheticDevice* SyntheticSolver() override
  {
    SyntheticDevice* device = this->Inner->SyntheticSolver();
    if (!device || this->Fault.call != FaultInjection::Call::Correction)
      return device;
    if (!this->Device)
      this->Device.reset(new FaultyDevice(*device, *this));
    return this->Device.get();
  }
  Status AddIsotropic(const std::vector<float>& correction, bool nonNegative) override
  {
    return this->Inner->AddIsotropic(correction, nonNegative);
  }

private:
  // the device-side correction, whose mean change (its first step) fails at the n-th correction
  class FaultyDevice : public SyntheticDevice
  {
  public:
    FaultyDevice(SyntheticDevice& inner, FaultySession& owner)
      : Inner(inner)
      , Owner(owner)
    {
    }
    Status Upload(const SyntheticOperator& op) override { return this->Inner.Upload(op); }
    Status Snapshot() override { return this->Inner.Snapshot(); }
    Status MeanChange() override
    {
      if (this->Owner.Fails(FaultInjection::Call::Correction))
        return this->Owner.Failure();
      return this->Inner.MeanChange();
    }
    Status Apply(int level, SynVec in, SynVec out) override { return this->Inner.Apply(level, in, out); }
    Status Jacobi(int level, float omega) override { return this->Inner.Jacobi(level, omega); }
    Status Restrict(int level) override { return this->Inner.Restrict(level); }
    Status Prolong(int level) override { return this->Inner.Prolong(level); }
    Status SolveCoarsest(int level) override { return this->Inner.SolveCoarsest(level); }
    Status Zero(int level, SynVec v) override { return this->Inner.Zero(level, v); }
    Status Copy(int level, SynVec to, SynVec from) override { return this->Inner.Copy(level, to, from); }
    Status Axpy(int level, SynVec y, float a, SynVec x) override { return this->Inner.Axpy(level, y, a, x); }
    Status Xpay(int level, SynVec y, SynVec x, float b) override { return this->Inner.Xpay(level, y, x, b); }
    Status Dot(int level, SynVec a, SynVec b, double& out) override { return this->Inner.Dot(level, a, b, out); }
    Status Finish(bool nonNegative) override { return this->Inner.Finish(nonNegative); }

  private:
    SyntheticDevice& Inner;
    FaultySession& Owner;
  };

  bool Fails(FaultInjection::Call call)
  {
    return call == this->Fault.call && ++this->Calls == this->Fault.count;
  }
  Status Failure() const
  {
    return Status::Error(ErrorCode::BackendError,
      std::string("injected fault (RTE_FAULT_INJECTION=") + this->Fault.text + "): " +
        CallName(this->Fault.call) + " call " + std::to_string(this->Fault.count) + " failed on rank " +
        std::to_string(this->Rank));
  }

  std::unique_ptr<IterationSession> Inner;
  std::unique_ptr<FaultyDevice> Device;
  FaultInjection Fault;
  int Rank = 0;
  long long Calls = 0;
};
} // namespace

Status ParseFaultInjection(const char* text, FaultInjection& fault)
{
  fault = FaultInjection();
  if (text == nullptr || *text == '\0')
    return Status::Success();
  const std::string s(text);
  const std::size_t a = s.find(':');
  const std::size_t b = a == std::string::npos ? a : s.find(':', a + 1);
  if (b == std::string::npos || s.find(':', b + 1) != std::string::npos)
    return Refuse(s, "it needs three fields separated by ':'");
  const std::string call = s.substr(0, a);
  if (call == "Iterate")
    fault.call = FaultInjection::Call::Iterate;
  else if (call == "ReadLayer")
    fault.call = FaultInjection::Call::ReadLayer;
  else if (call == "WriteLayer")
    fault.call = FaultInjection::Call::WriteLayer;
  else if (call == "Correction")
    fault.call = FaultInjection::Call::Correction;
  else
    return Refuse(s, "'" + call + "' is not a call that can fail");
  long long rank = 0;
  if (!ParseInteger(s.substr(a + 1, b - a - 1), 0, rank) || rank > 1000000000)
    return Refuse(s, "the rank is not an integer >= 0");
  if (!ParseInteger(s.substr(b + 1), 1, fault.count))
    return Refuse(s, "n is not an integer >= 1");
  fault.rank = static_cast<int>(rank);
  fault.text = s;
  return Status::Success();
}

Status FaultInjectionFromEnvironment(FaultInjection& fault)
{
  return ParseFaultInjection(std::getenv("RTE_FAULT_INJECTION"), fault);
}

std::unique_ptr<IterationSession> InjectFault(std::unique_ptr<IterationSession> session,
                                              const FaultInjection& fault, int rank)
{
  if (!session || fault.call == FaultInjection::Call::None || fault.rank != rank)
    return session;
  return std::unique_ptr<IterationSession>(new FaultySession(std::move(session), fault, rank));
}

} // namespace rte
