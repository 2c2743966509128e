#include "cli_common.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <stdexcept>

#include "hsd/model/param_file.h"

namespace hsd::app {

void PrintError(std::string_view command, std::string_view message) {
  std::cerr << "hsd " << command << ": error: " << message << "\n";
}

void PrintWarning(std::string_view command, std::string_view message) {
  std::cerr << "hsd " << command << ": warning: " << message << "\n";
}

Parameters LoadParameters(const std::string& path,
                          const std::vector<std::string>& overrides) {
  Parameters p = path.empty() ? Parameters() : LoadParameterFile(path);
  for (const std::string& o : overrides) ApplyOverride(&p, o);
  std::string error;
  if (!p.IsValid(&error)) throw std::invalid_argument(error);
  return p;
}

std::string Figure(double v) {
  if (std::isnan(v)) return "n/a";
  if (std::isinf(v)) return v > 0 ? "not settled" : "-inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

LogReadOptions MakeLogReadOptions(const std::vector<std::string>& columns,
                                  const std::string& separator) {
  LogReadOptions lo;
  lo.columns = ColumnMap::Parse(columns);
  // "tab" because a tab is awkward to type in a shell, as hsd generate.
  const std::string sep =
      separator == "tab" || separator == "\\t" ? "\t" : separator;
  if (sep.size() > 1) {
    throw std::invalid_argument(
        "--separator takes one character (or 'tab'), got '" + separator + "'");
  }
  lo.separator = sep.empty() ? 0 : sep[0];
  std::string error;
  if (!lo.IsValid(&error)) throw std::invalid_argument(error);
  return lo;
}

}  // namespace hsd::app
