// The sampled position controller every closed loop runs, the gains of a
// controller family as data (GainSpec rows: name, unit, range, tuning
// scale and bounds, default) and the registry of families by name
// ("linearizing", "pid"). Gains files, requirements, the tuner and every
// report read a family's rows; no other file spells a gain.
#ifndef HSD_CONTROLLER_CONTROLLER_H_
#define HSD_CONTROLLER_CONTROLLER_H_

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hsd/model/drive_model.h"
#include "hsd/model/parameters.h"

namespace hsd {

// A sampled position controller.
class Controller {
 public:
  virtual ~Controller() = default;
  // Called once before a run (clears integrators and filters).
  virtual void Reset() = 0;
  // The coil voltage [V] to hold from sample time t until the next sample,
  // from the plant state x sampled at t (measured or estimated) and the
  // reference x_ref(t) [m].
  virtual double Update(double t, const State& x, double x_ref) = 0;
  // True when the last Update had to clamp its output to [-u_max, u_max].
  virtual bool Saturated() const { return false; }
  // The sample time the law was designed for (zero-order hold) [s].
  virtual double SampleTime() const = 0;
};

struct ControllerFamily;

// The values of one family's gains, in the order of its GainSpec rows.
class GainSet {
 public:
  // The linearising family's defaults.
  GainSet();
  // The family's defaults.
  explicit GainSet(const ControllerFamily& family);
  // The given values in row order, not checked (IsValid tells).
  GainSet(const ControllerFamily& family, std::vector<double> values);

  const ControllerFamily& family() const { return *family_; }
  std::span<const GainSpec> specs() const;
  std::span<const double> values() const { return values_; }
  double operator[](std::size_t i) const { return values_[i]; }
  // Throws std::invalid_argument naming 'controller.NAME' and the range
  // when value is outside it.
  void Set(std::size_t i, double value);
  // The row named name, or specs().size() when there is none.
  std::size_t IndexOf(std::string_view name) const;
  // [s]
  double sample_time() const;
  // Throws std::invalid_argument "gains of the pid controller given to the
  // <as> one" unless these are family's gains.
  void RequireFamily(const ControllerFamily& family, std::string_view as) const;

  // Every value in its range; false names the first bad one as
  // "'controller.a1' = -1 is outside its allowed range (0, inf) [1/s^2]".
  bool IsValid(std::string* error) const;

 private:
  const ControllerFamily* family_;
  std::vector<double> values_;
};

// One kind of controller: its gains and how to build it.
struct ControllerFamily {
  std::string_view name;  // --controller NAME
  // "the linearising controller (docs/model.md section 4)", for messages.
  std::string_view title;
  std::span<const GainSpec> gains;
  std::size_t sample_time_gain;  // the row that holds the sample time [s]
  // The first lines of its gains files (comments).
  std::string_view file_header;
  // The law with these gains on the controller's own model parameter set.
  // Throws std::invalid_argument for invalid gains or model.
  std::unique_ptr<Controller> (*make)(const Parameters& model,
                                      const GainSet& gains);
  // Where a design starts when no gains file is given: a parameter file's
  // [controller] table, or the family's defaults; and how reports name
  // that ("the model's controller.* keys").
  GainSet (*start)(const Parameters& model);
  std::string_view start_description;
  // A check of the linear closed loop before simulating (Routh-Hurwitz);
  // nullptr when the family has none. false names the violated condition
  // in *why (may be nullptr).
  bool (*stable)(const GainSet& gains, std::string* why);
};

// Every family, the default (linearizing) first.
std::span<const ControllerFamily* const> ControllerFamilies();
// The family named name; throws std::invalid_argument
// "unknown controller 'pdi' (did you mean 'pid'?; known: linearizing,
// pid)" otherwise.
const ControllerFamily& FindControllerFamily(std::string_view name);
// "linearizing, pid".
std::string ControllerFamilyNames();
const ControllerFamily& LinearizingFamily();
const ControllerFamily& PidFamily();

// family.make(model, gains) for gains.family().
std::unique_ptr<Controller> MakeController(const Parameters& model,
                                           const GainSet& gains);

// "a0 0, a1 1875, a2 75, k_s 1.562e+04, k_i 0": the searchable gains (not
// kFixed) by name, each value as format gives it.
std::string SearchableGainsText(const GainSet& gains,
                                std::string (*format)(double));

// The gains of every family as a Markdown table (family, key, symbol,
// description, unit, default, range, required in a gains file, how tune
// searches it), for the README.
std::string GainReferenceMarkdown();

}  // namespace hsd

#endif  // HSD_CONTROLLER_CONTROLLER_H_
