// The verdict on a calibration: whether a model identified on a rig's log
// may be used (a controller tuned on it, its values read as physics). It
// weighs what the identification says of itself (the reduced chi-square
// against its statistical spread, convergence, parameters on a bound, what
// the log does not determine), the validation on held-out data against the
// nominal model, and the residual structure the mismatch diagnostics found.
// Three levels: usable, usable with reservations (each named), not to be
// used (each reason named with its figures). docs/model.md section 5.8.
#ifndef HSD_IDENTIFY_VERDICT_H_
#define HSD_IDENTIFY_VERDICT_H_

#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "hsd/identify/compare.h"
#include "hsd/identify/diagnostics.h"
#include "hsd/identify/identify.h"

namespace hsd {

// A significant pattern in the residuals of one channel, as the mismatch
// diagnostics report it: what it points to and what to add to the model.
struct StructureFinding {
  std::string channel;  // OutputChannel::name ("p1"), or "" for several
  std::string cause;    // e.g. "non-zero mean residual: a sensor offset"
  std::string advice;   // e.g. "free sensor.p1_offset"
};

// The findings of one mismatch diagnosis as verdict reservations; where
// says which residuals they were seen in ("training fit", "validation").
std::vector<StructureFinding> StructureFindingsOf(const MismatchDiagnostics& d,
                                                  std::string_view where);

enum class VerdictLevel {
  kUsable,                  // fits to its noise, validated, no structure
  kUsableWithReservations,  // usable, with the reservations named
  kNotToBeUsed,             // the reasons named; exit code 3 of calibrate
};

// "usable", "usable with reservations", "not to be used".
std::string ToString(VerdictLevel level);

struct VerdictOptions {
  // Half-width of the reduced chi-square's acceptance band about 1, in
  // standard deviations of its spread (ReducedChi2Spread) [-]: 3 lets a
  // model that fits to its noise through with probability 99.7 %.
  double chi2_sigmas = 3.0;
  // Relative standard deviation of a noise level that EstimateNoiseSigma
  // estimated, times the square root of its samples [-]. The MAD of
  // independent Gaussian samples gives 1.17; the overlapping third
  // differences it is taken of are correlated, which raises it to 1.54
  // (Monte Carlo over white noise; tested in verdict_test).
  double noise_estimate_relative_std = 1.54;
  // A reduced chi-square above this (and above its band) makes the
  // calibration not to be used [-]: the unmodelled part of the signal has
  // more than half the noise's variance, enough to bias the estimates by
  // several of their standard deviations.
  double max_reduced_chi2 = 1.5;
  // A channel's calibrated RMS error on the validation log may exceed the
  // nominal model's by this fraction and still count as at least as good
  // [-]. The two differ by parameter noise alone by about
  // (free parameters) / (2 samples), far below 1 %.
  double validation_rms_tolerance = 0.01;
  // The validation figures judged: the segments, started from the data,
  // are the meaningful x_p fit of a closed-loop log.
  CompareMode validation_mode = CompareMode::kSegments;

  // Returns false and names the first bad field in *error.
  bool IsValid(std::string* error) const;
};

// One channel of the validation log, nominal against calibrated.
struct ChannelValidation {
  std::string name;                   // OutputChannel::name
  double nominal_fit_percent = 0;     // [%]
  double calibrated_fit_percent = 0;  // [%]
  double nominal_rms = 0;             // [SI unit of the channel]
  double calibrated_rms = 0;          // [SI unit of the channel]
  bool worse = false;  // calibrated RMS above nominal beyond the tolerance
};

struct CalibrationVerdict {
  VerdictLevel level = VerdictLevel::kNotToBeUsed;
  // Why it is not to be used, each with its figures; empty otherwise.
  std::vector<std::string> reasons;
  // What limits its use (also listed when it is not to be used).
  std::vector<std::string> reservations;
  // The fit's reduced chi-square, the standard deviation it has for a
  // model that fits to the noise, and the band chi2_sigmas * spread [-].
  double reduced_chi2 = std::numeric_limits<double>::quiet_NaN();
  double chi2_spread = std::numeric_limits<double>::quiet_NaN();
  double chi2_band = std::numeric_limits<double>::quiet_NaN();
  // Per channel of the validation log; empty when a run failed.
  std::vector<ChannelValidation> validation;

  // "verdict: usable", "verdict: usable with reservations: A; B" or
  // "verdict: not to be used: A; B" (the reasons), without a newline.
  std::string Line() const;
};

// The calibrated design's worst hold in closed loop on one plant at one
// mass, as verify measured it (HoldMetrics, step_metrics.h), and the
// requirements on it.
struct ClosedLoopHold {
  std::string plant;  // "calibrated", "truth"
  // The rig itself (--truth) rather than a model of it.
  bool true_plant = false;
  double mass = 0;          // [kg]
  double peak_to_peak = 0;  // largest peak-to-peak x_p [m]
  double max_peak_to_peak = std::numeric_limits<double>::infinity();  // [m]
  int sign_changes = 0;  // most reversals of u [-]
  double max_sign_changes = std::numeric_limits<double>::infinity();  // [-]
  bool limit_cycle = false;  // regular full periods
  double cycle_frequency = std::numeric_limits<double>::quiet_NaN();  // [Hz]
};

// Adds to v what the calibrated design's holds say: a design that misses
// a hold requirement (it limit-cycles) on the true plant makes the
// calibration not to be used, since the model it was tuned on does not
// hold for the rig; on a model (the calibrated one) it is a reservation.
// One entry per plant, at the mass with the largest peak-to-peak over its
// limit; the level is judged again.
void JudgeClosedLoop(const std::vector<ClosedLoopHold>& holds,
                     CalibrationVerdict* v);

// The standard deviation of the reduced chi-square of a model that fits
// the log to its noise [-]: sqrt(2 / dof) from the sampling, and from each
// channel whose noise level was estimated, 2 w r / sqrt(n) (w the
// channel's share of the measurements, n its samples, r
// noise_estimate_relative_std), since chi-square scales with 1 / sigma^2.
// NaN when the fit has no degrees of freedom.
double ReducedChi2Spread(const IdentifySummary& fit,
                         double noise_estimate_relative_std);

// Judges a calibration. fit is the identification on the training log;
// validation the comparison on a held-out log of two sets, runs[0] the
// nominal model and runs[1] the calibrated one; structure the mismatch
// diagnostics' findings (each a reservation). Not to be used: the fit
// failed or stopped at its iteration limit, its reduced chi-square is
// above max_reduced_chi2 and its band, a parameter ended on a bound, the
// calibrated model's validation run failed or fits a channel worse than
// nominal. Reservations: a reduced chi-square outside its band otherwise,
// parameters the log does not determine, no covariance, multistart spread
// beyond an interval, a failed nominal validation run, each structure
// finding. Throws std::invalid_argument for invalid options or a
// validation without exactly two sets.
CalibrationVerdict JudgeCalibration(
    const IdentifySummary& fit, const CompareResult& validation,
    const std::vector<StructureFinding>& structure,
    const VerdictOptions& options = {});

}  // namespace hsd

#endif  // HSD_IDENTIFY_VERDICT_H_
