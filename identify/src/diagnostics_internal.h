// What the parts of the mismatch diagnostics share. Internal to
// hsd_identify.
#ifndef HSD_IDENTIFY_SRC_DIAGNOSTICS_INTERNAL_H_
#define HSD_IDENTIFY_SRC_DIAGNOSTICS_INTERNAL_H_

#include <vector>

#include "hsd/identify/diagnostics.h"
#include "hsd/model/log.h"

namespace hsd::internal {

class ShootingProblem;

// The diagnosis of the shooting trajectory at theta (nullptr: the
// problem's start set) and the segment start states; a failed simulation
// or invalid options give ok = false with the reason, never a throw.
MismatchDiagnostics DiagnoseShooting(const ShootingProblem& problem,
                                     const double* theta, const double* states,
                                     const Log& log,
                                     const DiagnosticsOptions& options);

// 1 + 2 sum of the autocorrelations of e (mean removed, 0 where missing,
// n finite samples) over Sokal's window, at least 1 [samples].
double IntegratedAutocorrelationTime(const std::vector<double>& e, long n);

// The findings of a diagnosis whose statistics are computed, strongest
// first, one per cause.
std::vector<Finding> DiagnosticFindings(const MismatchDiagnostics& d,
                                        const DiagnosticsOptions& o);

// Per sample of a trace, for chamber 1 or 2: the change of the model's
// chamber pressure since its segment's start [Pa], the same change of the
// primitive of (p_atm / p_abs)^(1 + 1/n) (the shape of the softening by a
// little air) [Pa], and the pressure a missing supply sag of unit
// resistance would have added by then [Pa per Pa s/m^3]; valid where the
// model is finite.
struct RateRegressors {
  std::vector<double> pressure, air, sag;
  std::vector<char> valid;
};
RateRegressors ChamberRateRegressors(const ResidualTrace& trace,
                                     const Parameters& params, int chamber);

// The least-squares fit of e (where finite) on 1 and the three regressors,
// standard errors from the leftover's integrated autocorrelation time.
struct RateFit {
  bool ok = false;
  double air = 0, air_z = 0, air_amplitude = 0;
  double sag = 0, sag_z = 0, sag_amplitude = 0;
};
RateFit FitRates(const std::vector<double>& e, const std::vector<char>& finite,
                 const RateRegressors& r);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_DIAGNOSTICS_INTERNAL_H_
