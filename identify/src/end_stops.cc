// The end-stop contact samples of a log (EndStopContact,
// hsd/identify/log_check.h) and the runs of samples without them
// (end_stops.h).
#include "end_stops.h"

#include <cmath>

#include "hsd/identify/log_check.h"
#include "hsd/model/internal/text.h"

namespace hsd {

std::vector<bool> EndStopContact(const Log& log, double stroke,
                                 double distance) {
  if (!log.has(Channel::kXp)) {
    return std::vector<bool>(
        log.has(Channel::kT) ? log.get(Channel::kT).size() : 0, false);
  }
  const std::vector<double>& x = log.get(Channel::kXp);
  std::vector<bool> contact(x.size(), false);
  for (std::size_t k = 0; k < x.size(); ++k) {
    contact[k] =
        std::isfinite(x[k]) && (x[k] < distance || x[k] > stroke - distance);
  }
  return contact;
}

namespace internal {
namespace {

constexpr auto Num = Sig6;  // hsd/model/internal/text.h

// At most this many contact intervals are listed in a note.
constexpr std::size_t kMaxListed = 3;

}  // namespace

EndStopSamples FindEndStopSamples(const Log& log, double stroke,
                                  double distance, bool fitted) {
  EndStopSamples s;
  s.distance = distance;
  s.fitted = fitted;
  s.contact = EndStopContact(log, stroke, distance);
  const std::vector<double>& t = log.get(Channel::kT);
  for (std::size_t k = 0; k < s.contact.size(); ++k) {
    if (!s.contact[k]) continue;
    ++s.count;
    if (k > 0 && s.contact[k - 1]) {
      s.intervals.back().second = t[k];
    } else {
      s.intervals.emplace_back(t[k], t[k]);
    }
  }
  return s;
}

std::string EndStopSamples::Note() const {
  if (count == 0) return "";
  std::string when;
  for (std::size_t i = 0; i < intervals.size() && i < kMaxListed; ++i) {
    when += (i == 0 ? "" : ", ") + Num(intervals[i].first) + " to " +
            Num(intervals[i].second) + " s";
  }
  if (intervals.size() > kMaxListed) {
    when += ", ... (" + std::to_string(intervals.size()) + " in all)";
  }
  const std::string what = std::to_string(count) +
                           (count == 1 ? " sample" : " samples") +
                           " in end-stop contact (x_p within " + Num(distance) +
                           " m of 0 or cylinder.stroke; " + when + ")";
  if (fitted) {
    return what +
           " are fitted (--fit-end-stops): a stop unlike the model's "
           "contact law (docs/model.md section 2.7) biases friction";
  }
  return what +
         " are left out of the fit, so the stop force does not go into "
         "friction (--fit-end-stops fits them)";
}

std::vector<std::pair<int, int>> WithoutContact(
    const std::vector<std::pair<int, int>>& runs,
    const std::vector<bool>& contact) {
  std::vector<std::pair<int, int>> out;
  for (const auto& [a, b] : runs) {
    int r0 = -1;
    for (int k = a; k <= b; ++k) {
      if (contact[static_cast<std::size_t>(k)]) {
        if (r0 >= 0) out.emplace_back(r0, k - 1);
        r0 = -1;
      } else if (r0 < 0) {
        r0 = k;
      }
    }
    if (r0 >= 0) out.emplace_back(r0, b);
  }
  return out;
}

}  // namespace internal
}  // namespace hsd
