#include "hsd/model/units.h"

#include <array>
#include <stdexcept>

#include "hsd/model/internal/text.h"

namespace hsd {
namespace {

using K = QuantityKind;

// One pound-force per square inch in Pa: 0.45359237 kg * 9.80665 m/s^2 /
// (0.0254 m)^2, both factors exact by definition.
constexpr double kPsi = 0.45359237 * 9.80665 / (0.0254 * 0.0254);
// One pound-force in N and one inch in m, exact by definition.
constexpr double kLbf = 0.45359237 * 9.80665;
constexpr double kInch = 0.0254;
// The standard atmosphere [Pa]: an absolute pressure minus it is gauge.
constexpr double kAtm = 101325.0;

// Grouped by kind, SI unit first: SiUnit() and the "known" lists rely on it.
// "u" and the micro sign (U+00B5) both stand for micro, because rig software
// writes either; the Greek mu (U+03BC) is mapped to the micro sign on lookup.
// "bar" and "psi" are gauge, as "bar(g)" and "psi(g)"; "bar(a)" and
// "psi(a)" are absolute and read as gauge.
constexpr std::array<Unit, 28> kUnits = {{
    {"s", K::kTime, 1.0},           {"ms", K::kTime, 1e-3},
    {"us", K::kTime, 1e-6},         {"\u00b5s", K::kTime, 1e-6},
    {"m", K::kLength, 1.0},         {"cm", K::kLength, 1e-2},
    {"mm", K::kLength, 1e-3},       {"um", K::kLength, 1e-6},
    {"\u00b5m", K::kLength, 1e-6},  {"in", K::kLength, kInch},
    {"m/s", K::kVelocity, 1.0},     {"mm/s", K::kVelocity, 1e-3},
    {"in/s", K::kVelocity, kInch},  {"Pa", K::kPressure, 1.0},
    {"kPa", K::kPressure, 1e3},     {"bar", K::kPressure, 1e5},
    {"MPa", K::kPressure, 1e6},     {"psi", K::kPressure, kPsi},
    {"bar(g)", K::kPressure, 1e5},  {"bar(a)", K::kPressure, 1e5, -kAtm},
    {"psi(g)", K::kPressure, kPsi}, {"psi(a)", K::kPressure, kPsi, -kAtm},
    {"V", K::kVoltage, 1.0},        {"mV", K::kVoltage, 1e-3},
    {"N", K::kForce, 1.0},          {"kN", K::kForce, 1e3},
    {"lbf", K::kForce, kLbf},       {"kgf", K::kForce, 9.80665},
}};

// Dimensionless has a single unit; kept apart so that kUnits stays sorted by
// kind without an entry that never converts anything.
constexpr Unit kDimensionlessUnit = {"-", K::kDimensionless, 1.0};

constexpr std::string_view kGreekMu = "\u03bc";
constexpr std::string_view kMicroSign = "\u00b5";

std::string Join(bool (*keep)(const Unit&, K), K kind) {
  std::string out;
  auto add = [&out](const Unit& u) {
    if (!out.empty()) out += ", ";
    out += u.name;
  };
  for (const Unit& u : kUnits) {
    if (keep(u, kind)) add(u);
  }
  if (keep(kDimensionlessUnit, kind)) add(kDimensionlessUnit);
  return out;
}

}  // namespace

std::string_view QuantityName(QuantityKind kind) {
  // In the order of QuantityKind.
  constexpr std::array<std::string_view, 7> kNames = {
      "time",    "length", "velocity",     "pressure",
      "voltage", "force",  "dimensionless"};
  static_assert(static_cast<std::size_t>(K::kDimensionless) + 1 ==
                kNames.size());
  return internal::EnumName(kind, kNames, "unknown");
}

std::span<const Unit> UnitTable() { return kUnits; }

const Unit* FindUnit(std::string_view name) {
  std::string normalized;
  if (name.starts_with(kGreekMu)) {
    normalized = std::string(kMicroSign);
    normalized += name.substr(kGreekMu.size());
    name = normalized;
  }
  if (name == kDimensionlessUnit.name) return &kDimensionlessUnit;
  for (const Unit& u : kUnits) {
    if (u.name == name) return &u;
  }
  return nullptr;
}

const Unit& ParseUnit(std::string_view name) {
  const Unit* unit = FindUnit(name);
  if (unit == nullptr) {
    throw std::invalid_argument("unknown unit '" + std::string(name) +
                                "' (known: " + KnownUnits() + ")");
  }
  return *unit;
}

const Unit& ParseUnit(std::string_view name, QuantityKind kind) {
  const Unit* unit = FindUnit(name);
  const std::string quantity(QuantityName(kind));
  if (unit == nullptr) {
    throw std::invalid_argument("unknown " + quantity + " unit '" +
                                std::string(name) +
                                "' (known: " + KnownUnits(kind) + ")");
  }
  if (unit->kind != kind) {
    throw std::invalid_argument("unit '" + std::string(name) + "' is a " +
                                std::string(QuantityName(unit->kind)) +
                                " unit, not a " + quantity + " unit (known " +
                                quantity + " units: " + KnownUnits(kind) + ")");
  }
  return *unit;
}

const Unit& SiUnit(QuantityKind kind) {
  for (const Unit& u : kUnits) {
    if (u.kind == kind) return u;
  }
  return kDimensionlessUnit;
}

std::string KnownUnits(QuantityKind kind) {
  return Join([](const Unit& u, K k) { return u.kind == k; }, kind);
}

std::string KnownUnits() {
  return Join([](const Unit&, K) { return true; }, K::kDimensionless);
}

}  // namespace hsd
