// The rules of the mismatch diagnostics: which significant pattern of the
// statistics points to which effect of docs/model.md section 8, and what to
// free or log for it. Each rule tests at the diagnosis' Bonferroni
// threshold, so a residual without structure fires none of them with
// probability at least 1 - family_level.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "diagnostics_internal.h"
#include "hsd/identify/diagnostics.h"

namespace hsd {
namespace {

std::string Fmt(const char* format, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, a);
  return buf;
}

// "|z| = 7.3 > 4.1"
std::string ZStatistic(double z, double threshold) {
  return "|z| = " + Fmt("%.3g", std::abs(z)) + " > " + Fmt("%.3g", threshold);
}

const ResidualMap* FindMap(const ChannelDiagnostics& c,
                           const std::string& variable) {
  for (const ResidualMap& m : c.maps) {
    if (m.variable == variable) return &m;
  }
  return nullptr;
}

// The largest |mean / standard error| of the significant bins, 0 if none.
double LargestSignificantZ(const ResidualMap& m) {
  double z = 0;
  for (const ResidualBin& b : m.bins) {
    if (b.significant) z = std::max(z, std::abs(b.mean) / b.standard_error);
  }
  return z;
}

// A slope that is significant and spans at least min_effect residual
// standard deviations over the tested bins.
bool SlopeMatters(const ResidualMap& m, double threshold, double min_effect,
                  double std) {
  if (!(std::abs(m.slope_z) > threshold)) return false;
  double lo = 0, hi = 0;
  bool any = false;
  for (const ResidualBin& b : m.bins) {
    if (!b.tested) continue;
    lo = any ? std::min(lo, b.center) : b.center;
    hi = any ? std::max(hi, b.center) : b.center;
    any = true;
  }
  return std::abs(m.slope) * (hi - lo) > min_effect * std;
}

// Inverse-variance pooled mean, standard error and effective samples of
// bins of one side of the spool map, and the same weighted mean of |x_s|
// over their centres (opening).
struct Pooled {
  double mean = 0, se = 0, effective = 0, opening = 0;
  bool ok = false;
};
Pooled Pool(const std::vector<const ResidualBin*>& bins) {
  double sw = 0, swm = 0, swx = 0, ne = 0;
  for (const ResidualBin* b : bins) {
    if (b->samples == 0 || !(b->standard_error > 0)) continue;
    const double w = 1.0 / (b->standard_error * b->standard_error);
    sw += w;
    swm += w * b->mean;
    swx += w * std::abs(b->center);
    ne += b->effective_samples;
  }
  if (!(sw > 0)) return {};
  return {swm / sw, 1.0 / std::sqrt(sw), ne, swx / sw, true};
}

// Half the difference (odd) or half the sum (even) of two pooled sides.
struct Contrast {
  double value = 0, se = 0, effective = 0;
  bool ok = false;
  double z() const { return value / se; }
};
Contrast Half(const Pooled& pos, const Pooled& neg, int sign) {
  if (!pos.ok || !neg.ok) return {};
  return {0.5 * (pos.mean + sign * neg.mean), 0.5 * std::hypot(pos.se, neg.se),
          pos.effective + neg.effective, true};
}
Contrast Difference(const Contrast& a, const Contrast& b) {
  if (!a.ok || !b.ok) return {};
  return {a.value - b.value, std::hypot(a.se, b.se), a.effective + b.effective,
          true};
}

Finding Make(const std::string& id, const std::string& channel,
             const std::string& pattern, const std::string& statistic,
             double value, double threshold, const std::string& cause,
             const std::string& action, std::vector<std::string> advice) {
  Finding f;
  f.id = id;
  f.channel = channel;
  f.pattern = pattern;
  f.statistic = statistic;
  f.value = value;
  f.threshold = threshold;
  f.cause = cause;
  f.action = action;
  f.advice = std::move(advice);
  return f;
}

// The spool-map rules, on the bins mirrored about x_s = 0 (the k-th from
// zero on each side): their half difference is the odd part of the
// residual over x_s, their half sum the even part. Overlap leaves the
// unmodelled flow sign(x_s) min(|x_s|, overlap): an odd step, already
// whole at small openings. A flow gain that differs between the
// directions leaves a residual proportional to the opening with a
// different slope on each side: an even part that grows with |x_s|. The
// bins are pooled over the inner and the outer half of each side, so the
// pressure channels, whose residuals are correlated over a segment, are
// tested on enough effective samples where each bin alone has too few.
// A supply sag draws pressure in proportion to |flow|, so it too leaves an
// even part that grows with |x_s|: with sag the asymmetry is not named.
void SpoolRules(const ChannelDiagnostics& c, const MismatchDiagnostics& d,
                const DiagnosticsOptions& o, bool sag,
                std::vector<Finding>* out) {
  const ResidualMap* m = FindMap(c, "x_s");
  if (m == nullptr || m->bins.size() < 2) return;
  std::vector<const ResidualBin*> neg, pos;  // from zero outward
  for (const ResidualBin& b : m->bins) {
    if (b.upper <= 0) neg.insert(neg.begin(), &b);
    if (b.lower >= 0 && b.upper > 0) pos.push_back(&b);
  }
  const std::size_t sides = std::min(neg.size(), pos.size());
  if (sides < 2) return;
  const auto half = static_cast<std::ptrdiff_t>((sides + 1) / 2);
  const auto all = static_cast<std::ptrdiff_t>(sides);
  auto range = [](const std::vector<const ResidualBin*>& v, std::ptrdiff_t a,
                  std::ptrdiff_t b) {
    return std::vector<const ResidualBin*>(v.begin() + a, v.begin() + b);
  };
  const Pooled neg_in = Pool(range(neg, 0, half));
  const Pooled pos_in = Pool(range(pos, 0, half));
  const Pooled neg_out = Pool(range(neg, half, all));
  const Pooled pos_out = Pool(range(pos, half, all));
  const double thr = d.threshold;
  auto matters = [&](const Contrast& k) {
    return k.ok && k.effective >= o.min_effective_samples &&
           std::abs(k.z()) > thr && std::abs(k.value) > o.min_effect * c.std;
  };
  const Contrast odd_in = Half(pos_in, neg_in, -1);
  const Contrast odd_out = Half(pos_out, neg_out, -1);
  // A step, not the start of a ramp: from the inner to the outer openings
  // a step's odd part stays (ratio 1) and a ramp's from zero grows by the
  // ratio R of their mean openings; the odd part is a step when it grows
  // by less than sqrt(R), their geometric middle.
  const double grows =
      std::sqrt(std::max(1.0, (pos_out.opening + neg_out.opening) /
                                  (pos_in.opening + neg_in.opening)));
  if (matters(odd_in) &&
      (!odd_out.ok || std::copysign(1.0, odd_in.value) * odd_out.value <=
                          grows * std::abs(odd_in.value))) {
    out->push_back(Make(
        "valve_overlap", c.name, "residuals jump at x_s = 0 in both directions",
        ZStatistic(odd_in.z(), thr), std::abs(odd_in.z()), thr, "valve overlap",
        "free `valve.overlap`", {"valve.overlap"}));
    return;
  }
  const Contrast ramp =
      Difference(Half(pos_out, neg_out, 1), Half(pos_in, neg_in, 1));
  if (!sag && matters(ramp)) {
    out->push_back(
        Make("flow_asymmetry", c.name,
             "the residual's slope over x_s differs between the directions",
             ZStatistic(ramp.z(), thr), std::abs(ramp.z()), thr,
             "flow-gain asymmetry",
             "free `valve.gain_extend` and `valve.gain_retract`",
             {"valve.gain_extend", "valve.gain_retract"}));
  }
}

void ChannelRules(const ChannelDiagnostics& c, const MismatchDiagnostics& d,
                  const DiagnosticsOptions& o, std::vector<Finding>* out) {
  const double thr = d.threshold;
  double best_explained = 0;
  for (const ResidualMap& m : c.maps) {
    best_explained = std::max(best_explained, m.explained);
  }
  // A map whose variable carries the channel's strongest pattern, or
  // nearly: a pattern seen through a correlated variable is left to the
  // map of its own.
  auto attributed = [&](const std::string& variable) -> const ResidualMap* {
    const ResidualMap* m = FindMap(c, variable);
    if (m == nullptr ||
        m->explained < o.attribution_fraction * best_explained) {
      return nullptr;
    }
    return m;
  };
  const double level = d.family_level / d.num_tests;

  if (c.kind == QuantityKind::kPressure && c.mean_standard_error > 0) {
    const double z = c.mean / c.mean_standard_error;
    if (std::abs(z) > thr && std::abs(c.mean) > o.min_effect * c.std) {
      const bool chamber = c.name == "p1" || c.name == "p2";
      out->push_back(Make(
          "sensor_offset", c.name, "residual means are not zero",
          ZStatistic(z, thr), std::abs(z), thr, "pressure-sensor offsets", "",
          chamber ? std::vector<std::string>{"sensor." + c.name + "_offset"}
                  : std::vector<std::string>{}));
    }
  }

  double largest = 0;
  int at = 0;
  for (int k = 1; k <= d.max_lag; ++k) {
    const double r = std::abs(c.autocorrelation[static_cast<std::size_t>(k)]);
    if (r > largest) largest = r, at = k;
  }
  if (o.whiteness_finding && c.ljung_box_p < level &&
      largest > o.min_correlation) {
    const double p = std::max(c.ljung_box_p, 1e-300);
    out->push_back(Make("not_white", c.name, "residuals are not white",
                        "Ljung-Box p = " + Fmt("%.2g", c.ljung_box_p) + " < " +
                            Fmt("%.2g", level) +
                            ", |r| = " + Fmt("%.2g", largest) + " at lag " +
                            std::to_string(at),
                        -std::log10(p), -std::log10(level),
                        "dynamics the model lacks or coloured noise",
                        "see the other findings and the residual maps", {}));
  }

  const double sigma = c.cross_correlation_band / d.band_z;
  double best = 0, best_r = 0;
  int best_lag = 0;
  for (int k = std::max(o.min_cross_lag, -d.max_lag); k <= d.max_lag; ++k) {
    const double r =
        c.cross_correlation[static_cast<std::size_t>(k + d.max_lag)];
    if (sigma > 0 && std::abs(r) / sigma > best &&
        std::abs(r) > o.min_correlation) {
      best = std::abs(r) / sigma;
      best_r = r;
      best_lag = k;
    }
  }
  if (best > thr) {
    out->push_back(Make(
        "input_correlation", c.name, "residuals correlate with earlier u",
        "r = " + Fmt("%.2g", best_r) + " at lag " + std::to_string(best_lag) +
            " (" + Fmt("%.3g", best_lag * d.sample_time * 1e3) + " ms), " +
            Fmt("%.3g", best) + " band sigmas > " + Fmt("%.3g", thr),
        best, thr, "input dynamics the model lacks (spool, valve)",
        "log `x_s` or free `spool.force_gain`", {"x_s", "spool.force_gain"}));
  }

  // A rate regression of the opposite sign contradicts a map's cause: air,
  // too, leaves residuals that change with the flow, and a sag residuals
  // that change with the pressure. x_p, which has no regression of its
  // own, takes the chamber pressures': contradicted when every one is.
  auto contradicted = [&](double ChannelDiagnostics::*z) {
    if (c.rates_ok) return c.*z < 0;
    int with = 0, opposite = 0;
    for (const ChannelDiagnostics& other : d.channels) {
      if (!other.rates_ok) continue;
      ++with;
      opposite += other.*z < 0;
    }
    return with > 0 && opposite == with;
  };
  const ResidualMap* draw = attributed("supply_draw");
  const bool sag = draw != nullptr &&
                   SlopeMatters(*draw, thr, o.min_effect, c.std) &&
                   !contradicted(&ChannelDiagnostics::sag_z);
  SpoolRules(c, d, o, sag, out);

  if (const ResidualMap* m = attributed("v_p")) {
    const double z = LargestSignificantZ(*m);
    if (z > thr) {
      out->push_back(Make(
          "velocity", c.name, "residuals depend on the piston velocity",
          ZStatistic(z, thr), z, thr, "friction or line losses the model lacks",
          "free `friction.viscous` and `friction.coulomb`",
          {"friction.viscous", "friction.coulomb"}));
    }
  }
  if (const ResidualMap* m = attributed("pressure")) {
    double z = LargestSignificantZ(*m);
    if (SlopeMatters(*m, thr, o.min_effect, c.std)) {
      z = std::max(z, std::abs(m->slope_z));
    }
    if (z > thr && !contradicted(&ChannelDiagnostics::air_z)) {
      out->push_back(Make(
          "air", c.name, "residuals change with the chamber pressure",
          ZStatistic(z, thr), z, thr, "air in the oil (softer at low pressure)",
          "free `fluid.air_fraction`", {"fluid.air_fraction"}));
    }
  }
  // The rate regressions: positive coefficients only, the sign an
  // unmodelled softening at low pressure and a missing supply drop give
  // (the model's pressure changes too much, its fed chamber rises too
  // fast).
  if (c.rates_ok && c.air_z > thr && c.air_amplitude > o.min_effect * c.std) {
    out->push_back(
        Make("air", c.name,
             "residuals follow the pressure changes more at low pressure",
             ZStatistic(c.air_z, thr), c.air_z, thr,
             "air in the oil (softer at low pressure)",
             "free `fluid.air_fraction`", {"fluid.air_fraction"}));
  }
  if (c.rates_ok && c.sag_z > thr && c.sag_amplitude > o.min_effect * c.std) {
    out->push_back(
        Make("supply_sag", c.name, "residuals grow with the flow drawn from P",
             ZStatistic(c.sag_z, thr), c.sag_z, thr, "supply sag",
             "log the supply pressure at the valve as `p_s` (`--column "
             "p_s=COLUMN:UNIT`) or free `supply.sag_resistance`",
             {"supply.sag_resistance"}));
  }
  if (const ResidualMap* m = draw) {
    if (sag) {
      out->push_back(Make(
          "supply_sag", c.name, "residuals grow with the flow drawn from P",
          ZStatistic(m->slope_z, thr), std::abs(m->slope_z), thr, "supply sag",
          "log the supply pressure at the valve as `p_s` (`--column "
          "p_s=COLUMN:UNIT`) or free `supply.sag_resistance`",
          {"supply.sag_resistance"}));
    }
  }
  if (const ResidualMap* m = attributed("t")) {
    double z = LargestSignificantZ(*m);
    if (SlopeMatters(*m, thr, o.min_effect, c.std)) {
      z = std::max(z, std::abs(m->slope_z));
    }
    if (z > thr) {
      out->push_back(Make("drift", c.name,
                          "the residual mean changes over time",
                          ZStatistic(z, thr), z, thr,
                          "drift (temperature, sensors), not modelled",
                          "fit shorter logs", {}));
    }
  }
}

}  // namespace

