// Fuzzes the requirements file (req.toml) loader of hsd tune and verify.
#include <cstdint>
#include <exception>
#include <string_view>

#include "hsd/controller/requirements.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const hsd::Requirements r =
        hsd::ParseRequirementsToml(text, "fuzz_req.toml");
    (void)r;
  } catch (const std::exception&) {
  }
  return 0;
}
