// Text helpers shared by the readers and messages of every library and the
// CLI: the edit distance and closest-name rule behind every "did you mean",
// the two number formats of messages, and whole-file reading. Internal: not
// part of the model's API.
#ifndef HSD_MODEL_INTERNAL_TEXT_H_
#define HSD_MODEL_INTERNAL_TEXT_H_

#include <array>
#include <cstddef>
#include <functional>
#include <initializer_list>
#include <span>
#include <string>
#include <string_view>

namespace hsd::internal {

// Optimal string alignment distance (Levenshtein plus adjacent
// transpositions), ignoring ASCII case: "stpe" is one edit from "step", "P1"
// none from "p1".
std::size_t EditDistance(std::string_view a, std::string_view b);

// How many edits still read as a typo of name: max(2, |name| / 3).
std::size_t TypoLimit(std::string_view name);

// The candidate nearest to name, at most max_edits away, the first of equals;
// "" when none is that close. distance defaults to EditDistance; a reader
// with its own notion of "close" (a key without its section, a column name
// with a unit suffix) passes its own.
using NameDistance =
    std::function<std::size_t(std::string_view name, std::string_view c)>;
std::string ClosestName(std::string_view name,
                        std::span<const std::string_view> candidates,
                        std::size_t max_edits,
                        const NameDistance& distance = nullptr);
// The same within TypoLimit(name).
std::string ClosestName(std::string_view name,
                        std::span<const std::string_view> candidates);
std::string ClosestName(std::string_view name,
                        std::initializer_list<std::string_view> candidates);

// " (did you mean 'hint'?)", or "" for an empty hint.
std::string DidYouMean(std::string_view hint);

// The two number formats of messages (printf "%g"): six significant digits
// for values a user reads (limits, settings, figures), nine where values
// that differ in the sixth digit must still be told apart (the time of a
// solver failure, a state at a root).
std::string Sig6(double v);
std::string Sig9(double v);

// The name of e, an enumerator of an enum numbered 0, 1, ... in the order
// of names; out_of_range for a value outside names.
template <typename E, std::size_t N>
constexpr std::string_view EnumName(
    E e, const std::array<std::string_view, N>& names,
    std::string_view out_of_range) {
  const auto i = static_cast<std::size_t>(e);
  return i < N ? names[i] : out_of_range;
}

// The bytes of a file. kind names it in the error ("parameter" gives
// "cannot open parameter file: No such file or directory"); a folder or a
// failed read gives "cannot read parameter file: Is a directory". Throws
// ParamFileError naming path.
std::string ReadFileText(const std::string& path, std::string_view kind);

}  // namespace hsd::internal

#endif  // HSD_MODEL_INTERNAL_TEXT_H_
