// Pieces shared by the TOML readers of model/ (parameter files) and
// controller/ (req.toml, gains.toml). Internal: not part of the model's
// API, and only for code that links toml++ itself; the public headers stay
// free of toml++.
#ifndef HSD_MODEL_INTERNAL_TOML_UTIL_H_
#define HSD_MODEL_INTERNAL_TOML_UTIL_H_

#include <toml++/toml.h>

#include <string>
#include <string_view>
#include <vector>

#include "hsd/model/internal/text.h"

namespace hsd::internal {

// "a string", "an array", ... for "must be a number, not a string".
std::string TypeName(toml::node_type type);

// The parsed text; a syntax error throws ParamFileError naming file, line
// and column, as every reader reports it.
toml::table ParseTomlFile(std::string_view text, const std::string& file);

// 1-based line of a node, 0 when toml++ does not know it.
int LineOf(const toml::node& node);

// The number of an integer or floating-point node; false otherwise.
bool AsNumber(const toml::node& node, double* value);

}  // namespace hsd::internal

#endif  // HSD_MODEL_INTERNAL_TOML_UTIL_H_
