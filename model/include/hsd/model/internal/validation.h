// Internal to the hsd libraries, not public API. How an Options::IsValid
// reports the first bad field: the message into *error, false returned.
#ifndef HSD_MODEL_INTERNAL_VALIDATION_H_
#define HSD_MODEL_INTERNAL_VALIDATION_H_

#include <string>

namespace hsd::internal {

// fail(message) stores message in *error (when error is not null) and
// returns false, for `return fail("...")` in an IsValid.
inline auto FailInto(std::string* error) {
  return [error](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
}

}  // namespace hsd::internal

#endif  // HSD_MODEL_INTERNAL_VALIDATION_H_
