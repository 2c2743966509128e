#include "hsd/controller/uncertainty.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>

#include "hsd/model/internal/toml_util.h"
#include "hsd/model/param_file.h"

namespace hsd {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxTries = 1000;

// A standard normal from two uniforms (Box-Muller): std::normal_distribution
// is not the same across standard libraries, and a seed must give the same
// plants everywhere.
class Normal {
 public:
  explicit Normal(unsigned long long seed) : engine_(seed) {}
  double operator()() {
    if (have_spare_) {
      have_spare_ = false;
      return spare_;
    }
    const double u1 = Uniform(), u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * std::numbers::pi * u2);
    have_spare_ = true;
    return r * std::cos(2.0 * std::numbers::pi * u2);
  }
  // In (0, 1], 53 random bits.
  double Uniform() {
    return (static_cast<double>(engine_() >> 11) + 1.0) * 0x1.0p-53;
  }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0;
  bool have_spare_ = false;
};

// Lower-triangular L with L L^T = the correlation (NaN as 0); the identity
// when it is empty or not positive definite.
std::vector<std::vector<double>> Cholesky(
    const std::vector<std::vector<double>>& c, std::size_t n) {
  std::vector<std::vector<double>> l(n, std::vector<double>(n, 0.0));
  auto identity = [&] {
    for (std::size_t i = 0; i < n; ++i) {
      std::fill(l[i].begin(), l[i].end(), 0.0);
      l[i][i] = 1.0;
    }
    return l;
  };
  if (c.size() != n) return identity();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j <= i; ++j) {
      double v = i == j ? 1.0 : c[i][j];
      if (!std::isfinite(v)) v = 0.0;
      for (std::size_t k = 0; k < j; ++k) v -= l[i][k] * l[j][k];
      if (i == j) {
        if (!(v > 1e-12)) return identity();
        l[i][i] = std::sqrt(v);
      } else {
        l[i][j] = v / l[j][j];
      }
    }
  }
  return l;
}

// Regularised lower incomplete gamma P(a, x) by its series.
double GammaP(double a, double x) {
  if (x <= 0) return 0.0;
  double term = 1.0 / a, sum = term;
  for (int n = 1; n < 10000; ++n) {
    term *= x / (a + n);
    sum += term;
    if (term < sum * 1e-16) break;
  }
  return std::min(1.0, sum * std::exp(-x + a * std::log(x) - std::lgamma(a)));
}

double Percent(std::string_view text, bool* ok) {
  std::string s(text);
  bool percent = false;
  if (!s.empty() && s.back() == '%') {
    percent = true;
    s.pop_back();
  }
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  *ok = !s.empty() && end == s.c_str() + s.size() && std::isfinite(v);
  return percent ? v / 100.0 : v;
}

}  // namespace

bool PlantUncertainty::IsValid(std::string* error) const {
  auto fail = [&](const std::string& msg) {
    if (error != nullptr) *error = msg;
    return false;
  };
  for (const UncertainParameter& u : parameters) {
    const std::string key(Spec(u.param).key);
    if (!(u.theta_std >= 0) || !std::isfinite(u.theta_std)) {
      return fail(key + ": the standard deviation must be finite and >= 0");
    }
    if (!(u.lower <= u.estimate && u.estimate <= u.upper)) {
      return fail(key + ": the estimate lies outside its range");
    }
    if (u.log_scale && !(u.lower > 0)) {
      return fail(key + ": a log-scale range must be positive");
    }
  }
  if (!correlation.empty() && correlation.size() != parameters.size()) {
    return fail("the correlation must have one row per parameter");
  }
  for (const auto& row : correlation) {
    if (row.size() != parameters.size()) {
      return fail("the correlation must be square");
    }
  }
  for (const Perturbation& p : perturbations) {
    if (!(p.lower > -1) || !(p.upper >= p.lower) || !std::isfinite(p.upper)) {
      return fail(std::string(Spec(p.param).key) +
                  ": a perturbation needs -100 % < lower <= upper");
    }
  }
  return true;
}

bool DrawOptions::IsValid(std::string* error) const {
  if (draws < 1) {
    if (error != nullptr) *error = "draws must be >= 1";
    return false;
  }
  if (!(confidence > 0 && confidence <= 1)) {
    if (error != nullptr) *error = "confidence must be in (0, 1]";
    return false;
  }
  return true;
}

