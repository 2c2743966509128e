// The checks of a rig log before a fit (hsd/identify/log_check.h). Every
// threshold is an option; every finding names what to change (a mapping, a
// parameter, the recording) rather than only what is wrong.
#include "hsd/identify/log_check.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "hsd/identify/identify.h"
#include "hsd/identify/parameter_space.h"
#include "hsd/model/internal/text.h"
#include "shooting_layout.h"

namespace hsd {
namespace {

constexpr auto Num = internal::Sig6;  // hsd/model/internal/text.h

// At most this many intervals (gaps, contacts) are listed in one line.
constexpr std::size_t kMaxListed = 3;

double SampleTime(const Parameters& p) {
  const auto table = ControllerSectionTable();
  for (std::size_t i = 0; i < table.size(); ++i) {
    if (table[i].name == "sample_time") return p.controller_gains()[i];
  }
  return 0;
}

struct Interval {
  double t0, t1;
};

std::string ListIntervals(const std::vector<Interval>& v) {
  std::string out;
  for (std::size_t i = 0; i < v.size() && i < kMaxListed; ++i) {
    out += (i == 0 ? "" : ", ") + Num(v[i].t0) + " to " + Num(v[i].t1) + " s";
  }
  if (v.size() > kMaxListed) {
    out += ", ... (" + std::to_string(v.size()) + " in all)";
  }
  return out;
}

// What the checks share: the log's samples, the runs between gaps and the
// velocity and acceleration estimated within each run.
struct Samples {
  const std::vector<double>* t = nullptr;
  std::vector<int> run;  // run index of each sample
  std::vector<double> v, a;
};

// Slope of a local least-squares line of y over the samples of the same run
// within half_width of each sample; NaN samples are skipped.
std::vector<double> LocalSlope(const std::vector<double>& t,
                               const std::vector<double>& y,
                               const std::vector<int>& run, double half_width) {
  const int n = static_cast<int>(t.size());
  std::vector<double> out(t.size(), 0.0);
  int lo = 0, hi = 0;
  for (int k = 0; k < n; ++k) {
    while (t[k] - t[lo] > half_width || run[lo] != run[k]) ++lo;
    if (hi < k) hi = k;
    while (hi + 1 < n && t[hi + 1] - t[k] <= half_width &&
           run[hi + 1] == run[k]) {
      ++hi;
    }
    double st = 0, sy = 0, m = 0;
    for (int j = lo; j <= hi; ++j) {
      if (!std::isfinite(y[j])) continue;
      st += t[j];
      sy += y[j];
      ++m;
    }
    if (m < 2) continue;
    st /= m;
    sy /= m;
    double num = 0, den = 0;
    for (int j = lo; j <= hi; ++j) {
      if (!std::isfinite(y[j])) continue;
      num += (t[j] - st) * (y[j] - sy);
      den += (t[j] - st) * (t[j] - st);
    }
    out[k] = den > 0 ? num / den : 0.0;
  }
  return out;
}

class Checker {
 public:
  Checker(const Log& log, const Parameters& p, const LogCheckOptions& o)
      : log_(log), p_(p), o_(o), t_(log.get(Channel::kT)) {}

  LogCheckSummary Run() {
    Columns();
    Rows();
    SampleRate();
    Gaps();
    if (log_.has(Channel::kXp)) {
      Motion();
      Position();
      EndStops();
    }
    Pressures();
    Saturation();
    Optional();
    if (log_.has(Channel::kXp) && log_.has(Channel::kP1) &&
        log_.has(Channel::kP2)) {
      LoadForce();
      Excitation();
    }
    return std::move(summary_);
  }

 private:
  void Add(std::string topic, Verdict v, std::string message) {
    summary_.items.push_back({std::move(topic), v, std::move(message)});
  }