std::string ToString(FindingSeverity) { return "warning"; }

std::string Finding::Message() const {
  std::string s = channel + ": " + pattern + " (" + statistic + "): " + cause;
  if (!action.empty()) s += ", " + action;
  return s;
}

std::string MismatchDiagnostics::BriefReport() const {
  std::ostringstream os;
  if (!ok) {
    os << "mismatch diagnostics: none (" << message << ")\n";
    return os.str();
  }
  os << "mismatch diagnostics: " << findings.size()
     << (findings.size() == 1 ? " finding" : " findings") << " (level "
     << Fmt("%g", 100 * family_level) << " % over " << num_tests
     << " tests: |z| > " << Fmt("%.3g", threshold) << ")\n";
  for (const ChannelDiagnostics& c : channels) {
    int outside =
        static_cast<int>(std::lround(c.fraction_outside_band * max_lag));
    os << "  " << c.name << ": Ljung-Box p = " << Fmt("%.2g", c.ljung_box_p)
       << ", " << outside << " of " << max_lag
       << " lags outside the band, mean/se = "
       << Fmt("%.3g",
              c.mean_standard_error > 0 ? c.mean / c.mean_standard_error : 0.0)
       << ", tau = " << Fmt("%.3g", c.autocorrelation_time) << " samples\n";
  }
  for (const Finding& f : findings) {
    os << "  " << ToString(f.severity) << ": " << f.Message() << "\n";
  }
  return os.str();
}

