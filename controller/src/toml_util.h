// Pieces shared by the TOML readers and writers of controller/ (req.toml,
// gains.toml). Internal: toml++ stays out of the public headers.
#ifndef HSD_CONTROLLER_SRC_TOML_UTIL_H_
#define HSD_CONTROLLER_SRC_TOML_UTIL_H_

#include <toml++/toml.h>

#include <string>
#include <string_view>
#include <vector>

namespace hsd::internal {

// The closest of candidates by edit distance, or "" when none is close
// (the same rule as SuggestKey: at most max(2, |name| / 3) edits).
std::string ClosestName(std::string_view name,
                        const std::vector<std::string_view>& candidates);

// "a string", "an array", ... for "must be a number, not a string".
std::string TypeName(toml::node_type type);

// 1-based line of a node, 0 when toml++ does not know it.
int LineOf(const toml::node& node);

// The number of an integer or floating-point node; false otherwise.
bool AsNumber(const toml::node& node, double* value);

}  // namespace hsd::internal

#endif  // HSD_CONTROLLER_SRC_TOML_UTIL_H_
