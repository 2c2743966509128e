// The verdicts, options and summary of the log checks
// (hsd/identify/log_check.h); the checks themselves are in log_check.cc.
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "hsd/identify/log_check.h"
#include "hsd/model/internal/text.h"

namespace hsd {
namespace {

constexpr auto Num = internal::Sig6;  // hsd/model/internal/text.h

}  // namespace

std::string_view VerdictName(Verdict v) {
  constexpr std::array<std::string_view, 3> kNames = {"ok", "warning", "error"};
  static_assert(static_cast<std::size_t>(Verdict::kError) + 1 == kNames.size());
  return internal::EnumName(v, kNames, "?");
}

bool LogCheckOptions::IsValid(std::string* error) const {
  const auto positive = [error](double v, const char* name) {
    if (v > 0 && std::isfinite(v)) return true;
    *error = std::string(name) + " must be a positive number, not " + Num(v);
    return false;
  };
  if (!(gap_factor > 1) || !std::isfinite(gap_factor)) {
    *error = "gap_factor must be above 1, not " + Num(gap_factor);
    return false;
  }
  return positive(rate_ratio_tolerance, "rate_ratio_tolerance") &&
         positive(jitter_tolerance, "jitter_tolerance") &&
         positive(stroke_margin, "stroke_margin") &&
         positive(contact_distance, "contact_distance") &&
         positive(pressure_margin, "pressure_margin") &&
         positive(saturation_fraction, "saturation_fraction") &&
         positive(velocity_window, "velocity_window") &&
         positive(rest_velocity, "rest_velocity") &&
         positive(friction_slack, "friction_slack");
}

bool LogCheckSummary::has_errors() const {
  return std::any_of(items.begin(), items.end(), [](const LogCheckItem& i) {
    return i.verdict == Verdict::kError;
  });
}

int LogCheckSummary::num_warnings() const {
  return static_cast<int>(std::count_if(
      items.begin(), items.end(),
      [](const LogCheckItem& i) { return i.verdict == Verdict::kWarning; }));
}

std::string LogCheckSummary::Report() const {
  std::string out;
  for (const LogCheckItem& i : items) {
    std::string v(VerdictName(i.verdict));
    v.resize(8, ' ');
    out += v + " " + i.topic + ": " + i.message + "\n";
  }
  return out;
}

std::vector<std::string> LogCheckSummary::Errors() const {
  std::vector<std::string> out;
  for (const LogCheckItem& i : items) {
    if (i.verdict == Verdict::kError) out.push_back(i.topic + ": " + i.message);
  }
  return out;
}

}  // namespace hsd