PlantUncertainty ParseIdentifiedUncertainty(std::string_view text,
                                            const std::string& source_name) {
  const toml::table root = internal::ParseTomlFile(text, source_name);
  const toml::table* params = root["identification"]["parameters"].as_table();
  if (params == nullptr) {
    throw std::invalid_argument(
        source_name +
        " has no [identification.parameters] tables (a file written by hsd "
        "identify or hsd calibrate has them)");
  }
  PlantUncertainty u;
  for (auto&& entry : *params) {
    // Named references, not structured bindings: clang 14 (the fuzz build)
    // cannot capture a binding in the lambdas below.
    const toml::key& key = entry.first;
    const toml::node& node = entry.second;
    const ParamSpec* spec = FindSpec(key.str());
    const toml::table* t = node.as_table();
    if (spec == nullptr || t == nullptr) {
      throw ParamFileError(source_name, internal::LineOf(node), 0,
                           std::string(key.str()),
                           "not a parameter of the table");
    }
    auto number = [&](const char* name) {
      double v = std::numeric_limits<double>::quiet_NaN();
      const toml::node* n = t->get(name);
      if (n == nullptr || !internal::AsNumber(*n, &v)) {
        throw ParamFileError(source_name, internal::LineOf(node), 0,
                             std::string(key.str()) + "." + name,
                             "missing or not a number");
      }
      return v;
    };
    auto pair = [&](const char* name, double* a, double* b) {
      const toml::array* arr = t->get_as<toml::array>(name);
      if (arr == nullptr || arr->size() != 2 ||
          !internal::AsNumber(*arr->get(0), a) ||
          !internal::AsNumber(*arr->get(1), b)) {
        throw ParamFileError(source_name, internal::LineOf(node), 0,
                             std::string(key.str()) + "." + name,
                             "must be [lower, upper]");
      }
    };
    UncertainParameter p;
    p.param = spec->id;
    p.log_scale = spec->log_scale;
    p.estimate = number("estimate");
    const double std = number("std");
    pair("bounds", &p.lower, &p.upper);
    if (!std::isfinite(std)) {
      u.notes.push_back(std::string(spec->key) +
                        " is not determined by the data: kept at its "
                        "estimate");
      continue;
    }
    // The inverse of identify's delta method (std = estimate * theta std
    // for a log-scale key).
    p.theta_std = p.log_scale ? std / p.estimate : std;
    u.parameters.push_back(p);
  }
  std::string error;
  if (!u.IsValid(&error))
    throw std::invalid_argument(source_name + ": " + error);
  return u;
}

PlantUncertainty ReadIdentifiedUncertainty(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument("cannot read '" + path + "'");
  std::ostringstream os;
  os << in.rdbuf();
  return ParseIdentifiedUncertainty(os.str(), path);
}

Perturbation ParsePerturbation(std::string_view text) {
  const std::string what = "--perturb '" + std::string(text) + "': ";
  const std::size_t eq = text.find('=');
  const std::size_t colon = text.find(':', eq == text.npos ? 0 : eq);
  if (eq == text.npos || colon == text.npos) {
    throw std::invalid_argument(what + "expected KEY=LOWER%:UPPER%");
  }
  const std::string key(text.substr(0, eq));
  const ParamSpec* spec = FindSpec(key);
  if (spec == nullptr) {
    const std::string hint = SuggestKey(key);
    throw std::invalid_argument(
        what + "unknown parameter '" + key + "'" +
        (hint.empty() ? "" : " (did you mean '" + hint + "'?)"));
  }
  Perturbation p;
  p.param = spec->id;
  bool ok_lo = false, ok_hi = false;
  p.lower = Percent(text.substr(eq + 1, colon - eq - 1), &ok_lo);
  p.upper = Percent(text.substr(colon + 1), &ok_hi);
  if (!ok_lo || !ok_hi) {
    throw std::invalid_argument(what + "LOWER and UPPER must be numbers");
  }
  if (!(p.lower > -1) || !(p.upper >= p.lower)) {
    throw std::invalid_argument(what + "needs -100 % < LOWER <= UPPER");
  }
  return p;
}

