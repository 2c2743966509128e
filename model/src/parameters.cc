#include "hsd/model/parameters.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "hsd/model/internal/text.h"

namespace hsd {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr Bound kNo = Bound::kNone;
constexpr Bound kIn = Bound::kInclusive;
constexpr Bound kEx = Bound::kExclusive;

// Columns: id, key, symbol, description, unit, nominal, min, min kind, max,
// max kind, required, log scale, source.
// initial.pressure_2 has no fixed nominal: NaN means "A1 p1 / A2", the force
// balance of the unloaded piston at rest.
const std::array<ParamSpec, kNumParams> kParameterTable = {{
    {Param::kSupplyPressure, "supply.pressure", "p_s", "supply pressure", "Pa",
     8.0e6, 0, kEx, kInf, kNo, true, false, "Table 2"},
    {Param::kTankPressure, "supply.tank_pressure", "p_t",
     "tank (return) pressure", "Pa", 0.0, 0, kIn, kInf, kNo, false, false,
     "paper: negligible"},
    {Param::kSagResistance, "supply.sag_resistance", "R_sag",
     "supply pressure drop per unit flow drawn from P (0 = stiff supply)",
     "Pa s/m^3", 0.0, 0, kIn, kInf, kNo, false, false,
     "docs/model.md section 8, off by default"},
    {Param::kSagTimeConstant, "supply.sag_time_constant", "T_sag",
     "time constant of the supply pressure drop", "s", 0.05, 0, kEx, kInf, kNo,
     false, true, "docs/model.md section 8"},
    {Param::kPistonArea, "cylinder.piston_area", "A1", "cap-side piston area",
     "m^2", 1.256e-3, 0, kEx, kInf, kNo, true, false, "Table 2 (40 mm bore)"},
    {Param::kAreaRatio, "cylinder.area_ratio", "kappa",
     "rod-side to cap-side area ratio A2/A1", "-", 0.69, 0, kEx, 1, kIn, true,
     false, "Table 2, read as A2/A1"},
    {Param::kStroke, "cylinder.stroke", "L", "piston stroke", "m", 0.2, 0, kEx,
     kInf, kNo, true, false, "assumed"},
    {Param::kDeadVolume1, "cylinder.dead_volume_1", "V01",
     "cap-side dead volume (hoses, ports)", "m^3", 5.0e-5, 0, kEx, kInf, kNo,
     true, false, "assumed (hoses)"},
    {Param::kDeadVolume2, "cylinder.dead_volume_2", "V02",
     "rod-side dead volume (hoses, ports)", "m^3", 5.0e-5, 0, kEx, kInf, kNo,
     true, false, "assumed"},
    {Param::kBore, "cylinder.bore", "D", "piston diameter (for the seal area)",
     "m", 0.04, 0, kEx, kInf, kNo, false, false, "from A1"},
    {Param::kSealLength, "cylinder.seal_length", "l_u", "seal contact length",
     "m", 0.01, 0, kIn, kInf, kNo, false, false, "assumed"},
    {Param::kStopStiffness, "cylinder.stop_stiffness", "k_c",
     "end-stop contact stiffness", "N/m", 1.0e9, 0, kEx, kInf, kNo, false,
     false, "this project (10 um at 10 kN)"},
    {Param::kStopDamping, "cylinder.stop_damping", "c_c",
     "end-stop contact damping (acts only in contact)", "N s/m", 1.0e5, 0, kIn,
     kInf, kNo, false, false, "this project"},
    {Param::kBulkModulus, "fluid.bulk_modulus", "E_ol",
     "effective bulk modulus of the oil", "Pa", 172e6, 0, kEx, kInf, kNo, true,
     true, "Table 2"},
    {Param::kAirFraction, "fluid.air_fraction", "alpha_a",
     "free-air volume fraction of the oil at atmospheric pressure", "-", 0.0, 0,
     kIn, 1, kIn, false, false, "docs/model.md section 8, off by default"},
    {Param::kPolytropicIndex, "fluid.polytropic_index", "n",
     "polytropic index of the free air (1 isothermal, 1.4 adiabatic)", "-", 1.4,
     1, kIn, 1.4, kIn, false, false, "docs/model.md section 8"},
    {Param::kDensity, "fluid.density", "rho", "oil density", "kg/m^3", 900, 0,
     kEx, kInf, kNo, true, false, "Table 2"},
    {Param::kDischargeCoefficient, "valve.discharge_coefficient", "C_q",
     "orifice discharge coefficient", "-", 0.6, 0, kEx, 1, kIn, true, false,
     "Table 2 (C_d)"},
    {Param::kSpoolDiameter, "valve.spool_diameter", "d",
     "spool diameter (full-circumference metering edge)", "m", 6e-3, 0, kEx,
     kInf, kNo, true, false, "Table 2"},
    {Param::kTransitionPressure, "valve.transition_pressure", "p_eps",
     "regularisation pressure of the signed orifice root", "Pa", 1.0e4, 0, kEx,
     kInf, kNo, false, false, "assumed (regularisation)"},
    {Param::kValveOverlap, "valve.overlap", "x_ov",
     "spool overlap: no flow while abs(x_s) <= x_ov (0 = critically lapped)",
     "m", 0.0, 0, kIn, kInf, kNo, false, false,
     "docs/model.md section 8, off by default"},
    {Param::kOverlapSmoothing, "valve.overlap_smoothing", "x_ovs",
     "width of the C1 blend at the dead-zone edges", "m", 1e-6, 0, kEx, kInf,
     kNo, false, false, "docs/model.md section 8 (regularisation)"},
    {Param::kGainExtend, "valve.gain_extend", "k_ext",
     "flow-gain factor on K_q for extending openings x_e > 0", "-", 1.0, 0, kEx,
     kInf, kNo, false, false, "docs/model.md section 8, off by default"},
    {Param::kGainRetract, "valve.gain_retract", "k_ret",
     "flow-gain factor on K_q for retracting openings x_e < 0", "-", 1.0, 0,
     kEx, kInf, kNo, false, false, "docs/model.md section 8, off by default"},
    {Param::kSpoolMass, "spool.mass", "m_s", "spool mass", "kg", 0.28, 0, kEx,
     kInf, kNo, true, false, "Table 2"},
    {Param::kSpringStiffness, "spool.spring_stiffness", "c_s",
     "spool centring spring stiffness", "N/m", 1500, 0, kEx, kInf, kNo, true,
     false, "Table 2"},
    {Param::kSpoolDamping, "spool.damping", "f_s", "spool viscous damping",
     "N s/m", 28.7, 0, kIn, kInf, kNo, false, false,
     "assumed (damping ratio 0.7)"},
    {Param::kForceGain, "spool.force_gain", "K_e",
     "electromagnet force gain (net force 0.3 K_e u)", "N/V", 0.5, 0, kEx, kInf,
     kNo, true, false, "assumed (10 V gives 1 mm)"},
    {Param::kMaxVoltage, "spool.max_voltage", "u_max",
     "coil voltage saturation", "V", 10, 0, kEx, kInf, kNo, false, false,
     "assumed"},
    {Param::kLoadMass, "load.mass", "m_p", "moving mass (piston, rod, load)",
     "kg", 100, 0, kEx, kInf, kNo, true, false,
     "Table 2 (20-125), Fig. 2 case"},
    {Param::kLoadForce, "load.force", "F",
     "external load force opposing extension", "N", 0, -kInf, kNo, kInf, kNo,
     false, false, "assumed"},
    {Param::kViscousFriction, "friction.viscous", "f_l",
     "viscous friction coefficient", "N s/m", 500, 0, kIn, kInf, kNo, false,
     false, "assumed"},
    {Param::kCoulombFriction, "friction.coulomb", "F_tk",
     "kinetic (Coulomb) friction force", "N", 100, 0, kIn, kInf, kNo, false,
     false, "assumed"},
    {Param::kStictionFriction, "friction.stiction", "F_tp",
     "breakaway (static) friction in excess of Coulomb", "N", 50, 0, kIn, kInf,
     kNo, false, false, "assumed (breakaway excess)"},
    {Param::kStribeckVelocity, "friction.stribeck_velocity", "v_st",
     "Stribeck velocity", "m/s", 0.01, 0, kEx, kInf, kNo, false, true,
     "assumed"},
    {Param::kSealCoefficient, "friction.seal_coefficient", "f_u",
     "seal friction coefficient", "-", 0.02, 0, kIn, kInf, kNo, false, false,
     "assumed"},
    {Param::kSmoothingVelocity, "friction.smoothing_velocity", "v_eps",
     "velocity scale of the smoothed friction sign tanh(v/v_eps)", "m/s", 1e-3,
     0, kEx, kInf, kNo, false, false, "assumed (regularisation)"},
    {Param::kInternalLeakage, "leakage.internal", "k_w1",
     "internal leakage coefficient, chamber 1 to 2", "m^3/(s Pa)", 1.0e-12, 0,
     kIn, kInf, kNo, false, true, "assumed"},
    {Param::kExternalLeakage, "leakage.external", "k_w2",
     "external leakage coefficient from chamber 2", "m^3/(s Pa)", 1.0e-13, 0,
     kIn, kInf, kNo, false, true, "assumed"},
    // A sensor offset enters only the measurement equation (docs/model.md
    // section 8). +-20 bar is ten times the 0.5 % full-scale offset of a
    // 400 bar transducer: a larger one is a broken sensor, not an offset.
    {Param::kSensorP1Offset, "sensor.p1_offset", "p1_off",
     "offset of the logged cap-side pressure (logged = true + offset)", "Pa", 0,
     -2.0e6, kIn, 2.0e6, kIn, false, false, "docs/model.md section 8"},
    {Param::kSensorP2Offset, "sensor.p2_offset", "p2_off",
     "offset of the logged rod-side pressure (logged = true + offset)", "Pa", 0,
     -2.0e6, kIn, 2.0e6, kIn, false, false, "docs/model.md section 8"},
    {Param::kInitialPosition, "initial.position", "x_p(0)",
     "initial piston position (0 = retracted)", "m", 0.05, 0, kIn, kInf, kNo,
     false, false, "docs/model.md default"},
    {Param::kInitialVelocity, "initial.velocity", "v_p(0)",
     "initial piston velocity", "m/s", 0, -kInf, kNo, kInf, kNo, false, false,
     "docs/model.md default"},
    {Param::kInitialPressure1, "initial.pressure_1", "p1(0)",
     "initial cap-side pressure", "Pa", 3.0e6, 0, kIn, kInf, kNo, false, false,
     "docs/model.md default"},
    {Param::kInitialPressure2, "initial.pressure_2", "p2(0)",
     "initial rod-side pressure (default A1 p1(0) / A2)", "Pa", kNaN, 0, kIn,
     kInf, kNo, false, false, "docs/model.md default"},
    {Param::kInitialSpoolPosition, "initial.spool_position", "x_s(0)",
     "initial spool displacement", "m", 0, -kInf, kNo, kInf, kNo, false, false,
     "docs/model.md default"},
    {Param::kInitialSpoolVelocity, "initial.spool_velocity", "v_s(0)",
     "initial spool velocity", "m/s", 0, -kInf, kNo, kInf, kNo, false, false,
     "docs/model.md default"},
}};

using Tuning = GainSpec::Tuning;

// Columns: name, symbol, description, unit, nominal, min, min kind, max, max
// kind, required in a gains file, source, tuning, log scale, search bounds.
// a0 is fixed at 0 by default: it multiplies the absolute position, so any
// a0 != 0 only biases the steady state by a0 x_ref / (a0 + k_s), and
// searching it costs the global stage most of its budget (measured: a
// 4-gain DIRECT search needed 2000 evaluations for the cost a 3-gain one
// reached in 150). It is signed, so it is searched on a linear scale.
const GainSpec kControllerTable[] = {
    {"a0", "a0", "position feedback gain of the linearised loop", "1/s^3", 0,
     -kInf, kNo, kInf, kNo, true, "0 keeps unity steady-state gain",
     Tuning::kTuned, false, 0.0, 0.0},
    {"a1", "a1", "velocity feedback gain of the linearised loop", "1/s^2", 1875,
     0, kEx, kInf, kNo, true, "triple pole at -25 rad/s", Tuning::kTuned, true,
     50.0, 1e5},
    {"a2", "a2", "acceleration feedback gain of the linearised loop", "1/s", 75,
     0, kEx, kInf, kNo, true, "triple pole at -25 rad/s", Tuning::kTuned, true,
     5.0, 500.0},
    {"k_s", "k_s", "outer position-error gain", "1/s^3", 15625, 0, kEx, kInf,
     kNo, true, "triple pole at -25 rad/s", Tuning::kTuned, true, 100.0, 1e6},
    {"k_i", "k_i", "integral gain on the position error (0 = the paper's law)",
     "1/s^4", 0, 0, kIn, kInf, kNo, false, "extension, off by default",
     Tuning::kIntegral, true, 10.0, 1e7},
    {"sample_time", "T_s", "controller sample time (zero-order hold)", "s",
     1e-3, 1e-6, kIn, 1, kIn, false, "docs/model.md default", Tuning::kFixed,
     false, 0, 0},
    {"g_min", "g_min",
     "lower guard on the input gain g(x) of the linearisation", "1/s^3", 1e4, 0,
     kEx, kInf, kNo, false, "this project", Tuning::kFixed, false, 0, 0},
};

std::string FormatBound(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

// The shared rule of the ParamSpec and GainSpec overloads below.
static std::string RangeTextOf(double min, Bound min_kind, double max,
                               Bound max_kind) {
  const bool lo_open = min_kind != Bound::kInclusive;
  const bool hi_open = max_kind != Bound::kInclusive;
  return std::string(lo_open ? "(" : "[") + FormatBound(min) + ", " +
         FormatBound(max) + (hi_open ? ")" : "]");
}

static bool InRangeOf(double v, double min, Bound min_kind, double max,
                      Bound max_kind) {
  if (!std::isfinite(v)) return false;
  if (min_kind == Bound::kInclusive && v < min) return false;
  if (min_kind == Bound::kExclusive && v <= min) return false;
  if (max_kind == Bound::kInclusive && v > max) return false;
  if (max_kind == Bound::kExclusive && v >= max) return false;
  return true;
}

std::span<const ParamSpec> ParameterTable() { return kParameterTable; }

std::span<const GainSpec> ControllerSectionTable() { return kControllerTable; }

const GainSpec* FindControllerKey(std::string_view name) {
  for (const GainSpec& s : kControllerTable) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

const ParamSpec& Spec(Param p) { return kParameterTable[Index(p)]; }

const ParamSpec* FindSpec(std::string_view key) {
  for (const ParamSpec& s : kParameterTable) {
    if (s.key == key) return &s;
  }
  return nullptr;
}

std::string SuggestKey(std::string_view key) {
  std::vector<std::string> controller_keys;
  for (const GainSpec& s : kControllerTable) {
    controller_keys.push_back(std::string(kControllerSection) + "." +
                              std::string(s.name));
  }
  std::vector<std::string_view> keys;
  for (const ParamSpec& s : kParameterTable) keys.push_back(s.key);
  for (const std::string& k : controller_keys) keys.push_back(k);
  // A key given without its section ("bulk_modulus") is close too.
  const auto distance = [](std::string_view given, std::string_view k) {
    const std::string_view name = k.substr(k.find('.') + 1);
    const std::string_view given_name =
        given.find('.') == std::string_view::npos
            ? given
            : given.substr(given.find('.') + 1);
    return std::min(internal::EditDistance(given, k),
                    internal::EditDistance(given_name, name) +
                        (given_name == given ? 0 : 1));
  };
  return internal::ClosestName(key, keys, internal::TypoLimit(key), distance);
}

std::string RangeText(const ParamSpec& s) {
  return RangeTextOf(s.min, s.min_kind, s.max, s.max_kind);
}

std::string RangeText(const GainSpec& s) {
  return RangeTextOf(s.min, s.min_kind, s.max, s.max_kind);
}

bool InRange(const ParamSpec& s, double v) {
  return InRangeOf(v, s.min, s.min_kind, s.max, s.max_kind);
}

bool InRange(const GainSpec& s, double v) {
  return InRangeOf(v, s.min, s.min_kind, s.max, s.max_kind);
}

Parameters::Parameters() {
  for (const ParamSpec& s : kParameterTable) values_[Index(s.id)] = s.nominal;
  for (const GainSpec& s : kControllerTable) controller_.push_back(s.nominal);
}

void Parameters::SetControllerGain(std::size_t index, double value) {
  const GainSpec& s = kControllerTable[index];
  if (!InRange(s, value)) {
    std::ostringstream os;
    os << "parameter '" << kControllerSection << "." << s.name
       << "' = " << value << " is outside its allowed range " << RangeText(s)
       << " [" << s.unit << "]";
    throw std::invalid_argument(os.str());
  }
  controller_[index] = value;
}

void Parameters::Set(Param p, double value) {
  const ParamSpec& s = Spec(p);
  if (!InRange(s, value)) {
    std::ostringstream os;
    os << "parameter '" << s.key << "' = " << value << " is outside its "
       << "allowed range " << RangeText(s) << " [" << s.unit << "]";
    throw std::invalid_argument(os.str());
  }
  values_[Index(p)] = value;
}

void Parameters::Set(std::string_view key, double value) {
  const std::string_view section = key.substr(0, key.find('.'));
  if (section == kControllerSection && section.size() < key.size()) {
    const GainSpec* g = FindControllerKey(key.substr(section.size() + 1));
    if (g != nullptr) {
      SetControllerGain(
          static_cast<std::size_t>(g - ControllerSectionTable().data()), value);
      return;
    }
  }
  const ParamSpec* s = FindSpec(key);
  if (s == nullptr) {
    std::string msg = "unknown parameter '" + std::string(key) + "'";
    const std::string hint = SuggestKey(key);
    if (!hint.empty()) msg += " (did you mean '" + hint + "'?)";
    throw std::invalid_argument(msg);
  }
  Set(s->id, value);
}

bool Parameters::IsValid(std::string* error) const {
  auto fail = [&](const std::string& msg) {
    if (error != nullptr) *error = msg;
    return false;
  };
  for (const ParamSpec& s : kParameterTable) {
    const double v = values_[Index(s.id)];
    if (s.id == Param::kInitialPressure2 && std::isnan(v)) continue;
    if (!InRange(s, v)) {
      std::ostringstream os;
      os << "parameter '" << s.key << "' = " << v
         << " is outside its allowed range " << RangeText(s) << " [" << s.unit
         << "]";
      return fail(os.str());
    }
  }
  if (Get(Param::kTankPressure) >= Get(Param::kSupplyPressure)) {
    return fail(
        "parameter 'supply.tank_pressure' must be below 'supply.pressure'");
  }
  const double x0 = Get(Param::kInitialPosition);
  if (x0 > Get(Param::kStroke)) {
    std::ostringstream os;
    os << "parameter 'initial.position' = " << x0
       << " lies outside the stroke [0, " << Get(Param::kStroke)
       << "] of 'cylinder.stroke'";
    return fail(os.str());
  }
  return true;
}

double Parameters::RodArea() const {
  return Get(Param::kAreaRatio) * Get(Param::kPistonArea);
}

double Parameters::FlowGain() const {
  return Get(Param::kDischargeCoefficient) * std::numbers::pi *
         Get(Param::kSpoolDiameter) * std::sqrt(2.0 / Get(Param::kDensity));
}

double Parameters::SealArea() const {
  return std::numbers::pi * Get(Param::kBore) * Get(Param::kSealLength);
}

double Parameters::Volume1(double x) const {
  return Get(Param::kDeadVolume1) + Get(Param::kPistonArea) * x;
}

double Parameters::Volume2(double x) const {
  return Get(Param::kDeadVolume2) + RodArea() * (Get(Param::kStroke) - x);
}

double Parameters::HydraulicNaturalFrequency(double x) const {
  const double a1 = Get(Param::kPistonArea);
  const double a2 = RodArea();
  return std::sqrt(Get(Param::kBulkModulus) *
                   (a1 * a1 / Volume1(x) + a2 * a2 / Volume2(x)) /
                   Get(Param::kLoadMass));
}

std::array<double, 6> Parameters::InitialState() const {
  const double p1 = Get(Param::kInitialPressure1);
  double p2 = Get(Param::kInitialPressure2);
  if (std::isnan(p2)) p2 = p1 / Get(Param::kAreaRatio);
  return {Get(Param::kInitialPosition),
          Get(Param::kInitialVelocity),
          p1,
          p2,
          Get(Param::kInitialSpoolPosition),
          Get(Param::kInitialSpoolVelocity)};
}

}  // namespace hsd
