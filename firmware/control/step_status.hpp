// Result of one controller step. Errors are values: on any status but kOk the state is unchanged
// and the command must not be used.
#pragma once

#include <cstdint>

namespace wmr::control {

enum class StepStatus : std::uint8_t {
  kOk = 0,
  kBadDt,            // dt <= 0 or not finite
  kNonFiniteInput,   // NaN/Inf in the measurement or the reference
  kNonFiniteOutput,  // the computation overflowed (state left unchanged)
};

[[nodiscard]] constexpr const char* to_string(StepStatus s) {
  switch (s) {
    case StepStatus::kOk:
      return "ok";
    case StepStatus::kBadDt:
      return "bad_dt";
    case StepStatus::kNonFiniteInput:
      return "non_finite_input";
    case StepStatus::kNonFiniteOutput:
      return "non_finite_output";
  }
  return "unknown";
}

}  // namespace wmr::control
