// rte/Status.h -- error reporting of the solver core: a code per precondition and a message
// that names the offending array, property or value. No exceptions cross the core's API.
#pragma once

#include <string>

namespace rte
{

enum class ErrorCode
{
  Ok = 0,
  EmptyGrid,          // a dimension < 1
  InvalidSpacing,     // spacing <= 0 or not finite
  InvalidExtinction,  // sigma_t NaN, Inf or negative, or wrong size
  InvalidAlbedo,      // albedo outside [0, 1] or not finite
  InvalidAnisotropy,  // |g| >= 1 or not finite
  NoLights,           // the scene has no light
  InvalidLight,       // light position or power not finite, or power negative
  InvalidProperty,    // an option out of range (named in the message)
  InvalidState,       // input arrays inconsistent with each other
  OutOfMemory,        // an allocation would exceed what the device has
  BackendUnavailable, // the requested backend cannot run here
  BackendError,       // a backend call failed (message has the detail)
  Aborted,            // the user aborted through the progress callback
  NotConverged,       // a linear solve did not reach its tolerance (message has the residual)
  CommunicationError  // another rank failed, or an exchange did
};

struct Status
{
  ErrorCode code = ErrorCode::Ok;
  std::string message;

  static Status Success() { return Status{}; }
  static Status Error(ErrorCode c, std::string m) { return Status{ c, std::move(m) }; }
  bool Ok() const { return code == ErrorCode::Ok; }
  explicit operator bool() const { return Ok(); }
};

const char* ErrorCodeName(ErrorCode code);

} // namespace rte
