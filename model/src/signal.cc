#include "hsd/model/signal.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hsd {

SampledSignal::SampledSignal(std::vector<double> times,
                             std::vector<double> values)
    : times_(std::move(times)), values_(std::move(values)) {
  if (times_.empty()) throw std::invalid_argument("signal has no samples");
  if (times_.size() != values_.size()) {
    throw std::invalid_argument("signal has unequal time and value counts");
  }
  for (std::size_t k = 0; k < times_.size(); ++k) {
    if (!std::isfinite(times_[k]) || !std::isfinite(values_[k])) {
      throw std::invalid_argument("signal sample " + std::to_string(k) +
                                  " is not finite");
    }
    if (k > 0 && !(times_[k] > times_[k - 1])) {
      throw std::invalid_argument(
          "signal times are not strictly increasing "
          "at sample " +
          std::to_string(k));
    }
  }
}

double SampledSignal::Value(double t) const {
  // Index of the last sample at or before t.
  auto it = std::upper_bound(times_.begin(), times_.end(), t);
  if (it == times_.begin()) return values_.front();
  return values_[static_cast<std::size_t>(it - times_.begin()) - 1];
}

double SampledSignal::LeftValue(double t) const {
  // Index of the last sample strictly before t.
  auto it = std::lower_bound(times_.begin(), times_.end(), t);
  if (it == times_.begin()) return values_.front();
  return values_[static_cast<std::size_t>(it - times_.begin()) - 1];
}

double SampledSignal::NextBreak(double t) const {
  auto it = std::upper_bound(times_.begin(), times_.end(), t);
  for (; it != times_.end(); ++it) {
    const std::size_t k = static_cast<std::size_t>(it - times_.begin());
    if (k > 0 && values_[k] != values_[k - 1]) return *it;
  }
  return std::numeric_limits<double>::infinity();
}

FunctionSignal::FunctionSignal(std::function<double(double)> f,
                               std::vector<double> breaks)
    : f_(std::move(f)), breaks_(std::move(breaks)) {
  std::sort(breaks_.begin(), breaks_.end());
}

double FunctionSignal::LeftValue(double t) const {
  if (std::binary_search(breaks_.begin(), breaks_.end(), t)) {
    return f_(std::nextafter(t, -std::numeric_limits<double>::infinity()));
  }
  return f_(t);
}

double FunctionSignal::NextBreak(double t) const {
  auto it = std::upper_bound(breaks_.begin(), breaks_.end(), t);
  return it == breaks_.end() ? std::numeric_limits<double>::infinity() : *it;
}

double InterpolateLinear(const std::vector<double>& t,
                         const std::vector<double>& v, double time) {
  const auto hi = std::upper_bound(t.begin(), t.end(), time);
  if (hi == t.begin()) return v.front();
  if (hi == t.end()) return v.back();
  const auto k = static_cast<std::size_t>(hi - t.begin());
  const double f = (time - t[k - 1]) / (t[k] - t[k - 1]);
  return v[k - 1] + f * (v[k] - v[k - 1]);
}

}  // namespace hsd
