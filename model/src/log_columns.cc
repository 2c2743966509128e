// The channels a log can hold and the mapping of file columns and units to
// them (--column CHANNEL=COLUMN[:UNIT]).
#include <algorithm>
#include <cctype>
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
}};

constexpr std::string_view kMappingSyntax =
    "expected CHANNEL=COLUMN[:UNIT] or CHANNEL=:UNIT, e.g. x_p=pos:mm";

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

ColumnMap::ColumnMap() {
  for (const ChannelSpec& s : kChannels) {
    Entry& e = entries_[Index(s.id)];
    e.column = std::string(s.name);
    e.unit = &SiUnit(s.kind);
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

  const std::string_view rest = mapping.substr(eq + 1);
  const std::size_t colon = rest.rfind(':');
  const std::string_view column = Trim(rest.substr(0, colon));
  const bool has_unit = colon != std::string_view::npos;
  if (column.empty() && !has_unit) {
    throw std::invalid_argument(where + "empty column name (" +
                                std::string(kMappingSyntax) + ")");
  }
  const Unit* unit = entry.unit;
  if (has_unit) {
    const std::string_view unit_name = Trim(rest.substr(colon + 1));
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
  entry.unit = unit;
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
