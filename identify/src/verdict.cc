// The verdict on a calibration (see verdict.h): the rules that make it
// usable, usable with reservations or not to be used, and their messages.
#include "hsd/identify/verdict.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <utility>

#include "hsd/model/internal/text.h"
#include "hsd/model/parameters.h"

namespace hsd {
namespace {

constexpr auto Num = internal::Sig6;  // hsd/model/internal/text.h

std::string Printf(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

// A chi-square as read: three digits, no exponent below 1e7 (4000, not
// 4e+03).
std::string Chi2Text(double v) {
  if (std::isfinite(v) && std::abs(v) >= 1000 && std::abs(v) < 1e7) {
    return Printf("%.0f", v);
  }
  return Printf("%.3g", v);
}

// Two fit percentages with as few digits (3 to 6) as tell them apart.
std::pair<std::string, std::string> TwoFits(double a, double b) {
  std::string sa, sb;
  for (int digits = 3; digits <= 6; ++digits) {
    char fa[16], fb[16];
    std::snprintf(fa, sizeof fa, "%.*g", digits, a);
    std::snprintf(fb, sizeof fb, "%.*g", digits, b);
    sa = fa;
    sb = fb;
    if (sa != sb) break;
  }
  return {sa, sb};
}

std::string Key(Param p) { return std::string(Spec(p).key); }

std::string WithUnit(double v, Param p) {
  const std::string unit(Spec(p).unit);
  return Num(v) + (unit == "-" ? "" : " " + unit);
}

std::string Join(const std::vector<std::string>& parts) {
  std::string out;
  for (const std::string& s : parts) out += (out.empty() ? "" : "; ") + s;
  return out;
}

// Why a parameter counts as not determined: its relative std and its
// strongest correlation.
std::string Undetermined(const IdentifySummary& fit, std::size_t i) {
  const ParameterEstimate& e = fit.estimates[i];
  const double relative =
      e.estimate != 0 ? e.std / std::abs(e.estimate) : e.std;
  std::string why = std::isfinite(relative)
                        ? "relative std " + Printf("%.0f %%", 100 * relative)
                        : std::string("no finite std");
  double strongest = 0;
  std::size_t partner = i;
  if (i < fit.correlation.size()) {
    for (std::size_t j = 0; j < fit.correlation[i].size(); ++j) {
      const double r = fit.correlation[i][j];
      if (j != i && std::isfinite(r) && std::abs(r) > std::abs(strongest)) {
        strongest = r;
        partner = j;
      }
    }
  }
  if (partner != i && partner < fit.estimates.size()) {
    why += ", correlation " + Printf("%.3f", strongest) + " with " +
           Key(fit.estimates[partner].param);
  }
  return Key(e.param) + " is not determined by this log (" + why + ")";
}

void JudgeFit(const IdentifySummary& fit, const VerdictOptions& o,
              CalibrationVerdict* v) {
  v->reduced_chi2 = fit.reduced_chi2;
  v->chi2_spread = ReducedChi2Spread(fit, o.noise_estimate_relative_std);
  v->chi2_band = o.chi2_sigmas * v->chi2_spread;
  const double chi2 = v->reduced_chi2;
  const std::string figure = "reduced chi-square " + Chi2Text(chi2) +
                             " (expected 1 +- " + Printf("%.2g", v->chi2_band) +
                             ")";
  if (!std::isfinite(chi2) || !std::isfinite(v->chi2_band)) {
    v->reasons.push_back("the reduced chi-square could not be computed");
  } else if (chi2 > 1 + v->chi2_band) {
    if (chi2 > o.max_reduced_chi2) {
      v->reasons.push_back(figure);
    } else {
      v->reservations.push_back(figure +
                                ": the model misses part of the signal");
    }
  } else if (chi2 < 1 - v->chi2_band) {
    v->reservations.push_back(figure +
                              ": the noise levels are larger than the "
                              "residuals, the intervals too wide");
  }
  if (fit.termination == IdentifyTermination::kMaxIterations) {
    v->reasons.push_back(
        "the fit did not converge (it stopped at the iteration limit after " +
        std::to_string(fit.iterations) + " iterations)");
  }
  for (const ParameterEstimate& e : fit.estimates) {
    if (!e.at_bound) continue;
    const bool upper = std::abs(e.estimate - e.upper_bound) <
                       std::abs(e.estimate - e.lower_bound);
    v->reasons.push_back(Key(e.param) + " ended on its " +
                         (upper ? "upper" : "lower") + " bound (" +
                         WithUnit(e.estimate, e.param) + ")");
  }
  if (!fit.covariance_ok) {
    v->reservations.push_back(
        "no parameter's uncertainty could be computed (the covariance "
        "failed)");
  } else {
    for (std::size_t i = 0; i < fit.estimates.size(); ++i) {
      if (!fit.estimates[i].identifiable) {
        v->reservations.push_back(Undetermined(fit, i));
      }
    }
  }
  if (fit.starts.size() > 1 && fit.spread_min.size() == fit.estimates.size() &&
      fit.spread_max.size() == fit.estimates.size()) {
    for (std::size_t i = 0; i < fit.estimates.size(); ++i) {
      const ParameterEstimate& e = fit.estimates[i];
      if (fit.spread_min[i] < e.lower95 || fit.spread_max[i] > e.upper95) {
        v->reservations.push_back(
            Key(e.param) + ": starts within 1 % of the best cost reach " +
            Num(fit.spread_min[i]) + " .. " + Num(fit.spread_max[i]) +
            ", outside its 95 % interval");
      }
    }
  }
}

void JudgeValidation(const CompareResult& validation, const VerdictOptions& o,
                     CalibrationVerdict* v) {
  const int mode = o.validation_mode == CompareMode::kFreeRun ? 0 : 1;
  const CompareRun& nom = validation.runs[0][mode];
  const CompareRun& cal = validation.runs[1][mode];
  if (!cal.ok) {
    v->reasons.push_back(
        "validation: the calibrated model's simulation "
        "failed (" +
        cal.message + ")");
    return;
  }
  if (!nom.ok) {
    v->reservations.push_back(
        "validation: the nominal model's simulation failed, so the "
        "calibrated one is not compared with it");
    return;
  }
  const std::size_t n = std::min(nom.channels.size(), cal.channels.size());
  for (std::size_t i = 0; i < n; ++i) {
    ChannelValidation c;
    c.name = cal.channels[i].name;
    c.nominal_fit_percent = nom.channels[i].fit_percent;
    c.calibrated_fit_percent = cal.channels[i].fit_percent;
    c.nominal_rms = nom.channels[i].rms;
    c.calibrated_rms = cal.channels[i].rms;
    c.worse =
        !std::isfinite(c.calibrated_rms) ||
        (std::isfinite(c.nominal_rms) &&
         c.calibrated_rms > c.nominal_rms * (1 + o.validation_rms_tolerance));
    if (c.worse) {
      const auto [a, b] =
          TwoFits(c.calibrated_fit_percent, c.nominal_fit_percent);
      v->reasons.push_back("validation " + c.name + " fit " + a +
                           " % vs nominal " + b + " %");
    }
    v->validation.push_back(c);
  }
}

VerdictLevel LevelOf(const CalibrationVerdict& v) {
  return !v.reasons.empty()        ? VerdictLevel::kNotToBeUsed
         : !v.reservations.empty() ? VerdictLevel::kUsableWithReservations
                                   : VerdictLevel::kUsable;
}

}  // namespace

std::string ToString(VerdictLevel level) {
  constexpr std::array<std::string_view, 3> kNames = {
      "usable", "usable with reservations", "not to be used"};
  static_assert(static_cast<std::size_t>(VerdictLevel::kNotToBeUsed) + 1 ==
                kNames.size());
  return std::string(internal::EnumName(level, kNames, kNames.back()));
}

bool VerdictOptions::IsValid(std::string* error) const {
  const auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = "VerdictOptions: " + what;
    return false;
  };
  if (!(chi2_sigmas > 0) || !std::isfinite(chi2_sigmas)) {
    return fail("chi2_sigmas must be positive and finite");
  }
  if (!(noise_estimate_relative_std >= 0) ||
      !std::isfinite(noise_estimate_relative_std)) {
    return fail("noise_estimate_relative_std must be >= 0 and finite");
  }
  if (!(max_reduced_chi2 > 1)) {
    return fail("max_reduced_chi2 must be above 1");
  }
  if (!(validation_rms_tolerance >= 0) ||
      !std::isfinite(validation_rms_tolerance)) {
    return fail("validation_rms_tolerance must be >= 0 and finite");
  }
  return true;
}

std::string CalibrationVerdict::Line() const {
  const std::vector<std::string>& named =
      level == VerdictLevel::kNotToBeUsed ? reasons : reservations;
  std::string line = "verdict: " + ToString(level);
  if (level != VerdictLevel::kUsable) line += ": " + Join(named);
  return line;
}

double ReducedChi2Spread(const IdentifySummary& fit,
                         double noise_estimate_relative_std) {
  const double dof = static_cast<double>(fit.num_residuals) - fit.num_unknowns;
  if (!(dof > 0)) return std::numeric_limits<double>::quiet_NaN();
  double total = 0;
  for (const ChannelResidualStats& c : fit.channels) {
    total += static_cast<double>(c.samples);
  }
  double variance = 2 / dof;
  for (const ChannelResidualStats& c : fit.channels) {
    if (!c.sigma_estimated || c.samples <= 0) continue;
    const double n = static_cast<double>(c.samples);
    const double term =
        2 * (n / total) * noise_estimate_relative_std / std::sqrt(n);
    variance += term * term;
  }
  return std::sqrt(variance);
}

CalibrationVerdict JudgeCalibration(
    const IdentifySummary& fit, const CompareResult& validation,
    const std::vector<StructureFinding>& structure,
    const VerdictOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument(error);
  if (validation.runs.size() != 2) {
    throw std::invalid_argument(
        "JudgeCalibration: the validation must compare two sets (nominal, "
        "calibrated), got " +
        std::to_string(validation.runs.size()));
  }
  CalibrationVerdict v;
  if (fit.termination == IdentifyTermination::kFailure) {
    v.reasons.push_back("the fit failed: " + fit.message);
  } else {
    JudgeValidation(validation, options, &v);
    JudgeFit(fit, options, &v);
  }
  for (const StructureFinding& f : structure) {
    v.reservations.push_back((f.channel.empty() ? "" : f.channel + ": ") +
                             f.cause +
                             (f.advice.empty() ? "" : " (" + f.advice + ")"));
  }
  v.level = LevelOf(v);
  return v;
}

void JudgeClosedLoop(const std::vector<ClosedLoopHold>& holds,
                     CalibrationVerdict* v) {
  std::vector<std::string> plants;
  for (const ClosedLoopHold& h : holds) {
    if (std::find(plants.begin(), plants.end(), h.plant) == plants.end()) {
      plants.push_back(h.plant);
    }
  }
  for (const std::string& plant : plants) {
    const ClosedLoopHold* worst = nullptr;
    double worst_ratio = 0;
    for (const ClosedLoopHold& h : holds) {
      if (h.plant != plant) continue;
      const bool missed = h.peak_to_peak > h.max_peak_to_peak ||
                          h.sign_changes > h.max_sign_changes;
      if (!missed) continue;
      const double ratio = h.peak_to_peak / h.max_peak_to_peak;
      if (worst == nullptr || ratio > worst_ratio)
        worst = &h, worst_ratio = ratio;
    }
    if (worst == nullptr) continue;
    std::string figures =
        "hold peak-to-peak " + Printf("%.3g", worst->peak_to_peak * 1e3) +
        " mm" +
        (worst->peak_to_peak > worst->max_peak_to_peak
             ? " > " + Printf("%.3g", worst->max_peak_to_peak * 1e3) + " mm"
             : std::string()) +
        ", " + std::to_string(worst->sign_changes) + " sign changes of u" +
        (worst->sign_changes > worst->max_sign_changes
             ? " > " + Printf("%.0f", worst->max_sign_changes)
             : std::string());
    if (worst->limit_cycle && std::isfinite(worst->cycle_frequency)) {
      figures += ", " + Printf("%.3g", worst->cycle_frequency) + " Hz";
    }
    const std::string line = "the calibrated design limit-cycles on the " +
                             plant + " plant at " + Num(worst->mass) + " kg (" +
                             figures + ")";
    if (worst->true_plant) {
      v->reasons.push_back(line);
    } else {
      v->reservations.push_back(line);
    }
  }
  v->level = LevelOf(*v);
}

std::vector<StructureFinding> StructureFindingsOf(const MismatchDiagnostics& d,
                                                  std::string_view where) {
  std::vector<StructureFinding> out;
  if (!d.ok) return out;
  for (const Finding& f : d.findings) {
    out.push_back({f.channel,
                   std::string(where) + ": " + f.pattern + " (" + f.statistic +
                       "): " + f.cause,
                   f.action});
  }
  return out;
}

}  // namespace hsd
