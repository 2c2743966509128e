// The plants a design must hold on when the model is uncertain
// (docs/model.md, the tuning section): draws from the identified estimates
// and their covariance, in the parameters' fitting scale (ln p for the
// log-scale keys, p otherwise), truncated to the confidence region and to
// the parameters' ranges, times named relative perturbations for what
// identification cannot see; and the statistics of a fraction of draws
// that meet the requirements.
#ifndef HSD_CONTROLLER_UNCERTAINTY_H_
#define HSD_CONTROLLER_UNCERTAINTY_H_

#include <string>
#include <string_view>
#include <vector>

#include "hsd/model/parameters.h"

namespace hsd {

// One identified parameter: a normal distribution of its fitting-scale
// value theta (ln p when log_scale, else p).
struct UncertainParameter {
  Param param = Param::kBulkModulus;
  bool log_scale = false;
  double estimate = 0;   // [unit of p]
  double theta_std = 0;  // standard deviation of theta [-] or [unit of p]
  double lower = 0;      // draws lie in [lower, upper] [unit of p]
  double upper = 0;
};

// A uniform relative change of one parameter: p (1 + f), f in [lower,
// upper] ("fluid.bulk_modulus=-20%:+10%": lower -0.2, upper 0.1).
struct Perturbation {
  Param param = Param::kBulkModulus;
  double lower = 0;  // [-], > -1
  double upper = 0;  // [-], >= lower
};

struct PlantUncertainty {
  std::vector<UncertainParameter> parameters;
  // Correlation of the thetas, parameters' order; empty: independent.
  // NaN entries count as 0.
  std::vector<std::vector<double>> correlation;
  std::vector<Perturbation> perturbations;
  // Parameters left out of the draws (not determined by the data), one
  // line each.
  std::vector<std::string> notes;

  bool empty() const { return parameters.empty() && perturbations.empty(); }
  bool IsValid(std::string* error) const;
};

// Most perturbations whose 2^k corners DrawOptions::corners adds.
inline constexpr int kMaxCornerKeys = 6;

struct DrawOptions {
  // Plants drawn [-].
  int draws = 32;
  // Probability of the region of the normal distribution that draws are
  // truncated to, the ellipsoid of the thetas' Mahalanobis distance [-],
  // in (0, 1]; 1: no truncation but the ranges.
  double confidence = 0.95;
  // Seed of the random numbers (a 64-bit Mersenne twister) [-].
  unsigned long long seed = 1;
  // Also the corners of the perturbations' box (at most kMaxCornerKeys
  // perturbations; the identified parameters at their estimates), first:
  // where a box's worst case usually is, which random draws only approach.
  bool corners = false;

  bool IsValid(std::string* error) const;
};

// The [identification.parameters."KEY"] tables of a calibrated parameter
// file (hsd identify): estimate, std and interval95 (the theta standard
// deviation of a log-scale key is half the width of ln interval95 over
// 1.96) and the fit bounds, as independent normals (the file holds no
// correlations). A parameter whose std is not finite goes into notes.
// Throws ParamFileError for a file that does not parse, std::invalid_argument
// when it has no such table.
PlantUncertainty ReadIdentifiedUncertainty(const std::string& path);
PlantUncertainty ParseIdentifiedUncertainty(std::string_view text,
                                            const std::string& source_name);

// "KEY=-20%:+10%" (or fractions, "KEY=-0.2:0.1"). Throws
// std::invalid_argument: "--perturb 'X': ..." naming what is wrong.
Perturbation ParsePerturbation(std::string_view text);

// The corners (DrawOptions::corners), then options.draws plants: model
// with the drawn parameters and perturbations,
// each valid (a draw outside the region, a range or Parameters::IsValid is
// drawn again). The same model, uncertainty and options give the same
// plants. Throws std::invalid_argument for invalid inputs, and when 1000
// tries in a row give no valid plant.
std::vector<Parameters> DrawPlants(const Parameters& model,
                                   const PlantUncertainty& uncertainty,
                                   const DrawOptions& options);

// The quantile of the chi-square distribution with k degrees of freedom
// at probability p in (0, 1) [-].
double ChiSquareQuantile(double p, int k);

// The one-sided Wilson score lower confidence bound on a probability from
// successes of n trials, at confidence in (0, 1) [-]; 0 for n = 0.
double WilsonLowerBound(int successes, int n, double confidence);

}  // namespace hsd

#endif  // HSD_CONTROLLER_UNCERTAINTY_H_
