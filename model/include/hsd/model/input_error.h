// The base of every error in what a user gave: a file (parameters, log,
// gains, requirements), a signal spec, a command-line argument. The CLI maps
// it to exit code 2 ("bad input"); any other exception is a run that failed
// (exit code 1).
#ifndef HSD_MODEL_INPUT_ERROR_H_
#define HSD_MODEL_INPUT_ERROR_H_

#include <stdexcept>

namespace hsd {

// Derived from std::invalid_argument, which the libraries' option checks
// (IsValid) throw for a bad setting: both are bad input.
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace hsd

#endif  // HSD_MODEL_INPUT_ERROR_H_
