#include "cli_common.h"

#include <iostream>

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

}  // namespace hsd::app
