// The samples of a log where the piston touches an end stop, which
// identification leaves out of the fit unless asked to fit them
// (IdentifyOptions::fit_end_stops). Internal to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_END_STOPS_H_
#define HSD_IDENTIFY_SRC_END_STOPS_H_

#include <string>
#include <utility>
#include <vector>

#include "hsd/model/log.h"

namespace hsd::internal {

struct EndStopSamples {
  std::vector<bool> contact;  // per sample of the log
  int count = 0;              // samples in contact
  double distance = 0;        // IdentifyOptions::end_stop_distance [m]
  bool fitted = false;        // IdentifyOptions::fit_end_stops
  // The contact intervals [first, last sample time] [s].
  std::vector<std::pair<double, double>> intervals;

  // What happens to them, for IdentifySummary::notes; "" when count is 0.
  std::string Note() const;
};

// The contact samples of log (EndStopContact, hsd/identify/log_check.h).
EndStopSamples FindEndStopSamples(const Log& log, double stroke,
                                  double distance, bool fitted);

// runs (first and last sample of each stretch without a gap) split around
// the contact samples, which no run keeps.
std::vector<std::pair<int, int>> WithoutContact(
    const std::vector<std::pair<int, int>>& runs,
    const std::vector<bool>& contact);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_END_STOPS_H_