namespace internal {

std::vector<Finding> DiagnosticFindings(const MismatchDiagnostics& d,
                                        const DiagnosticsOptions& o) {
  std::vector<Finding> raw;
  for (const ChannelDiagnostics& c : d.channels) ChannelRules(c, d, o, &raw);
  // One finding per cause, naming every channel that shows it, with the
  // strongest statistic.
  std::vector<Finding> merged;
  for (const Finding& f : raw) {
    auto it = std::find_if(merged.begin(), merged.end(),
                           [&](const Finding& m) { return m.id == f.id; });
    if (it == merged.end()) {
      merged.push_back(f);
      continue;
    }
    it->channel += ", " + f.channel;
    for (const std::string& a : f.advice) {
      if (std::find(it->advice.begin(), it->advice.end(), a) ==
          it->advice.end()) {
        it->advice.push_back(a);
      }
    }
    if (f.value / f.threshold > it->value / it->threshold) {
      it->statistic = f.statistic;
      it->value = f.value;
      it->threshold = f.threshold;
    }
  }
  for (Finding& f : merged) {
    if (f.id != "sensor_offset" || f.advice.empty()) continue;
    f.action = "free ";
    for (std::size_t i = 0; i < f.advice.size(); ++i) {
      f.action += (i == 0 ? "`" : " and `") + f.advice[i] + "`";
    }
  }
  // Named causes first, then the generic patterns every misfit shows
  // (correlation with u, coloured residuals); by strength within each.
  auto generic = [](const Finding& f) {
    return f.id == "not_white" ? 2 : f.id == "input_correlation" ? 1 : 0;
  };
  std::stable_sort(merged.begin(), merged.end(),
                   [&](const Finding& a, const Finding& b) {
                     if (generic(a) != generic(b)) {
                       return generic(a) < generic(b);
                     }
                     return a.value / a.threshold > b.value / b.threshold;
                   });
  return merged;
}

}  // namespace internal
}  // namespace hsd
