// The one table of drive parameters: key, symbol, description, SI unit,
// default and allowed range. Loaders, validation, help text and the README's
// parameter reference are generated from kParameterTable; no other file
// spells a key, a unit or a default.
//
// A parameter file also carries the [controller] table: the gains of the
// linearising controller the rig runs. They are not plant parameters; the
// table of their descriptors (GainSpec) is the linearising family's of
// hsd/controller/controller.h, kept here because parameter files load,
// override and write it with the plant's keys.
#ifndef HSD_MODEL_PARAMETERS_H_
#define HSD_MODEL_PARAMETERS_H_

#include <array>
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace hsd {

// Index of every parameter. The order is the order of kParameterTable.
enum class Param : int {
  kSupplyPressure,
  kTankPressure,
  kSagResistance,
  kSagTimeConstant,
  kPistonArea,
  kAreaRatio,
  kStroke,
  kDeadVolume1,
  kDeadVolume2,
  kBore,
  kSealLength,
  kStopStiffness,
  kStopDamping,
  kBulkModulus,
  kAirFraction,
  kPolytropicIndex,
  kDensity,
  kDischargeCoefficient,
  kSpoolDiameter,
  kTransitionPressure,
  kValveOverlap,
  kOverlapSmoothing,
  kGainExtend,
  kGainRetract,
  kSpoolMass,
  kSpringStiffness,
  kSpoolDamping,
  kForceGain,
  kMaxVoltage,
  kLoadMass,
  kLoadForce,
  kViscousFriction,
  kCoulombFriction,
  kStictionFriction,
  kStribeckVelocity,
  kSealCoefficient,
  kSmoothingVelocity,
  kInternalLeakage,
  kExternalLeakage,
  kSensorP1Offset,
  kSensorP2Offset,
  kInitialPosition,
  kInitialVelocity,
  kInitialPressure1,
  kInitialPressure2,
  kInitialSpoolPosition,
  kInitialSpoolVelocity,
  kCount
};

inline constexpr int kNumParams = static_cast<int>(Param::kCount);

constexpr int Index(Param p) { return static_cast<int>(p); }

// The plant parameters of the real-rig extensions (docs/model.md section 8):
// each one's default switches its effect off and gives sections 1-4
// exactly.
inline constexpr std::array<Param, 8> kExtensionParams = {
    Param::kValveOverlap,  Param::kOverlapSmoothing, Param::kGainExtend,
    Param::kGainRetract,   Param::kAirFraction,      Param::kPolytropicIndex,
    Param::kSagResistance, Param::kSagTimeConstant};

// How a bound is applied.
enum class Bound { kNone, kInclusive, kExclusive };

struct ParamSpec {
  Param id;
  std::string_view key;          // TOML key, "section.name"
  std::string_view symbol;       // symbol of docs/model.md
  std::string_view description;  // one line
  std::string_view unit;         // SI unit, "-" for dimensionless
  double nominal;                // default value
  double min;                    // lower bound (see min_kind)
  Bound min_kind;
  double max;  // upper bound (see max_kind)
  Bound max_kind;
  bool required;            // must a parameter file give it?
  bool log_scale;           // positive and spans decades: fitted on a log scale
  std::string_view source;  // where the nominal value comes from
};

// One gain of a controller family: what gains files, requirements, the
// tuner and every report read (hsd/controller/controller.h).
struct GainSpec {
  std::string_view name;         // key inside [controller] and [bounds]
  std::string_view symbol;       // symbol of docs/model.md
  std::string_view description;  // one line
  std::string_view unit;         // SI unit, "-" for dimensionless
  double nominal;                // default value
  double min;                    // lower bound (see min_kind)
  Bound min_kind;
  double max;  // upper bound (see max_kind)
  Bound max_kind;
  bool required;            // must a gains file give it?
  std::string_view source;  // where the nominal value comes from
  // How hsd tune searches it: kFixed gains are never searched, kIntegral
  // ones only when the requirements ask for the integral gain (tune_k_i).
  enum class Tuning { kFixed, kTuned, kIntegral } tuning;
  bool log_scale;       // searched on a log scale (bounds must be > 0)
  double search_lower;  // default search bounds; equal bounds fix it
  double search_upper;
};

// The [controller] table of parameter files: the linearising controller's
// gains (docs/model.md section 4), in the order files list them.
std::span<const GainSpec> ControllerSectionTable();
// The table's entry named name, nullptr when there is none.
const GainSpec* FindControllerKey(std::string_view name);
// The section name of ControllerSectionTable ("controller").
inline constexpr std::string_view kControllerSection = "controller";

// The table itself, in Param order.
std::span<const ParamSpec> ParameterTable();
const ParamSpec& Spec(Param p);
// nullptr when no parameter has this key.
const ParamSpec* FindSpec(std::string_view key);
// The closest known key by edit distance (for "did you mean"), or "" when
// nothing is close.
std::string SuggestKey(std::string_view key);
// "[0, 1]", "(0, inf)" and the like.
std::string RangeText(const ParamSpec& spec);
std::string RangeText(const GainSpec& spec);
// True when value lies in the spec's allowed range and is finite.
bool InRange(const ParamSpec& spec, double value);
bool InRange(const GainSpec& spec, double value);

// A full parameter set, indexed by Param. Templated on the scalar so the
// right-hand side can be evaluated with dual numbers for sensitivities.
template <typename T>
using ParamVector = std::array<T, kNumParams>;

// A validated set of drive parameters (SI units).
class Parameters {
 public:
  // The nominal set of docs/model.md section 3.
  Parameters();

  double operator[](Param p) const { return values_[Index(p)]; }
  double Get(Param p) const { return values_[Index(p)]; }
  // Throws std::invalid_argument naming the key and the allowed range when
  // value is outside it.
  void Set(Param p, double value);
  // Set by key; throws for an unknown key (with a suggestion) or a bad value.
  void Set(std::string_view key, double value);

  const ParamVector<double>& values() const { return values_; }

  // The [controller] values, in ControllerSectionTable order.
  std::span<const double> controller_gains() const { return controller_; }
  // Throws std::invalid_argument naming 'controller.NAME' and the range
  // when value is outside it.
  void SetControllerGain(std::size_t index, double value);

  // Cross-parameter checks (for example p2 of the initial state below the
  // supply pressure is not required, but the initial position must lie in
  // the stroke). Returns false and fills *error on the first violation.
  bool IsValid(std::string* error) const;

  // Derived quantities of docs/model.md section 2/3.
  double RodArea() const;          // A2 = kappa A1 [m^2]
  double FlowGain() const;         // K_q [m^2/(s Pa^0.5)]
  double SealArea() const;         // A_u [m^2]
  double Volume1(double x) const;  // V1(x) [m^3]
  double Volume2(double x) const;  // V2(x) [m^3]
  // omega_h at position x [rad/s].
  double HydraulicNaturalFrequency(double x) const;
  // The initial state of the initial.* keys, in DriveModel state order.
  std::array<double, 6> InitialState() const;

 private:
  ParamVector<double> values_;
  std::vector<double> controller_;
};

}  // namespace hsd

#endif  // HSD_MODEL_PARAMETERS_H_
