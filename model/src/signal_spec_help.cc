// The --help text of the signal specs, generated from kSignalTable.
#include <algorithm>
#include <string>
#include <string_view>

#include "signal_spec_internal.h"

namespace hsd {
namespace internal::spec {
namespace {

// Greedy word wrap of text into lines of at most width characters, each
// starting with indent.
std::string Wrap(std::string_view text, std::size_t width,
                 std::string_view indent) {
  std::string out;
  std::string line(indent);
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find(' ', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view word = text.substr(pos, end - pos);
    if (line.size() > indent.size() && line.size() + 1 + word.size() > width) {
      out += line + "\n";
      line = std::string(indent);
    }
    if (line.size() > indent.size()) line += ' ';
    line += word;
    pos = end + 1;
  }
  if (line.size() > indent.size()) out += line + "\n";
  return out;
}

std::string Pad(std::string s, std::size_t width) {
  if (s.size() < width) s.append(width - s.size(), ' ');
  return s;
}

}  // namespace

std::string HelpText() {
  constexpr std::size_t kWidth = 79;
  std::string out = Wrap(
      "Test signals: NAME or NAME:key=value,key=value,... for example "
      "sine:amplitude=1.5,frequency=2. Values are plain numbers in SI units; "
      "V|m is the unit of the signal itself (V for a coil voltage, m for a "
      "position reference, N for a load force) and a..b an integer from a "
      "to b. Keys not given take their defaults; times count from the start "
      "of the run, whose duration the chirp and the multisine use.",
      kWidth, "");
  out += "\n" + Wrap(
                    "Sequences: SPEC for SECONDS then SPEC for SECONDS then "
                    "SPEC, for example \"p2p:from=0.05,to=0.1 for 2 then "
                    "hold for 3 then aprbs:low=0.06,high=0.14\". Each segment "
                    "runs on its own clock from 0 over its own length; only "
                    "the last may leave out 'for' and then runs to the end of "
                    "the run. Keys that say 'in a sequence' default to the "
                    "value the previous segment ended with.",
                    kWidth, "");
  // Integer keys are shown as a..b, which is shorter than "[a, b], integer"
  // and leaves room for the meaning.
  const auto range = [](const KeyDoc& k) {
    return k.kind == kInt ? FormatNumber(k.min) + ".." + FormatNumber(k.max)
                          : RangeText(k);
  };
  // One column layout for all signals, so the blocks line up.
  std::size_t key_w = 3, default_w = 7, unit_w = 4, range_w = 5;
  for (const SignalDoc& doc : kSignalTable) {
    for (std::size_t i = 0; i < KeyCount(doc); ++i) {
      const KeyDoc& k = doc.keys[i];
      key_w = std::max(key_w, k.key.size());
      default_w = std::max(default_w, FormatNumber(k.default_value).size());
      unit_w = std::max(unit_w, k.unit.size());
      range_w = std::max(range_w, range(k).size());
    }
  }
  const auto row = [&](const std::string& key, const std::string& def,
                       const std::string& unit, const std::string& rng) {
    return "  " + Pad(key, key_w) + "  " + Pad(def, default_w) + "  " +
           Pad(unit, unit_w) + "  " + Pad(rng, range_w) + "  ";
  };
  const std::string hanging(row("", "", "", "").size(), ' ');
  for (const SignalDoc& doc : kSignalTable) {
    out += "\n" + Wrap(std::string(doc.name) + ": " + std::string(doc.summary),
                       kWidth, "");
    out += row("key", "default", "unit", "range") + "meaning\n";
    for (std::size_t i = 0; i < KeyCount(doc); ++i) {
      const KeyDoc& k = doc.keys[i];
      // The meaning wraps under itself; the first line replaces the
      // indent by the columns.
      const std::string meaning = Wrap(k.meaning, kWidth, hanging);
      out += row(std::string(k.key), FormatNumber(k.default_value),
                 std::string(k.unit), range(k)) +
             (meaning.empty() ? "\n" : meaning.substr(hanging.size()));
    }
  }
  return out;
}

}  // namespace internal::spec

std::string SignalSpecHelp() { return internal::spec::HelpText(); }

}  // namespace hsd
