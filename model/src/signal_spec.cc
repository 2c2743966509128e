// The grammar of the signal specs: "NAME:key=value,..." items checked
// against kSignalTable, every error naming the spec, the signal and the
// key, and sequences "SPEC for SECONDS then SPEC" split, parsed segment by
// segment and joined into one signal.
#include "hsd/model/signal_spec.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "hsd/model/input_error.h"
#include "hsd/model/internal/text.h"
#include "signal_spec_internal.h"

namespace hsd {
namespace internal::spec {

// Shortest text that reads back as the same double; whole numbers in full
// ("10000000", not "1e+07"), as people write counts and limits.
std::string FormatNumber(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  if (v == std::floor(v) && std::abs(v) < 1e15) {
    return std::to_string(static_cast<std::int64_t>(v));
  }
  std::array<char, 32> buf;
  const auto result = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), result.ptr);
}

std::string Prefix(std::string_view spec) {
  return "signal spec '" + std::string(spec) + "': ";
}

namespace {

// The longest list a list key takes ("steps:times=..."); more would be a
// file, not a spec.
constexpr std::size_t kMaxListItems = 10000;
// A sequence may not have more segments than this.
constexpr std::size_t kMaxSegments = 1000;

std::string_view Trim(std::string_view s) {
  constexpr std::string_view kSpace = " \t\n\r\f\v";
  const std::size_t first = s.find_first_not_of(kSpace);
  if (first == std::string_view::npos) return {};
  const std::size_t last = s.find_last_not_of(kSpace);
  return s.substr(first, last - first + 1);
}

// A whole finite number in C locale syntax; std::from_chars does not
// depend on the locale, which would otherwise turn "1.5" into an error
// under a decimal-comma locale.
bool ParseNumber(std::string_view text, double* value) {
  // from_chars rejects a leading '+', which people write.
  if (text.size() > 1 && text[0] == '+' && text[1] != '+' && text[1] != '-') {
    text.remove_prefix(1);
  }
  if (text.empty()) return false;
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, *value);
  return result.ec == std::errc() && result.ptr == end && std::isfinite(*value);
}

