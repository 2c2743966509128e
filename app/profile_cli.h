// What hsd profile and the Python module's profile share: the profile's
// options from the command's arguments, and the fit followed by the
// profile, so that both run the same steps with the same messages.
#ifndef HSD_APP_PROFILE_CLI_H_
#define HSD_APP_PROFILE_CLI_H_

#include <functional>
#include <string>

#include "hsd/identify/identify.h"
#include "hsd/identify/profile.h"
#include "hsd/model/log.h"
#include "hsd/model/parameters.h"

namespace hsd::app {

// ProfileOptions for --parameter (one key), --points, the fit's threads and
// the range [lower, upper] (NaN: the default span); throws
// std::invalid_argument naming the bad argument.
ProfileOptions MakeProfileOptions(const std::string& parameter, int points,
                                  int threads, double lower, double upper);

struct FitProfile {
  IdentifySummary fit;
  ProfileSummary profile;
};

// The fit of log from start with o, then po's profile about it, with
// fitted (when set) called between the two; throws std::runtime_error when
// the fit fails.
FitProfile FitAndProfile(
    const Parameters& start, const Log& log, const IdentifyOptions& o,
    const ProfileOptions& po,
    const std::function<void(const IdentifySummary&)>& fitted = {});

}  // namespace hsd::app

#endif  // HSD_APP_PROFILE_CLI_H_
