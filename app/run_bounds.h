// The bounds that keep every command's run finite: sample rates, the rows
// a written log may have and the controller steps of an emulated run
// (docs/model.md section 7). A setting beyond one is bad input, refused
// before any work with the option, its value and the bound.
#ifndef HSD_APP_RUN_BOUNDS_H_
#define HSD_APP_RUN_BOUNDS_H_

#include <string_view>

namespace hsd::app {

// Highest sample or controller rate [Hz]: the smallest controller sample
// time a gains file takes is 1e-6 s.
inline constexpr double kMaxRate = 1e6;
// Most rows of a log a command writes [-]: the log reader's max_rows, so
// that every written log can be read back.
inline constexpr double kMaxLogRows = 5e6;

// Throws InputError when rate (of the option named rate_option) is above
// kMaxRate or when duration [s] at that rate gives more than kMaxLogRows
// samples (logged rows).
void CheckSampling(std::string_view rate_option, double rate, double duration);
// The same for a controller rate, with kMaxControllerSteps controller
// steps (hsd/controller/closed_loop.h).
void CheckControllerSteps(std::string_view rate_option, double rate,
                          double duration);

}  // namespace hsd::app

#endif  // HSD_APP_RUN_BOUNDS_H_