// The known name the user probably meant, or "" when none is close: the
// only name that starts with what was given (an abbreviation), else the
// nearest name within max(2, length / 3) edits. Case is ignored.
std::string Suggest(std::string_view given,
                    const std::vector<std::string_view>& known) {
  std::string lower(given);
  for (char& c : lower) {
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  std::vector<std::string_view> prefixed;
  for (std::string_view name : known) {
    if (!lower.empty() && name.starts_with(lower)) prefixed.push_back(name);
  }
  if (prefixed.size() == 1) return std::string(prefixed.front());
  return internal::ClosestName(lower, known);
}

std::string Join(const std::vector<std::string_view>& names) {
  std::string out;
  for (std::string_view name : names) {
    if (!out.empty()) out += ", ";
    out += name;
  }
  return out;
}

// The value text of key k, a finite number in its range (and whole for an
// integer key); the messages start with subject ("key 'f0' of signal
// 'chirp' is ").
double ParseValue(const BuildInput& in, const KeyDoc& k,
                  const std::string& subject, std::string_view text) {
  double value = 0;
  if (!ParseNumber(text, &value)) {
    in.Fail(subject + "'" + std::string(text) + "', not a finite number");
  }
  if (!InRange(k, value)) {
    in.Fail(subject + std::string(text) + ", outside its allowed range " +
            RangeText(k) + " [" + std::string(k.unit) + "]");
  }
  if (k.kind == kInt && value != std::floor(value)) {
    in.Fail(subject + std::string(text) + ", not an integer");
  }
  return value;
}

// The items of a list value "1;2.5;3", each a finite number in the key's
// range.
std::vector<double> ParseList(const BuildInput& in, const KeyDoc& k,
                              const std::string& what, std::string_view text) {
  std::vector<double> items;
  std::string_view rest = text;
  while (true) {
    const std::size_t semicolon = rest.find(';');
    const std::string_view item = Trim(rest.substr(0, semicolon));
    if (item.empty()) {
      in.Fail(what + " has an empty item in '" + std::string(text) +
              "' (items are separated by ';')");
    }
    const double value = ParseValue(in, k, what + " has item ", item);
    if (items.size() == kMaxListItems) {
      in.Fail(what + " has more than " + std::to_string(kMaxListItems) +
              " items");
    }
    items.push_back(value);
    if (semicolon == std::string_view::npos) break;
    rest = rest.substr(semicolon + 1);
  }
  return items;
}

std::unique_ptr<SpecSignal> ParseOne(std::string_view spec,
                                     const SignalContext& context,
                                     Budget* budget) {
  spec = Trim(spec);
  const std::size_t colon = spec.find(':');
  const std::string_view name = Trim(spec.substr(0, colon));
  if (name.empty()) {
    throw InputError(Prefix(spec) +
                     "no signal name; known signals: " + Join(SignalNames()));
  }
  const SignalDoc* doc = nullptr;
  for (const SignalDoc& d : kSignalTable) {
    if (d.name == name) doc = &d;
  }
  if (doc == nullptr) {
    std::string msg =
        Prefix(spec) + "unknown signal '" + std::string(name) + "'";
    const std::string hint = Suggest(name, SignalNames());
    if (!hint.empty()) msg += " (did you mean '" + hint + "'?)";
    throw InputError(msg + "; known signals: " + Join(SignalNames()));
  }
  const std::string signal = "signal '" + std::string(doc->name) + "'";

  BuildInput in(spec, *doc, context, budget);
  if (!(context.duration > 0) || !std::isfinite(context.duration)) {
    in.Fail("the run duration must be positive and finite, got " +
            FormatNumber(context.duration) + " s");
  }
  if (colon != std::string_view::npos) {
    std::array<bool, kMaxKeys> given{};
    std::string_view rest = spec.substr(colon + 1);
    while (true) {
      const std::size_t comma = rest.find(',');
      const std::string_view item = Trim(rest.substr(0, comma));
      if (item.empty()) {
        in.Fail(signal + " has an empty item (a stray ',' or ':')");
      }
      const std::size_t equals = item.find('=');
      const std::string_view key =
          Trim(item.substr(0, std::min(equals, item.size())));
      if (equals == std::string_view::npos || key.empty()) {
        in.Fail("item '" + std::string(item) + "' of " + signal +
                " is not key=value");
      }
      std::size_t index = 0;
      while (index < KeyCount(*doc) && doc->keys[index].key != key) ++index;
      if (index == KeyCount(*doc)) {
        std::string msg = signal + " has no key '" + std::string(key) + "'";
        const std::string hint = Suggest(key, KeyNames(*doc));
        if (!hint.empty()) msg += " (did you mean '" + hint + "'?)";
        in.Fail(msg + "; its keys: " + Join(KeyNames(*doc)));
      }
      const KeyDoc& k = doc->keys[index];
      const std::string what = "key '" + std::string(key) + "' of " + signal;
      if (given[index]) in.Fail(what + " is given twice");
      given[index] = true;
      const std::string_view text = Trim(item.substr(equals + 1));
      if (k.kind == kList) {
        in.SetList(index, ParseList(in, k, what, text));
      } else {
        in.Set(index, ParseValue(in, k, what + " is ", text));
      }
      if (comma == std::string_view::npos) break;
      rest = rest.substr(comma + 1);
    }
  }
  return doc->build(in);
}

// Offsets of the whole-word occurrences of word in s (bounded by
// whitespace or the ends of s). No signal name, key or number can be such
// a word, so "then" and "for" are unambiguous.
std::vector<std::size_t> FindWord(std::string_view s, std::string_view word) {
  const auto space = [](char c) {
    return std::isspace(static_cast<unsigned char>(c)) != 0;
  };
  std::vector<std::size_t> found;
  for (std::size_t pos = s.find(word); pos != std::string_view::npos;
       pos = s.find(word, pos + 1)) {
    const std::size_t end = pos + word.size();
    if ((pos == 0 || space(s[pos - 1])) && (end == s.size() || space(s[end]))) {
      found.push_back(pos);
    }
  }
  return found;
}

bool IsSequence(std::string_view spec) {
  return !FindWord(spec, "then").empty() || !FindWord(spec, "for").empty();
}

struct Segment {
  std::string_view text;  // the segment's own spec
  double length = 0;      // [s], when has_length
  bool has_length = false;
};

// Splits "SPEC for T then SPEC ..." into its segments; every segment but
// the last must have a length.
std::vector<Segment> SplitSequence(std::string_view spec) {
  const auto fail = [spec](const std::string& what) {
    throw InputError(Prefix(spec) + what);
  };
  std::vector<std::string_view> parts;
  std::size_t from = 0;
  for (std::size_t pos : FindWord(spec, "then")) {
    parts.push_back(spec.substr(from, pos - from));
    from = pos + 4;
  }
  parts.push_back(spec.substr(from));
  if (parts.size() > kMaxSegments) {
    fail("more than " + std::to_string(kMaxSegments) + " segments");
  }
  std::vector<Segment> segments;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const std::string name = "segment " + std::to_string(k + 1);
    const std::string_view part = Trim(parts[k]);
    if (part.empty()) fail(name + " is empty (a stray 'then')");
    const std::vector<std::size_t> fors = FindWord(part, "for");
    Segment seg;
    seg.text = part;
    if (fors.size() > 1) {
      fail(name + " '" + std::string(part) + "' has more than one 'for'");
    }
    if (fors.size() == 1) {
      seg.text = Trim(part.substr(0, fors[0]));
      const std::string_view length = Trim(part.substr(fors[0] + 3));
      if (seg.text.empty()) fail(name + " has no signal before 'for'");
      if (!ParseNumber(length, &seg.length) || !(seg.length > 0)) {
        fail(name + " '" + std::string(part) + "': the length after 'for' " +
             "is '" + std::string(length) + "', not a positive number of s");
      }
      seg.has_length = true;
    } else if (k + 1 < parts.size()) {
      fail(name + " '" + std::string(part) +
           "' needs 'for SECONDS' (only the last segment may run to the end "
           "of the run)");
    }
    segments.push_back(seg);
  }
  return segments;
}

