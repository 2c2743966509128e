#include "hsd/model/internal/toml_util.h"

#include <algorithm>
#include <array>
#include <limits>

#include "hsd/model/internal/text.h"
#include "hsd/model/param_file.h"
#include "hsd/model/parameters.h"

namespace hsd::internal {

std::string TypeName(toml::node_type t) {
  // In the order of toml::node_type, none first.
  constexpr std::array<std::string_view, 10> kNames = {
      "nothing",    "a table",    "an array",
      "a string",   "an integer", "a floating-point number",
      "a boolean",  "a date",     "a time",
      "a date-time"};
  static_assert(static_cast<std::size_t>(toml::node_type::date_time) + 1 ==
                kNames.size());
  return std::string(EnumName(t, kNames, kNames[0]));
}

toml::table ParseTomlFile(std::string_view text, const std::string& file) {
  try {
    return toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    throw ParamFileError(file, static_cast<int>(e.source().begin.line),
                         static_cast<int>(e.source().begin.column), "",
                         std::string(e.description()));
  }
}

int LineOf(const toml::node& node) {
  return static_cast<int>(node.source().begin.line);
}

bool AsNumber(const toml::node& node, double* value) {
  if (const auto* i = node.as_integer()) {
    *value = static_cast<double>(i->get());
    return true;
  }
  if (const auto* f = node.as_floating_point()) {
    *value = f->get();
    return true;
  }
  return false;
}

}  // namespace hsd::internal
