#include "hsd/model/internal/toml_util.h"

#include <algorithm>
#include <limits>

#include "hsd/model/param_file.h"
#include "hsd/model/parameters.h"

namespace hsd::internal {

std::string TypeName(toml::node_type t) {
  switch (t) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a floating-point number";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    case toml::node_type::none:
      break;
  }
  return "nothing";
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
