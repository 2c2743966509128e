// Fuzzes the signal spec parser (simulate --signal, generate --excitation,
// verify --reference). A spec that parses must give values within the
// bounds it reports.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <string_view>

#include "hsd/model/signal_spec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view spec(reinterpret_cast<const char*>(data), size);
  hsd::SignalContext context;
  context.duration = 0.5;
  try {
    const auto s = hsd::ParseSignalSpec(spec, context);
    for (double t = 0; t <= context.duration; t += 0.01) {
      const double v = s->Value(t);
      if (std::isfinite(s->Min()) && std::isfinite(s->Max()) &&
          std::isfinite(v)) {
        // The multisine's bounds hold on its peak grid; between grid points
        // it may exceed them by about 1e-6 relative.
        const double slack =
            1e-4 * (1 + std::abs(s->Min()) + std::abs(s->Max()));
        if (v < s->Min() - slack || v > s->Max() + slack) std::abort();
      }
    }
  } catch (const std::exception&) {
  }
  return 0;
}