  void Columns() {
    std::string used, absent;
    for (const ChannelSpec& s : ChannelTable()) {
      const LogChannel& c = log_.channel(s.id);
      if (!c.present) {
        absent += (absent.empty() ? "" : ", ") + std::string(s.name);
        continue;
      }
      used += (used.empty() ? "" : ", ") + std::string(s.name) + " = '" +
              c.column + "' [" + std::string(c.unit.name) + "]";
    }
    Add("columns", Verdict::kOk,
        used + (absent.empty() ? "" : "; not in the log: " + absent));
    const char sep = log_.separator;
    std::string file = std::string("separator ") +
                       (sep == '\t'  ? "tab"
                        : sep == ' ' ? "spaces"
                                     : "'" + std::string(1, sep) + "'") +
                       ", header on line " + std::to_string(log_.header_line);
    if (log_.preamble_lines > 0) {
      file += " after a preamble of " + std::to_string(log_.preamble_lines) +
              " lines";
    }
    if (log_.units_line > 0) {
      file += ", units row on line " + std::to_string(log_.units_line);
    }
    if (log_.time_rebased) {
      file += ", time re-based to 0 at '" + log_.time_origin + "'";
    }
    if (log_.num_outside > 0) {
      file += ", " + std::to_string(log_.num_outside) +
              " rows outside --window or in --exclude left out";
    }
    Add("file", Verdict::kOk, file);
  }

  void Rows() {
    const int n = static_cast<int>(t_.size());
    std::string m = std::to_string(n) + " rows from t = " + Num(t_.front()) +
                    " to " + Num(t_.back()) + " s";
    if (log_.num_dropped > 0) {
      Add("rows", Verdict::kWarning,
          m + "; " + std::to_string(log_.num_dropped) +
              " rows with a missing value were skipped (--drop-missing), "
              "each leaving a gap");
      return;
    }
    Add("rows", n < 3 ? Verdict::kError : Verdict::kOk,
        n < 3 ? m + ": too short for any check or fit" : m);
  }

  void SampleRate() {
    const std::size_t n = t_.size();
    samples_.t = &t_;
    samples_.run.assign(n, 0);
    if (n < 2) return;
    std::vector<double> dts(n - 1);
    for (std::size_t k = 1; k < n; ++k) dts[k - 1] = t_[k] - t_[k - 1];
    dt_ = internal::Median(dts);
    double sum = 0, sq = 0;
    int regular = 0;
    for (std::size_t k = 1; k < n; ++k) {
      const double d = dts[k - 1];
      if (d > o_.gap_factor * dt_) {
        gaps_.push_back({t_[k - 1], t_[k]});
        samples_.run[k] = samples_.run[k - 1] + 1;
        continue;
      }
      samples_.run[k] = samples_.run[k - 1];
      sum += d;
      sq += d * d;
      ++regular;
    }
    const double mean = sum / regular;
    // In steps of 0.01 %: times printed to a few digits vary by less.
    const double jitter =
        std::round(1e4 * std::sqrt(std::max(0.0, sq / regular - mean * mean)) /
                   mean) /
        1e4;
    const double ts = SampleTime(p_);
    std::string m = Num(1 / mean) + " Hz (mean interval " + Num(mean) +
                    " s, jitter " + Num(100 * jitter) + " %)";
    Verdict v = Verdict::kOk;
    const double ratio = dt_ / ts;
    if (ts > 0 && ratio > o_.rate_ratio_tolerance) {
      v = Verdict::kWarning;
      m += "; the log is " + Num(ratio) +
           " times slower than the controller (controller.sample_time " +
           Num(ts) +
           " s): the model holds the logged u between samples, so it is "
           "driven by a wrong input; log u at the controller's rate";
    } else {
      m += ", controller.sample_time " + Num(ts) + " s";
    }
    if (jitter > o_.jitter_tolerance) {
      v = Verdict::kWarning;
      m += "; the intervals vary by more than " +
           Num(100 * o_.jitter_tolerance) + " %";
    }
    Add("sample rate", v, m);
  }

