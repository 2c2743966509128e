// GainSet and the registry of controller families.
#include "hsd/controller/controller.h"

#include <stdexcept>
#include <utility>

#include "hsd/controller/linearizing_controller.h"
#include "hsd/controller/pid.h"
#include "hsd/model/internal/toml_util.h"
#include "hsd/model/param_file.h"

namespace hsd {

namespace {

std::string OutOfRangeGainText(const GainSpec& s, double value) {
  return "'" + std::string(kControllerSection) + "." + std::string(s.name) +
         "' = " + FormatNumber(value) + " is outside its allowed range " +
         RangeText(s) + " [" + std::string(s.unit) + "]";
}

}  // namespace

GainSet::GainSet() : GainSet(LinearizingFamily()) {}

GainSet::GainSet(const ControllerFamily& family) : family_(&family) {
  for (const GainSpec& s : family.gains) values_.push_back(s.nominal);
}

GainSet::GainSet(const ControllerFamily& family, std::vector<double> values)
    : family_(&family), values_(std::move(values)) {
  if (values_.size() != family.gains.size()) {
    throw std::invalid_argument(
        "a gain set of the " + std::string(family.name) + " controller needs " +
        std::to_string(family.gains.size()) + " values");
  }
}

std::span<const GainSpec> GainSet::specs() const { return family_->gains; }

void GainSet::Set(std::size_t i, double value) {
  const GainSpec& s = specs()[i];
  if (!InRange(s, value)) {
    throw std::invalid_argument(OutOfRangeGainText(s, value));
  }
  values_[i] = value;
}

std::size_t GainSet::IndexOf(std::string_view name) const {
  std::size_t i = 0;
  while (i < specs().size() && specs()[i].name != name) ++i;
  return i;
}

void GainSet::RequireFamily(const ControllerFamily& family,
                            std::string_view as) const {
  if (family_ == &family) return;
  throw std::invalid_argument("gains of the " + std::string(family_->name) +
                              " controller given to the " + std::string(as) +
                              " one");
}

double GainSet::sample_time() const {
  return values_[family_->sample_time_gain];
}

bool GainSet::IsValid(std::string* error) const {
  for (std::size_t i = 0; i < values_.size(); ++i) {
    if (!InRange(specs()[i], values_[i])) {
      if (error != nullptr) *error = OutOfRangeGainText(specs()[i], values_[i]);
      return false;
    }
  }
  return true;
}

std::span<const ControllerFamily* const> ControllerFamilies() {
  static const ControllerFamily* const families[] = {&LinearizingFamily(),
                                                     &PidFamily()};
  return families;
}

std::string ControllerFamilyNames() {
  std::string out;
  for (const ControllerFamily* f : ControllerFamilies()) {
    out += (out.empty() ? "" : ", ") + std::string(f->name);
  }
  return out;
}

const ControllerFamily& FindControllerFamily(std::string_view name) {
  std::vector<std::string_view> names;
  for (const ControllerFamily* f : ControllerFamilies()) {
    if (f->name == name) return *f;
    names.push_back(f->name);
  }
  std::string msg = "unknown controller '" + std::string(name) + "' (";
  const std::string hint = internal::ClosestName(name, names);
  if (!hint.empty()) msg += "did you mean '" + hint + "'?; ";
  throw std::invalid_argument(msg + "known: " + ControllerFamilyNames() + ")");
}

std::unique_ptr<Controller> MakeController(const Parameters& model,
                                           const GainSet& gains) {
  return gains.family().make(model, gains);
}

std::string SearchableGainsText(const GainSet& gains,
                                std::string (*format)(double)) {
  std::string out;
  for (std::size_t i = 0; i < gains.specs().size(); ++i) {
    const GainSpec& s = gains.specs()[i];
    if (s.tuning == GainSpec::Tuning::kFixed) continue;
    out += (out.empty() ? "" : ", ") + std::string(s.name) + " " +
           format(gains[i]);
  }
  return out;
}

std::string GainReferenceMarkdown() {
  std::string out =
      "| family | key | symbol | description | unit | default | range | "
      "required | tuned |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const ControllerFamily* f : ControllerFamilies()) {
    for (const GainSpec& g : f->gains) {
      std::string tuned = "no";
      if (g.tuning != GainSpec::Tuning::kFixed) {
        tuned = std::string(g.log_scale ? "log" : "linear") + " scale in [" +
                FormatNumber(g.search_lower) + ", " +
                FormatNumber(g.search_upper) + "]";
        if (g.tuning == GainSpec::Tuning::kIntegral) {
          tuned = "with `--tune-ki`, " + tuned;
        }
      }
      out += "| `" + std::string(f->name) + "` | `" + std::string(g.name) +
             "` | " + std::string(g.symbol) + " | " +
             std::string(g.description) + " | " + std::string(g.unit) + " | " +
             FormatNumber(g.nominal) + " | " + RangeText(g) + " | " +
             (g.required ? "yes" : "no") + " | " + tuned + " |\n";
    }
  }
  return out;
}

}  // namespace hsd
