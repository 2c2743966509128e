// The channels a log can hold and the mapping of file columns and units to
// them (--column CHANNEL=COLUMN[:UNIT]).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hsd/model/internal/text.h"
#include "hsd/model/log.h"
#include "log_internal.h"

namespace hsd {
namespace {

using internal::logs::Quoted;

using K = QuantityKind;

constexpr std::array<ChannelSpec, kNumChannels> kChannels = {{
    {Channel::kT, "t", K::kTime, "time"},
    {Channel::kU, "u", K::kVoltage, "coil voltage"},
    {Channel::kXp, "x_p", K::kLength, "piston position"},
    {Channel::kP1, "p1", K::kPressure, "cap-side pressure"},
    {Channel::kP2, "p2", K::kPressure, "rod-side pressure"},
    {Channel::kXs, "x_s", K::kLength, "spool displacement"},
    {Channel::kVp, "v_p", K::kVelocity, "piston velocity"},
    {Channel::kXref, "x_ref", K::kLength, "position reference"},
    {Channel::kForce, "force", K::kForce, "external load force"},
    {Channel::kPs, "p_s", K::kPressure, "supply pressure at the valve"},
}};

constexpr std::string_view kMappingSyntax =
    "expected CHANNEL=COLUMN[:UNIT] or CHANNEL=:UNIT, e.g. x_p=pos:mm";

// The units a mapping states with modifiers; their factors come from them.
// Static, as Unit names are views.
constexpr std::string_view kPercent = "%";
constexpr std::string_view kMilliampere = "mA";

std::string KnownChannels() {
  std::string out;
  for (const ChannelSpec& s : kChannels) {
    if (!out.empty()) out += ", ";
    out += s.name;
  }
  return out;
}

std::string_view Trim(std::string_view s) {
  const auto space = [](char c) { return c == ' ' || c == '\t'; };
  while (!s.empty() && space(s.front())) s.remove_prefix(1);
  while (!s.empty() && space(s.back())) s.remove_suffix(1);
  return s;
}

}  // namespace

namespace internal::logs {

// The candidate closest to name, or "" when none is close enough to be a
// plausible typo. A candidate that starts with the name followed by a
// non-name character ("x_p [mm]" for "x_p") counts as close too.
std::string Closest(std::string_view name,
                    std::span<const std::string_view> candidates) {
  // One-letter names ("t", "u") are a typo away from any one-letter column.
  const std::size_t limit =
      name.size() < 2 ? 0 : std::max<std::size_t>(1, name.size() / 3);
  const auto distance = [limit](std::string_view n, std::string_view c) {
    if (c.size() > n.size() &&
        internal::EditDistance(c.substr(0, n.size()), n) == 0 &&
        !std::isalnum(static_cast<unsigned char>(c[n.size()])) &&
        c[n.size()] != '_') {
      return std::size_t{0};
    }
    if (c.size() > n.size() + limit || n.size() > c.size() + limit) {
      // Out of reach; also keeps the distance cheap for huge header fields.
      return std::numeric_limits<std::size_t>::max();
    }
    return internal::EditDistance(n, c);
  };
  return internal::ClosestName(name, candidates, limit, distance);
}

}  // namespace internal::logs

std::span<const ChannelSpec> ChannelTable() { return kChannels; }

const ChannelSpec& Spec(Channel c) { return kChannels[Index(c)]; }

std::optional<Channel> FindChannel(std::string_view name) {
  for (const ChannelSpec& s : kChannels) {
    if (s.name == name) return s.id;
  }
  return std::nullopt;
}

namespace {

// The modifiers of a mapping, "offset=X,scale=Y,...".
struct Modifiers {
  double offset = 0, scale = 1;
  double full_scale = NAN, min = NAN, max = NAN;
};

Modifiers ParseModifiers(std::string_view text, const std::string& where) {
  Modifiers m;
  while (!text.empty()) {
    const std::size_t comma = text.find(',');
    const std::string_view item = Trim(text.substr(0, comma));
    text = comma == std::string_view::npos ? std::string_view()
                                           : text.substr(comma + 1);
    const std::size_t eq = item.find('=');
    const std::string_view key = Trim(item.substr(0, eq));
    double value = 0;
    const std::string_view number = eq == std::string_view::npos
                                        ? std::string_view()
                                        : Trim(item.substr(eq + 1));
    if (eq == std::string_view::npos ||
        internal::logs::ParseNumber(number, false, &value) !=
            internal::logs::Field::kNumber) {
      throw std::invalid_argument(
          where + "modifier " + Quoted(item) +
          " is not NAME=NUMBER (offset, scale, full_scale, min, max)");
    }
    double* slot = key == "offset"       ? &m.offset
                   : key == "scale"      ? &m.scale
                   : key == "full_scale" ? &m.full_scale
                   : key == "min"        ? &m.min
                   : key == "max"        ? &m.max
                                         : nullptr;
    if (slot == nullptr) {
      throw std::invalid_argument(where + "unknown modifier " + Quoted(key) +
                                  " (known: offset, scale, full_scale, min, "
                                  "max)");
    }
    *slot = value;
  }
  return m;
}

}  // namespace

ColumnMap::ColumnMap() {
  for (const ChannelSpec& s : kChannels) {
    Entry& e = entries_[Index(s.id)];
    e.column = std::string(s.name);
    e.unit = SiUnit(s.kind);
  }
}

void ColumnMap::Add(std::string_view mapping) {
  const std::string where = "column mapping " + Quoted(mapping) + ": ";
  const std::size_t eq = mapping.find('=');
  if (eq == std::string_view::npos) {
    throw std::invalid_argument(where + "no '=' (" +
                                std::string(kMappingSyntax) + ")");
  }
  const std::string_view name = Trim(mapping.substr(0, eq));
  if (name.empty()) {
    throw std::invalid_argument(where + "no channel before '=' (" +
                                std::string(kMappingSyntax) + ")");
  }
  const std::optional<Channel> channel = FindChannel(name);
  if (!channel) {
    std::vector<std::string_view> known;
    for (const ChannelSpec& s : kChannels) known.push_back(s.name);
    const std::string hint = internal::logs::Closest(name, known);
    throw std::invalid_argument(where + "unknown channel " + Quoted(name) +
                                internal::DidYouMean(hint) +
                                "; known channels: " + KnownChannels());
  }
  const ChannelSpec& spec = Spec(*channel);
  Entry& entry = entries_[Index(*channel)];
  if (!entry.mapping.empty()) {
    throw std::invalid_argument(where + "channel '" + std::string(spec.name) +
                                "' is already mapped by " +
                                Quoted(entry.mapping));
  }

  std::string_view rest = mapping.substr(eq + 1);
  std::string_view modifiers;
  bool has_modifiers = false;
  if (const std::size_t last = rest.rfind(':');
      last != std::string_view::npos &&
      rest.substr(last + 1).find('=') != std::string_view::npos &&
      rest.substr(0, last).find(':') != std::string_view::npos) {
    modifiers = rest.substr(last + 1);
    rest = rest.substr(0, last);
    has_modifiers = true;
  }
  const std::size_t colon = rest.rfind(':');
  const std::string_view column = Trim(rest.substr(0, colon));
  const bool has_unit = colon != std::string_view::npos;
  if (column.empty() && !has_unit) {
    throw std::invalid_argument(where + "empty column name (" +
                                std::string(kMappingSyntax) + ")");
  }
  Unit unit_value = entry.unit;
  const Unit* unit = &unit_value;
  const Modifiers mods = ParseModifiers(modifiers, where);
  std::string_view unit_name;
  if (has_unit) unit_name = Trim(rest.substr(colon + 1));
  const bool percent = unit_name == kPercent;
  const bool current = unit_name == kMilliampere;
  if (percent || current) {
    if (current && spec.kind != K::kVoltage) {
      throw std::invalid_argument(where +
                                  "unit 'mA' (a valve current) is "
                                  "for channel 'u' only");
    }
    if (!(std::isfinite(mods.full_scale) && mods.full_scale != 0)) {
      throw std::invalid_argument(
          where + "unit " + Quoted(unit_name) + " needs full_scale=Z, " +
          (percent ? "the channel's value at 100 % in SI units, e.g. "
                     "x_p=pos:%:full_scale=0.2"
                   : "the voltage at the ends of the current range, e.g. "
                     "u=I:mA:min=4,max=20,full_scale=10"));
    }
    if (percent) {
      unit_value = {kPercent, spec.kind, mods.full_scale / 100};
    } else {
      if (!(std::isfinite(mods.min) && std::isfinite(mods.max) &&
            mods.max > mods.min)) {
        throw std::invalid_argument(
            where +
            "unit 'mA' needs min=A,max=B with A < B, the current "
            "range in mA, e.g. u=I:mA:min=4,max=20,full_scale=10");
      }
      // The range's middle is 0 V, its ends -Z and +Z.
      const double to_si = 2 * mods.full_scale / (mods.max - mods.min);
      unit_value = {kMilliampere, K::kVoltage, to_si,
                    -0.5 * (mods.min + mods.max) * to_si};
    }
  } else if (has_modifiers &&
             (std::isfinite(mods.full_scale) || std::isfinite(mods.min) ||
              std::isfinite(mods.max))) {
    throw std::invalid_argument(where +
                                "full_scale, min and max apply to the "
                                "units '%' and 'mA' only");
  } else if (has_unit) {
    if (unit_name.empty()) {
      throw std::invalid_argument(where + "empty unit after ':' (" +
                                  std::string(kMappingSyntax) + ")");
    }
    const std::string quantity(QuantityName(spec.kind));
    unit = FindUnit(unit_name);
    if (unit == nullptr) {
      throw std::invalid_argument(where + "unknown " + quantity + " unit " +
                                  Quoted(unit_name) +
                                  " (known: " + KnownUnits(spec.kind) + ")");
    }
    if (unit->kind != spec.kind) {
      throw std::invalid_argument(
          where + "unit " + Quoted(unit_name) + " is a " +
          std::string(QuantityName(unit->kind)) + " unit, but channel '" +
          std::string(spec.name) + "' is a " + quantity + " (known " +
          quantity + " units: " + KnownUnits(spec.kind) + ")");
    }
  }
  if (!column.empty()) {
    for (int i = 0; i < kNumChannels; ++i) {
      const Entry& other = entries_[i];
      if (other.column_given && other.column == column) {
        throw std::invalid_argument(where + "column " + Quoted(column) +
                                    " is already mapped to channel '" +
                                    std::string(kChannels[i].name) + "' by " +
                                    Quoted(other.mapping));
      }
    }
    entry.column = std::string(column);
    entry.column_given = true;
  }
  if (!(std::isfinite(mods.scale) && mods.scale != 0) ||
      !std::isfinite(mods.offset)) {
    throw std::invalid_argument(where +
                                "scale must be a nonzero number and "
                                "offset a number");
  }
  entry.unit = *unit;
  entry.unit_given = has_unit;
  entry.scale = mods.scale;
  entry.offset = mods.offset;
  entry.mapping = std::string(mapping);
}

ColumnMap ColumnMap::Parse(std::span<const std::string> mappings) {
  ColumnMap map;
  for (const std::string& m : mappings) map.Add(m);
  return map;
}

std::optional<Channel> ColumnMap::ShadowedBy(Channel c) const {
  const Entry& entry = entries_[Index(c)];
  if (entry.column_given) return std::nullopt;
  for (int i = 0; i < kNumChannels; ++i) {
    if (entries_[i].column_given && entries_[i].column == entry.column) {
      return Channel(i);
    }
  }
  return std::nullopt;
}

}  // namespace hsd
