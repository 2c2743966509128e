// Uncertainty, identifiability and residual statistics at an estimate.
// Internal to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_ANALYSIS_H_
#define HSD_IDENTIFY_SRC_ANALYSIS_H_

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "hsd/identify/identify.h"
#include "shooting_problem.h"

namespace hsd::internal {

// A parameter spans a direction of the information when its component is
// at least this fraction of the largest one's.
inline constexpr double kDirectionMember = 0.3;

// Takes the fit of the weighted problem (*theta, *states) to the optimum
// with exact continuity unless joints are open there (RefineConstrained,
// constrained.h), and fills summary->estimates (std, intervals,
// identifiable), correlation, covariance_ok, constrained,
// constrained_steps, open_joints, jacobian_rank, reduced_chi2, channels
// and the identifiability warnings for that estimate.
void Analyze(const ShootingProblem& problem, std::vector<double>* theta,
             std::vector<double>* states, const IdentifyOptions& options,
             IdentifySummary* summary);

// A direction of small information: its eigenvalue of the
// correlation-scaled information D^-1/2 I D^-1/2 (D its diagonal), the
// indices of the parameters whose components are at least 0.3 of the
// largest, and those components (the largest positive).
struct CollinearDirection {
  double eigenvalue = 0;
  std::vector<int> members;
  std::vector<double> weights;
};

// The directions of info (the information about theta, square, positive
// diagonal) whose correlation-scaled eigenvalue is below 1 -
// max_correlation: for two parameters that is |r| above max_correlation,
// and for more a combination that no pair shows.
std::vector<CollinearDirection> CollinearDirections(const Eigen::MatrixXd& info,
                                                    double max_correlation);

// Warns of each direction of info (the information about the free
// parameters index, in that order) that CollinearDirections finds among
// three or more parameters, and marks them not identifiable in
// summary->estimates (indexed as free).
void WarnCollinear(const Eigen::MatrixXd& info, const std::vector<int>& index,
                   const std::vector<FreeParameter>& free,
                   double max_correlation, IdentifySummary* summary);

// Warns of each parameter whose estimates over the starts near the best
// cost (spread_min, spread_max) leave its 95 % interval.
void WarnSpreadOutsideIntervals(IdentifySummary* summary);

// What excitation helps determine p, for the warnings.
std::string ExcitationHint(Param p);

// The segments of one log of the problem and how its warnings name it.
struct LogSpan {
  // "log 2 (m140.csv): " with several logs (the names those of
  // summary->logs, when given), empty for one.
  std::string prefix;
  int first_segment = 0, end_segment = 0;  // [first, end)
};
std::vector<LogSpan> LogSpans(const ShootingProblem& problem,
                              const IdentifySummary& summary);

// Counts the segments whose states at the estimate (th, z) are physically
// impossible into summary and warns, per log, with the first finding.
void CheckStates(const ShootingProblem& problem, const std::vector<double>& th,
                 const std::vector<double>& z, IdentifySummary* summary);

// Sets summary->chi2_spreads and warns when the reduced chi-square is above
// the verdict's band of its sampling spread.
void CheckChiSquare(IdentifySummary* summary);

// v with `digits` digits after the point.
std::string FixedDigits(double v, int digits);

// The keys of ps, comma separated.
std::string JoinKeys(const std::vector<Param>& ps);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_ANALYSIS_H_
