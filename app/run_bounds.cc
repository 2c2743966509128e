#include "run_bounds.h"

#include <cmath>
#include <string>

#include "hsd/controller/closed_loop.h"
#include "hsd/model/input_error.h"
#include "hsd/model/internal/text.h"

namespace hsd::app {
namespace {

void Check(std::string_view rate_option, double rate, double duration,
           double budget, const char* what, const char* whose) {
  using internal::Sig6;
  const std::string option(rate_option);
  if (rate > kMaxRate) {
    throw InputError(option + " = " + Sig6(rate) +
                     " Hz is above the highest rate " + Sig6(kMaxRate) + " Hz");
  }
  const double count = std::floor(duration * rate) + 1;
  if (count > budget) {
    throw InputError("--duration " + Sig6(duration) + " s at " + option + " " +
                     Sig6(rate) + " Hz gives " + Sig6(count) + " " + what +
                     ", above the budget of " + Sig6(budget) + " (" + whose +
                     "); shorten --duration or lower " + option);
  }
}

}  // namespace

void CheckSampling(std::string_view rate_option, double rate, double duration) {
  Check(rate_option, rate, duration, kMaxLogRows, "samples",
        "the log reader's max_rows");
}

void CheckControllerSteps(std::string_view rate_option, double rate,
                          double duration) {
  Check(rate_option, rate, duration, kMaxControllerSteps, "controller steps",
        "about 100 bytes each are kept");
}

}  // namespace hsd::app
