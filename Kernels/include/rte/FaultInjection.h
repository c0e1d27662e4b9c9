// rte/FaultInjection.h -- make one slab's iteration fail on purpose, to test the failure paths of
// a distributed run (issue 16): every rank must stop with the failing rank's message, and none
// may wait forever in a collective call.
//
// The switch is the environment variable RTE_FAULT_INJECTION = "<call>:<rank>:<n>":
//   <call>  Iterate, ReadLayer or WriteLayer (the IterationSession call that fails), or
//           Correction (the device-side synthetic correction: its mean change fails),
//   <rank>  the rank (slab) whose call fails, 0 on a single rank,
//   <n>     the n-th such call of that rank's FCCIteration fails (1 = the first).
// ReadLayer and WriteLayer are the halo exchange's calls: a single rank makes none. Unset or
// empty: no fault. Anything else is an error naming the variable (RunFCCIteration fails on
// every rank before it starts).
#pragma once

#include "rte/Backend.h"
#include "rte/Status.h"

#include <memory>
#include <string>

namespace rte
{

struct FaultInjection
{
  enum class Call
  {
    None,
    Iterate,
    ReadLayer,
    WriteLayer,
    Correction // the device-side synthetic correction (SyntheticDevice::MeanChange) of one rank
  };
  Call call = Call::None;
  int rank = 0;
  long long count = 0; // the n-th call fails
  std::string text;    // the setting, for the message
};

// Parse a setting (nullptr or "" is no fault). Fails naming RTE_FAULT_INJECTION and the value.
Status ParseFaultInjection(const char* text, FaultInjection& fault);

// The RTE_FAULT_INJECTION setting of this process.
Status FaultInjectionFromEnvironment(FaultInjection& fault);

// `session` wrapped so that the fault's call fails (BackendError, a message naming the
// setting) on `rank`; returned unchanged when the fault is for another rank or none.
std::unique_ptr<IterationSession> InjectFault(std::unique_ptr<IterationSession> session,
                                              const FaultInjection& fault, int rank);

} // namespace rte
