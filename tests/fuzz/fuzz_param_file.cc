// Fuzzes the TOML parameter loader. A file that loads must format and load
// again to the same values (the writer's round trip).
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <string_view>

#include "hsd/model/param_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  hsd::Parameters p;
  try {
    p = hsd::ParseParameterToml(text, "fuzz.toml");
  } catch (const std::exception&) {
    return 0;
  }
  const hsd::Parameters q =
      hsd::ParseParameterToml(hsd::FormatParameterToml(p), "round_trip.toml");
  for (int i = 0; i < hsd::kNumParams; ++i) {
    const double a = p.values()[i], b = q.values()[i];
    if (!(a == b || (std::isnan(a) && std::isnan(b)))) std::abort();
  }
  return 0;
}
