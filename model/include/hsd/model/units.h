// Units of the quantities a rig log records, and their factors to SI. Rig
// software writes millimetres, bar and milliseconds; the toolkit computes in
// SI only, so every number read from a file passes through one of these
// factors exactly once, at the reader.
#ifndef HSD_MODEL_UNITS_H_
#define HSD_MODEL_UNITS_H_

#include <span>
#include <string>
#include <string_view>

namespace hsd {

// What a unit measures. A unit converts only within its kind, so "bar" can
// never be taken for a length.
enum class QuantityKind {
  kTime,
  kLength,
  kVelocity,
  kPressure,
  kVoltage,
  kForce,
  kDimensionless,
};

// "time", "length", ... for messages.
std::string_view QuantityName(QuantityKind kind);

struct Unit {
  std::string_view name = "-";  // as written in files and options, e.g. "mm"
  QuantityKind kind = QuantityKind::kDimensionless;
  double to_si = 1.0;  // SI value = file value * to_si + si_offset
  // Nonzero for an absolute pressure ("bar(a)"): the toolkit's pressures are
  // gauge, so one standard atmosphere is taken off [SI unit].
  double si_offset = 0.0;
};

// Every known unit, grouped by kind, the SI unit first in each group.
std::span<const Unit> UnitTable();

// nullptr when the name is unknown. Names are case-sensitive as in SI ("MPa"
// is not "mPa"); micro is written "u", the micro sign or the Greek mu.
const Unit* FindUnit(std::string_view name);

// Throws std::invalid_argument "unknown unit 'xx' (known: s, ms, ...)",
// listing every known unit.
const Unit& ParseUnit(std::string_view name);

// As ParseUnit(name), for a unit of a given kind. Throws
// std::invalid_argument "unknown length unit 'xx' (known: m, cm, ...)" for an
// unknown name and "unit 'bar' is a pressure unit, not a length unit (known
// length units: ...)" for a unit of another kind.
const Unit& ParseUnit(std::string_view name, QuantityKind kind);

// The SI unit of a kind ("m", "Pa", "-", ...).
const Unit& SiUnit(QuantityKind kind);

// "m, cm, mm, um, µm": the units of one kind, for messages.
std::string KnownUnits(QuantityKind kind);
// Every known unit, for messages.
std::string KnownUnits();

}  // namespace hsd

#endif  // HSD_MODEL_UNITS_H_
