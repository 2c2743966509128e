#include "hsd/model/sundials_raii.h"

#include <cstdlib>

namespace hsd::sundials {

std::string FlagName(int flag) {
  char* name = CVodeGetReturnFlagName(flag);
  std::string result = name != nullptr ? name : "CV_UNKNOWN";
  std::free(name);  // CVodeGetReturnFlagName allocates
  return result;
}

void Check(int flag, const char* call) {
  if (flag < 0) {
    throw std::runtime_error(std::string(call) + " failed with " +
                             FlagName(flag));
  }
}

}  // namespace hsd::sundials