double ChiSquareQuantile(double p, int k) {
  if (!(p > 0 && p < 1) || k < 1) {
    throw std::invalid_argument("chi-square quantile: need 0 < p < 1, k >= 1");
  }
  const double a = 0.5 * k;
  double lo = 0, hi = std::max(1.0, 2.0 * k);
  while (GammaP(a, 0.5 * hi) < p) hi *= 2;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (GammaP(a, 0.5 * mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double WilsonLowerBound(int successes, int n, double confidence) {
  if (n <= 0) return 0.0;
  if (!(confidence > 0 && confidence < 1) || successes < 0 || successes > n) {
    throw std::invalid_argument("Wilson bound: need 0 <= k <= n, 0 < c < 1");
  }
  // z: the one-sided normal quantile, by bisection on erfc.
  double lo = -10, hi = 10;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::numbers::sqrt2) < confidence ? lo : hi) = mid;
  }
  const double z = 0.5 * (lo + hi);
  const double nn = n, ph = successes / nn, z2 = z * z;
  const double center = ph + z2 / (2 * nn);
  const double half = z * std::sqrt(ph * (1 - ph) / nn + z2 / (4 * nn * nn));
  return std::max(0.0, (center - half) / (1 + z2 / nn));
}

std::vector<Parameters> DrawPlants(const Parameters& model,
                                   const PlantUncertainty& u,
                                   const DrawOptions& options) {
  std::string error;
  if (!options.IsValid(&error) || !u.IsValid(&error) ||
      !model.IsValid(&error)) {
    throw std::invalid_argument("draws: " + error);
  }
  const std::size_t n = u.parameters.size();
  const auto l = Cholesky(u.correlation, n);
  const double limit =
      options.confidence < 1 && n > 0
          ? ChiSquareQuantile(options.confidence, static_cast<int>(n))
          : kInf;
  Normal normal(options.seed);
  std::vector<Parameters> plants;
  const std::size_t np = u.perturbations.size();
  if (options.corners && np > 0) {
    if (np > static_cast<std::size_t>(kMaxCornerKeys)) {
      throw std::invalid_argument("draws: corners of more than " +
                                  std::to_string(kMaxCornerKeys) +
                                  " perturbations");
    }
    for (std::size_t mask = 0; mask < (std::size_t{1} << np); ++mask) {
      Parameters p = model;
      for (const UncertainParameter& q : u.parameters)
        p.Set(q.param, q.estimate);
      bool ok = true;
      for (std::size_t i = 0; i < np && ok; ++i) {
        const Perturbation& q = u.perturbations[i];
        const double value =
            p[q.param] * (1.0 + ((mask >> i) & 1 ? q.upper : q.lower));
        ok = InRange(Spec(q.param), value);
        if (ok) p.Set(q.param, value);
      }
      if (ok && p.IsValid(nullptr)) plants.push_back(p);
    }
  }
  std::vector<double> z(n), theta(n);
  for (int d = 0; d < options.draws; ++d) {  // after the corners
    bool done = false;
    for (int tries = 0; tries < kMaxTries && !done; ++tries) {
      double distance = 0;
      for (std::size_t i = 0; i < n; ++i) {
        z[i] = normal();
        distance += z[i] * z[i];
      }
      // Every try uses the same count of random numbers, so a rejection
      // does not shift the stream in a way that depends on the model.
      std::vector<double> f;
      for (const Perturbation& p : u.perturbations) {
        f.push_back(p.lower + (p.upper - p.lower) * (1.0 - normal.Uniform()));
      }
      // The Mahalanobis distance of theta is |z| for theta = mean + S L z.
      if (distance > limit) continue;
      Parameters p = model;
      bool in_range = true;
      for (std::size_t i = 0; i < n && in_range; ++i) {
        const UncertainParameter& q = u.parameters[i];
        double c = 0;
        for (std::size_t k = 0; k <= i; ++k) c += l[i][k] * z[k];
        const double t =
            (q.log_scale ? std::log(q.estimate) : q.estimate) + q.theta_std * c;
        const double value = q.log_scale ? std::exp(t) : t;
        if (!(value >= q.lower && value <= q.upper) ||
            !InRange(Spec(q.param), value)) {
          in_range = false;
        } else {
          p.Set(q.param, value);
        }
      }
      for (std::size_t i = 0; i < f.size() && in_range; ++i) {
        const Param key = u.perturbations[i].param;
        const double value = p[key] * (1.0 + f[i]);
        if (!InRange(Spec(key), value)) {
          in_range = false;
        } else {
          p.Set(key, value);
        }
      }
      if (!in_range || !p.IsValid(nullptr)) continue;
      plants.push_back(p);
      done = true;
    }
    if (!done) {
      throw std::invalid_argument(
          "draws: " + std::to_string(kMaxTries) +
          " draws in a row fell outside the parameters' ranges");
    }
  }
  return plants;
}

}  // namespace hsd
