// Profile likelihood of one fitted parameter: the parameter held at points
// of a range while every other free parameter (and every segment state) is
// re-fitted, and the likelihood-ratio 95 % interval where the profile cost
// crosses chi2_1(0.95) / 2. Unlike the Wald interval it follows a cost
// that is not quadratic and never leaves the parameter's range. Options
// in, Summary out; user-input errors throw std::invalid_argument.
#ifndef HSD_IDENTIFY_PROFILE_H_
#define HSD_IDENTIFY_PROFILE_H_

#include <limits>
#include <string>
#include <vector>

#include "hsd/identify/identify.h"
#include "hsd/model/log.h"
#include "hsd/model/parameters.h"

namespace hsd {

struct ProfileOptions {
  // The parameter profiled; it must be in the fit's free set.
  Param parameter = Param::kBulkModulus;
  // Points of the profile, evenly spaced over the range (in the fitting
  // scale: logarithmic for log-scale entries) [-].
  int points = 11;
  // Range [unit of the parameter]; NaN: the estimate +- wald_span Wald std
  // (the log-scale form for log-scale entries), cut to the fit bounds.
  double lower = std::numeric_limits<double>::quiet_NaN();
  double upper = std::numeric_limits<double>::quiet_NaN();
  double wald_span = 4;  // [Wald std]
  // Threads: profile points fitted at once [-].
  int num_threads = 1;
  // Continuity weight of the profile's fits [-]; 0: the fit's, whose
  // cost the Wald covariance describes.
  double continuity_weight = 0;

  // Returns false and names the first bad field in *error.
  bool IsValid(std::string* error) const;
};

// One point of the profile.
struct ProfilePoint {
  double value = 0;  // the profiled parameter [unit]
  bool ok = false;   // the re-fit succeeded
  double cost = 0;   // its final cost 0.5 sum r^2 [-]
  // (cost - best cost) / reduced chi-square of the fit [-]: 1.92 is the
  // 95 % threshold.
  double delta = 0;
  int iterations = 0;
  std::vector<double> others;  // the other free parameters' estimates [unit]
  std::string message;         // why it failed
};

struct ProfileSummary {
  Param parameter = Param::kBulkModulus;
  double estimate = 0;    // of the full fit [unit]
  double wald_lower = 0;  // the full fit's Wald 95 % interval [unit]
  double wald_upper = 0;
  double best_cost = 0;       // lowest cost of the fit and the points [-]
  double chi2_scale = 1;      // the reduced chi-square the deltas divide by [-]
  double threshold = 0;       // chi2_1(0.95) / 2 [-]
  std::vector<Param> others;  // the re-fitted parameters, in order
  std::vector<ProfilePoint> points;  // by value
  // The likelihood-ratio 95 % interval [unit]; a side where the profile
  // stays below the threshold up to the range's end is open, and its
  // bound is that end.
  double lower95 = 0, upper95 = 0;
  bool lower_open = false, upper_open = false;
  double wall_time = 0;  // [s]

  // One line: "KEY profile 95 % [lo, hi] (Wald [a, b])", "open" marked.
  std::string Brief() const;
  // True when the profile interval and the Wald one differ by more than
  // a tenth of the Wald width at either end, or the profile is open.
  bool DisagreesWithWald() const;
};

// Profiles po.parameter about the fit `fit` of log with options (its
// calibrated set is the start of every point, which a single start
// re-fits with the parameter fixed; one more fit of every free parameter
// at the profile's weight gives the best cost). Throws
// std::invalid_argument for invalid options or a parameter not in the
// free set, or a fit without a finite Wald std when no range is given.
ProfileSummary ProfileLikelihood(const IdentifySummary& fit, const Log& log,
                                 const IdentifyOptions& options,
                                 const ProfileOptions& po);

// The profile as CSV: value, ok, cost, delta, iterations, then one column
// per re-fitted parameter (its key).
std::string ProfileCsv(const ProfileSummary& p);

}  // namespace hsd

#endif  // HSD_IDENTIFY_PROFILE_H_