  void Gaps() {
    if (gaps_.empty()) {
      Add("gaps", Verdict::kOk,
          "none (no interval over " + Num(o_.gap_factor) +
              " median intervals)");
      return;
    }
    double lost = 0;
    for (const Interval& g : gaps_) lost += g.t1 - g.t0;
    Add("gaps", Verdict::kWarning,
        std::to_string(gaps_.size()) + (gaps_.size() == 1 ? " gap" : " gaps") +
            " (" + Num(lost) + " s in all): " + ListIntervals(gaps_) +
            "; no shooting segment spans a gap, and the samples while the "
            "spool settles after one are not fitted");
  }

  void Motion() {
    const std::vector<double>& x = log_.get(Channel::kXp);
    samples_.v = log_.has(Channel::kVp)
                     ? log_.get(Channel::kVp)
                     : LocalSlope(t_, x, samples_.run, o_.velocity_window);
    for (double& v : samples_.v) {
      if (!std::isfinite(v)) v = 0;
    }
    samples_.a =
        LocalSlope(t_, samples_.v, samples_.run, 2 * o_.velocity_window);
  }

  void Position() {
    const std::vector<double>& x = log_.get(Channel::kXp);
    const double stroke = p_[Param::kStroke];
    double lo = INFINITY, hi = -INFINITY;
    for (const double v : x) {
      if (!std::isfinite(v)) continue;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    std::string m = "x_p from " + Num(lo) + " to " + Num(hi) +
                    " m, cylinder.stroke " + Num(stroke) + " m";
    Verdict v = Verdict::kOk;
    if (lo < -o_.stroke_margin) {
      v = Verdict::kError;
      m += "; x_p goes " + Num(-lo) +
           " m below 0 (the cap-side end): the position sensor's zero is "
           "off (shift it with --column x_p=COLUMN:UNIT:offset=X) or it "
           "measures from the other end";
    }
    if (hi > stroke + o_.stroke_margin) {
      v = Verdict::kError;
      m += "; x_p goes " + Num(hi - stroke) +
           " m beyond cylinder.stroke: the stroke in the parameter file is "
           "too short or the position sensor's zero is off (--column "
           "x_p=COLUMN:UNIT:offset=X)";
    }
    Add("position", v, m);
  }

  void EndStops() {
    contact_ = EndStopContact(log_, p_[Param::kStroke], o_.contact_distance);
    std::vector<Interval> intervals;
    long count = 0;
    for (std::size_t k = 0; k < contact_.size(); ++k) {
      if (!contact_[k]) continue;
      ++count;
      if (k > 0 && contact_[k - 1]) {
        intervals.back().t1 = t_[k];
      } else {
        intervals.push_back({t_[k], t_[k]});
      }
    }
    if (intervals.empty()) {
      Add("end stops", Verdict::kOk,
          "no contact (x_p stays " + Num(o_.contact_distance) +
              " m inside both ends)");
      return;
    }
    Add("end stops", Verdict::kWarning,
        "the piston touches an end stop (within " + Num(o_.contact_distance) +
            " m of 0 or the stroke) " + ListIntervals(intervals) + ", " +
            std::to_string(count) + (count == 1 ? " sample" : " samples") +
            ": the stop force is not friction, so these samples are left "
            "out of the fit of identify and calibrate and of compare's "
            "segments (--fit-end-stops fits them)");
  }

  void Pressures() {
    const double ps = p_[Param::kSupplyPressure];
    for (const Channel c : {Channel::kP1, Channel::kP2}) {
      if (!log_.has(c)) continue;
      double lo = INFINITY, hi = -INFINITY;
      for (const double v : log_.get(c)) {
        if (!std::isfinite(v)) continue;
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
      const std::string name(Spec(c).name);
      std::string m = name + " from " + Num(lo) + " to " + Num(hi) +
                      " Pa, supply.pressure " + Num(ps) + " Pa";
      Verdict v = Verdict::kOk;
      if (lo < -o_.pressure_margin) {
        v = Verdict::kWarning;
        m += "; below 0 (gauge) by " + Num(-lo) +
             " Pa: a sensor offset, or a differential pressure mapped as " +
             name;
      }
      if (hi > ps + o_.pressure_margin) {
        v = Verdict::kWarning;
        m += "; above the supply pressure by " + Num(hi - ps) +
             " Pa: a wrong unit or supply.pressure, or an absolute sensor "
             "(map it with the unit bar(a))";
      }
      Add("pressure " + name, v, m);
    }
  }

  void Saturation() {
    if (!log_.has(Channel::kU)) return;
    const double umax = p_[Param::kMaxVoltage];
    int at = 0, beyond = 0, n = 0;
    for (const double u : log_.get(Channel::kU)) {
      if (!std::isfinite(u)) continue;
      ++n;
      at += std::abs(u) >= umax * (1 - 1e-3);
      beyond += std::abs(u) > umax * (1 + 1e-3);
    }
    const double frac = static_cast<double>(at) / std::max(n, 1);
    std::string m = Num(100 * frac) +
                    " % of the samples at |u| >= " + "spool.max_voltage " +
                    Num(umax) + " V";
    Verdict v = Verdict::kOk;
    if (frac > o_.saturation_fraction) {
      v = Verdict::kWarning;
      m += "; a saturated valve tells the fit little beyond its flow limit";
    }
    if (beyond > 0) {
      v = Verdict::kWarning;
      m += "; " + std::to_string(beyond) +
           " samples exceed it, which the model clamps: a wrong unit of u "
           "or spool.max_voltage?";
    }
    Add("saturation", v, m);
  }

  void Optional() {
    Add("load force", Verdict::kOk,
        log_.has(Channel::kForce)
            ? "logged (column '" + log_.channel(Channel::kForce).column + "')"
            : "not logged: the constant load.force " +
                  Num(p_[Param::kLoadForce]) + " N is assumed");
    Add("supply pressure", Verdict::kOk,
        log_.has(Channel::kPs)
            ? "logged (column '" + log_.channel(Channel::kPs).column +
                  "'): it drives the valve's supply port"
            : "not logged: the constant supply.pressure " +
                  Num(p_[Param::kSupplyPressure]) + " Pa is assumed");
  }

  // The force balance m a = A1 p1 - A2 p2 - F_tc - F (docs/model.md section
  // 2) leaves F_tc = A1 p1 - A2 p2 - F - m a, which no friction law of the
  // parameter file's size can reach when a force acts that the log lacks.
  // The bound |F_tc| <= f_l |v| + F_tk + F_tp + F_tu holds for any velocity
  // and also at rest, where the smoothed sign caps the holding force.
  void LoadForce() {
    const std::vector<double>& p1 = log_.get(Channel::kP1);
    const std::vector<double>& p2 = log_.get(Channel::kP2);
    const double a1 = p_[Param::kPistonArea], a2 = p_.RodArea();
    const double m = p_[Param::kLoadMass];
    const double seal = p_[Param::kSealCoefficient] * std::numbers::pi *
                        p_[Param::kBore] * p_[Param::kSealLength] / 2;
    const double sigma_f =
        a1 * EstimateNoiseSigma(p1) + a2 * EstimateNoiseSigma(p2);
    const bool logged = log_.has(Channel::kForce);
    const std::size_t n = t_.size();
    std::vector<Interval> flagged;
    double worst = 0, worst_bound = 0;
    std::size_t count = 0;
    for (std::size_t k = 0; k < n; ++k) {
      if (contact_[k] || !std::isfinite(p1[k]) || !std::isfinite(p2[k])) {
        continue;
      }
      const double load =
          logged ? log_.get(Channel::kForce)[k] : p_[Param::kLoadForce];
      if (!std::isfinite(load)) continue;
      const double v = samples_.v[k];
      const double r = a1 * p1[k] - a2 * p2[k] - load - m * samples_.a[k];
      const double bound = p_[Param::kViscousFriction] * std::abs(v) +
                           p_[Param::kCoulombFriction] +
                           p_[Param::kStictionFriction] +
                           seal * std::abs(p1[k] + p2[k]);
      const double excess = std::abs(r) - o_.friction_slack * bound;
      if (!(excess > 5 * sigma_f)) continue;
      ++count;
      if (std::abs(r) > worst) {
        worst = std::abs(r);
        worst_bound = bound;
      }
      if (!flagged.empty() && k > 0 && flagged.back().t1 == t_[k - 1]) {
        flagged.back().t1 = t_[k];
      } else {
        flagged.push_back({t_[k], t_[k]});
      }
    }
    // A few isolated samples are noise in the acceleration estimate.
    const double share = static_cast<double>(count) / static_cast<double>(n);
    if (count == 0 || share < 0.002) {
      Add("force balance", Verdict::kOk,
          "A1 p1 - A2 p2 - m a matches the " +
              std::string(logged ? "logged" : "constant") +
              " load force within the friction the parameter file allows");
      return;
    }
    Add("force balance", Verdict::kWarning,
        "likely missing load force: at " + Num(100 * share) +
            " % of the samples (" + ListIntervals(flagged) +
            ") A1 p1 - A2 p2 - m a differs from the " +
            std::string(logged ? "logged" : "constant") +
            " load force by up to " + Num(worst) + " N, more than " +
            Num(o_.friction_slack) +
            " times the friction the parameter "
            "file allows there (" +
            Num(worst_bound) +
            " N); a force applied but not logged? log it and map it with "
            "--column force=COLUMN:UNIT");
  }

  void Excitation() {
    const std::vector<double>& p1 = log_.get(Channel::kP1);
    const std::vector<double>& p2 = log_.get(Channel::kP2);
    const std::vector<double>& v = samples_.v;
    const double ps = p_[Param::kSupplyPressure];
    const double vst = p_[Param::kStribeckVelocity];
    const std::size_t n = t_.size();
    double v_max = 0, v_min = 0, t_up = 0, t_down = 0, t_rest = 0;
    double t_slow = 0, dp_rest = 0;
    double sum_lo = INFINITY, sum_hi = -INFINITY;
    double p_lo = INFINITY, p_hi = -INFINITY;
    int reversals = 0, starts = 0, last_sign = 0;
    double rest_since = NAN;
    for (std::size_t k = 1; k < n; ++k) {
      if (samples_.run[k] != samples_.run[k - 1] || contact_[k]) continue;
      const double dt = t_[k] - t_[k - 1];
      const double s = v[k];
      v_max = std::max(v_max, s);
      v_min = std::min(v_min, s);
      if (std::isfinite(p1[k]) && std::isfinite(p2[k])) {
        p_lo = std::min({p_lo, p1[k], p2[k]});
        p_hi = std::max({p_hi, p1[k], p2[k]});
      }
      if (std::abs(s) < o_.rest_velocity) {
        t_rest += dt;
        if (std::isnan(rest_since)) rest_since = t_[k];
        if (std::isfinite(p1[k]) && std::isfinite(p2[k])) {
          dp_rest = std::max(dp_rest, std::abs(p1[k] - p2[k]));
        }
        continue;
      }
      const int sign = s > 0 ? 1 : -1;
      if (sign > 0)
        t_up += dt;
      else
        t_down += dt;
      if (std::abs(s) < 3 * vst) t_slow += dt;
      if (last_sign != 0 && sign != last_sign) ++reversals;
      last_sign = sign;
      if (!std::isnan(rest_since) && t_[k] - rest_since >= 0.05) ++starts;
      rest_since = NAN;
      if (std::isfinite(p1[k]) && std::isfinite(p2[k])) {
        sum_lo = std::min(sum_lo, p1[k] + p2[k]);
        sum_hi = std::max(sum_hi, p1[k] + p2[k]);
      }
    }
    std::vector<Param> free =
        o_.free.empty() ? DefaultFreeParameters() : o_.free;
    for (const Param p : free) {
      const std::string key(Spec(p).key);
      switch (p) {
        case Param::kBulkModulus:
          Add(key, p_hi - p_lo < 0.05 * ps ? Verdict::kWarning : Verdict::kOk,
              "pressure levels from " + Num(p_lo) + " to " + Num(p_hi) + " Pa" +
                  (p_hi - p_lo < 0.05 * ps
                       ? "; below 5 % of the supply pressure: load steps or "
                         "fast motion would show the oil's stiffness"
                       : ""));
          break;
        case Param::kInternalLeakage:
        case Param::kExternalLeakage:
          Add(key, t_rest < 1.0 ? Verdict::kWarning : Verdict::kOk,
              Num(t_rest) + " s at rest, pressure difference up to " +
                  Num(dp_rest) + " Pa" +
                  (t_rest < 1.0 ? "; holds of a few seconds with the valve "
                                  "nearly closed would show the leakage"
                                : ""));
          break;
        case Param::kViscousFriction: {
          const bool weak = v_max < 0.01 || -v_min < 0.01;
          Add(key, weak ? Verdict::kWarning : Verdict::kOk,
              "speeds up to " + Num(v_max) + " m/s extending and " +
                  Num(-v_min) + " m/s retracting" +
                  (weak ? "; strokes above 0.01 m/s in both directions "
                          "would tell viscous from Coulomb friction"
                        : ""));
          break;
        }
        case Param::kCoulombFriction:
        case Param::kSealCoefficient: {
          const bool weak = t_up < 0.5 || t_down < 0.5;
          const bool flat =
              p == Param::kSealCoefficient && !(sum_hi - sum_lo >= 0.05 * ps);
          std::string m =
              Num(t_up) + " s extending, " + Num(t_down) + " s retracting";
          if (p == Param::kSealCoefficient && std::isfinite(sum_lo)) {
            m += ", p1 + p2 in motion from " + Num(sum_lo) + " to " +
                 Num(sum_hi) + " Pa";
          }
          if (weak) m += "; half a second of motion each way is the least";
          if (flat) {
            m += "; motion at different pressure levels would tell seal "
                 "from Coulomb friction";
          }
          Add(key, weak || flat ? Verdict::kWarning : Verdict::kOk, m);
          break;
        }
        case Param::kStictionFriction:
          Add(key, starts < 2 ? Verdict::kWarning : Verdict::kOk,
              std::to_string(starts) + " starts from rest" +
                  (starts < 2 ? "; breakaways after holds would show it" : ""));
          break;
        case Param::kStribeckVelocity:
          Add(key, reversals < 2 ? Verdict::kWarning : Verdict::kOk,
              std::to_string(reversals) + " velocity reversals, " +
                  Num(t_slow) + " s below 3 friction.stribeck_velocity" +
                  (reversals < 2 ? "; slow reversals would show it" : ""));
          break;
        default:
          Add(key, Verdict::kOk, "no excitation check for this parameter");
      }
    }
  }

  const Log& log_;
  const Parameters& p_;
  const LogCheckOptions& o_;
  const std::vector<double>& t_;
  LogCheckSummary summary_;
  Samples samples_;
  std::vector<Interval> gaps_;
  std::vector<bool> contact_;
  double dt_ = 0;
};

}  // namespace

LogCheckSummary CheckLog(const Log& log, const Parameters& params,
                         const LogCheckOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("log check options: " + error);
  }
  if (!log.has(Channel::kT) || log.get(Channel::kT).empty()) {
    throw std::invalid_argument("log check: the log has no time samples");
  }
  return Checker(log, params, options).Run();
}

}  // namespace hsd
