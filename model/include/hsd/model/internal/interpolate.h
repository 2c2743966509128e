// Linear interpolation of sampled values, as a measured channel (the logged
// supply pressure p_s, docs/model.md section 8) is read between its samples.
// Internal: not part of the model's API.
#ifndef HSD_MODEL_INTERNAL_INTERPOLATE_H_
#define HSD_MODEL_INTERNAL_INTERPOLATE_H_

#include <algorithm>
#include <cstddef>
#include <vector>

namespace hsd::internal {

// v at time, linear between the samples (t_k, v_k) and held at the first
// and last value outside them. t is increasing, as long as v and not empty.
inline double LinearAt(const std::vector<double>& t,
                       const std::vector<double>& v, double time) {
  const auto hi = std::upper_bound(t.begin(), t.end(), time);
  if (hi == t.begin()) return v.front();
  if (hi == t.end()) return v.back();
  const auto k = static_cast<std::size_t>(hi - t.begin());
  const double f = (time - t[k - 1]) / (t[k] - t[k - 1]);
  return v[k - 1] + f * (v[k] - v[k - 1]);
}

}  // namespace hsd::internal

#endif  // HSD_MODEL_INTERNAL_INTERPOLATE_H_