std::unique_ptr<SpecSignal> ParseSequence(std::string_view spec,
                                          const SignalContext& context) {
  const auto fail = [spec](const std::string& what) {
    throw InputError(Prefix(spec) + what);
  };
  const double duration = context.duration;
  if (!(duration > 0) || !std::isfinite(duration)) {
    fail("the run duration must be positive and finite, got " +
         FormatNumber(duration) + " s");
  }
  const std::vector<Segment> segments = SplitSequence(spec);
  const std::size_t n = segments.size();
  std::vector<double> starts(n, 0.0);
  for (std::size_t k = 1; k < n; ++k) {
    starts[k] = starts[k - 1] + segments[k - 1].length;
  }
  const double last_start = starts[n - 1];
  if (!(last_start < duration)) {
    fail("the segments before the last end at " + FormatNumber(last_start) +
         " s, not before the end of the run at " + FormatNumber(duration) +
         " s");
  }
  if (segments[n - 1].has_length) {
    const double total = last_start + segments[n - 1].length;
    if (std::abs(total - duration) > 1e-9 * duration) {
      fail("the segments last " + FormatNumber(total) +
           " s but the run lasts " + FormatNumber(duration) +
           " s (leave out the last 'for' to let the last segment run to the "
           "end)");
    }
  }

  // Each segment is parsed on its own clock and its breakpoints, bounds
  // and holds taken over at once, so that the budget of breakpoints and
  // work a spec has is shared by its segments and an over-long sequence
  // fails at the segment that exceeds it. local[k] are segment k's breaks
  // on its own clock (the last one's up to the end of the run, as a single
  // signal lists them), global[k] the same shifted by its start, with the
  // very arithmetic Value() uses.
  Budget budget;
  std::vector<std::shared_ptr<const SpecSignal>> parts;
  std::vector<std::vector<double>> local(n), global(n);
  std::vector<double> breaks;
  double min = kInf, max = -kInf;
  std::vector<TimeInterval> holds;
  double previous = context.previous_value;
  for (std::size_t k = 0; k < n; ++k) {
    const bool last = k + 1 == n;
    const double length = last ? duration - last_start : segments[k].length;
    SignalContext clock;
    clock.duration = length;
    clock.previous_value = previous;
    try {
      parts.push_back(ParseOne(segments[k].text, clock, &budget));
    } catch (const std::invalid_argument& e) {
      fail("segment " + std::to_string(k + 1) + ": " + e.what());
    }
    const SpecSignal& part = *parts.back();
    previous = part.LeftValue(length);
    for (double b = part.NextBreak(-kInf);
         std::isfinite(b) && (last ? b <= length : b < length);
         b = part.NextBreak(b)) {
      local[k].push_back(b);
      global[k].push_back(starts[k] + b);
    }
    if (k > 0) breaks.push_back(starts[k]);
    breaks.insert(breaks.end(), global[k].begin(), global[k].end());
    budget.breaks = kMaxBreaks - static_cast<double>(breaks.size());
    if (budget.breaks < 0) {
      fail("the segments would have more than " + FormatNumber(kMaxBreaks) +
           " breakpoints");
    }
    min = std::min(min, part.Min());
    max = std::max(max, part.Max());
    const double end = last ? kInf : starts[k + 1];
    for (const TimeInterval& h : part.holds()) {
      const double begin = std::max(starts[k], starts[k] + h.begin);
      const double finish = std::min(end, starts[k] + h.end);
      if (!(begin < finish)) continue;
      if (!holds.empty() && holds.back().end == begin) {
        holds.back().end = finish;
      } else {
        holds.push_back({begin, finish});
      }
    }
  }
  std::sort(breaks.begin(), breaks.end());
  breaks.erase(std::unique(breaks.begin(), breaks.end()), breaks.end());
  auto value = [parts = std::move(parts), starts = std::move(starts),
                local = std::move(local),
                global = std::move(global)](double t) {
    const auto after = std::upper_bound(starts.begin(), starts.end(), t);
    const std::size_t k =
        after == starts.begin()
            ? 0
            : static_cast<std::size_t>(after - starts.begin()) - 1;
    // t - starts[k] may round across one of the segment's breaks; clamping
    // it between the neighbouring breaks makes the value change exactly at
    // the global breakpoints.
    double tau = t - starts[k];
    const std::vector<double>& g = global[k];
    const auto i = static_cast<std::size_t>(
        std::upper_bound(g.begin(), g.end(), t) - g.begin());
    if (i > 0) tau = std::max(tau, local[k][i - 1]);
    if (i < g.size()) tau = std::min(tau, std::nextafter(local[k][i], -kInf));
    return parts[k]->Value(tau);
  };
  return std::make_unique<SpecSignal>(
      "sequence", FunctionSignal(std::move(value), std::move(breaks)), min, max,
      std::move(holds));
}

}  // namespace
}  // namespace internal::spec

double SpecSignal::Peak() const {
  return std::max(std::abs(min_), std::abs(max_));
}

std::unique_ptr<SpecSignal> ParseSignalSpec(std::string_view spec,
                                            const SignalContext& context) {
  spec = internal::spec::Trim(spec);
  if (internal::spec::IsSequence(spec))
    return internal::spec::ParseSequence(spec, context);
  internal::spec::Budget budget;
  return internal::spec::ParseOne(spec, context, &budget);
}

std::optional<double> SignalSpecLength(std::string_view spec) {
  spec = internal::spec::Trim(spec);
  if (!internal::spec::IsSequence(spec)) return std::nullopt;
  const std::vector<internal::spec::Segment> segments =
      internal::spec::SplitSequence(spec);
  if (!segments.back().has_length) return std::nullopt;
  double total = 0;
  for (const internal::spec::Segment& s : segments) total += s.length;
  return total;
}

bool SpecSignal::InHold(double t) const {
  const auto it = std::upper_bound(
      holds_.begin(), holds_.end(), t,
      [](double v, const TimeInterval& h) { return v < h.end; });
  return it != holds_.end() && it->begin <= t;
}

}  // namespace hsd
