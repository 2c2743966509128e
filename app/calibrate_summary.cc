// hsd calibrate's summary: the table of estimates, the validation fit, the
// closed-loop figures per plant and design, and the verdict, as printed on
// stdout and written to summary.txt.
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

#include "calibrate.h"
#include "cli_common.h"
#include "hsd/identify/report.h"
#include "hsd/model/param_file.h"

namespace hsd::app::calibrate {
namespace {

// Display units of the summary: mm and bar, what rig engineers read.
struct Display {
  double scale;
  const char* unit;
};
Display DisplayOf(QuantityKind kind) {
  switch (kind) {
    case QuantityKind::kLength:
      return {1e3, "mm"};
    case QuantityKind::kPressure:
      return {1e-5, "bar"};
    default:
      return {1.0, "SI"};
  }
}

std::string Pad(const std::string& s, std::size_t width) {
  return s.size() >= width ? s + " " : s + std::string(width - s.size(), ' ');
}

std::string Sig(double v, int digits = 4) {
  if (!std::isfinite(v)) return Figure(v);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

}  // namespace

std::string Calibration::SummaryText() const {
  std::ostringstream os;
  os << "hsd calibrate: " << data_ << " -> " << dir_.string() << "\n\n";
  os << "identified on " << data_ << ": " << identify_.num_samples
     << " samples, " << identify_.num_segments << " segments, "
     << ToString(identify_.termination) << " after " << identify_.iterations
     << " iterations, " << Sig(identify_.wall_time, 3) << " s\n";
  os << "  " << Pad("parameter", 28) << Pad("unit", 12) << Pad("nominal", 11)
     << Pad("calibrated", 11) << Pad("95 % interval", 26);
  if (truth_) os << Pad("truth", 11) << "in interval";
  os << "\n";
  for (const ParameterEstimate& e : identify_.estimates) {
    const ParamSpec& spec = Spec(e.param);
    os << "  " << Pad(std::string(spec.key), 28)
       << Pad(std::string(spec.unit), 12) << Pad(Sig(nominal_[e.param]), 11)
       << Pad(Sig(e.estimate), 11)
       << Pad("[" + Sig(e.lower95) + ", " + Sig(e.upper95) + "]" +
                  (e.identifiable ? "" : " *"),
              26);
    if (truth_) {
      const double t = (*truth_)[e.param];
      os << Pad(Sig(t), 11)
         << (t >= e.lower95 && t <= e.upper95 ? "yes" : "NO");
    }
    os << "\n";
  }
  bool undetermined = false;
  for (const ParameterEstimate& e : identify_.estimates) {
    undetermined = undetermined || !e.identifiable;
  }
  if (undetermined) {
    os << "  * not determined by this log (named in a warning on stderr, "
          "with the excitation that would help)\n";
  }
  // The intervals of the weighted fit move with an arbitrary setting: a
  // reader of the summary alone must not take them for exact continuity's.
  if (!identify_.constrained) {
    os << "  the intervals are those of the fit at continuity weight "
       << FormatNumber(identify_options_.continuity_weight)
       << ", not of exact continuity, and depend on that weight (the notes "
          "on stderr and in report.json say why)\n";
  }

  if (compare_.runs.size() == 2) {
    os << "\nvalidation on " << c_.validate << " (" << compare_.t.size()
       << " samples): fit % (RMS)\n";
    os << "  " << Pad("", 20) << Pad("nominal", 22) << "calibrated\n";
    for (int mode = 1; mode >= 0; --mode) {
      for (std::size_t ch = 0; ch < compare_.channels.size(); ++ch) {
        const OutputChannel& channel = compare_.channels[ch];
        const Display disp = DisplayOf(channel.kind);
        os << "  "
           << Pad(std::string(mode == 1 ? "segments " : "free run ") +
                      channel.name,
                  20);
        for (std::size_t i = 0; i < 2; ++i) {
          const CompareRun& run = compare_.runs[i][mode];
          std::string cell = "failed";
          if (run.ok && ch < run.channels.size()) {
            const ChannelFit& f = run.channels[ch];
            cell = Sig(f.fit_percent, 4) + " (" + Sig(f.rms * disp.scale, 3) +
                   " " + disp.unit + ")";
          }
          os << (i == 0 ? Pad(cell, 22) : cell);
        }
        os << "\n";
      }
    }
    os << "  segments: " << compare_.num_segments << " pieces of "
       << FormatNumber(identify_options_.segment_length)
       << " s re-started from the data (the meaningful x_p fit); free run: "
          "one run from the first sample (x_p drifts on a closed-loop "
          "log)\n";
  }

  os << DiagnosticsText();

  if (!cells_.empty()) {
    std::string masses;
    for (const double m : masses_) {
      masses += (masses.empty() ? "" : ", ") + FormatNumber(m);
    }
    os << "\nclosed loop, worst case over the masses " << masses
       << " kg, reference " << references_.front()
       << (references_.size() > 1 ? " and others" : "") << " over "
       << FormatNumber(requirements_.duration) << " s:\n";
    os << "  " << Pad("plant", 12) << Pad("design", 12) << Pad("ITAE", 11)
       << Pad("overshoot", 11) << Pad("settling", 12) << Pad("ss error", 11)
       << "requirements\n";
    os << "  " << Pad("", 24) << Pad("[m s^2]", 11) << Pad("[%]", 11)
       << Pad("[s]", 12) << Pad("[mm]", 11) << "\n";
    for (const VerifyCell& cell : cells_) {
      const DesignFigures& w = cell.worst;
      os << "  " << Pad(cell.plant, 12) << Pad(cell.design, 12)
         << Pad(Sig(w.itae, 3), 11) << Pad(Sig(w.overshoot, 3), 11)
         << Pad(Sig(w.settling_time, 3), 12)
         << Pad(Sig(w.steady_state_error * 1e3, 3), 11)
         << (!w.simulated ? "a run failed"
             : cell.violations.empty()
                 ? "met"
                 : "MISSED (" + std::to_string(cell.violations.size()) + ")")
         << "\n";
    }
  }
  if (!draw_cells_.empty()) {
    os << "\nuncertainty: each design on "
       << draw_cells_.front().evaluation.plants
       << " fresh draws of the calibrated model's identified uncertainty "
          "(seed "
       << c_.tuner.seed + 1 << "), worst over the masses:\n";
    for (const DrawCell& d : draw_cells_) {
      const DesignEvaluation& e = d.evaluation;
      os << "  " << Pad(d.design, 12) << e.plants_meeting << " of " << e.plants
         << " meet the requirements ("
         << Sig(100.0 * e.plants_meeting / e.plants, 3)
         << " %, 95 % lower bound " << Sig(100.0 * d.lower_bound, 3)
         << " %, Wilson); costliest draw: " << d.worst << "\n";
    }
  }
  const std::string comparison = Comparison();
  if (!comparison.empty()) os << "\n" << comparison;
  if (!plots_note_.empty()) os << "\n" << plots_note_ << "\n";
  // The last line, what a user or a script reads first.
  os << "\n" << verdict_.Line() << "\n";
  return os.str();
}

// Whether calibrating paid off, in two lines: on the validation log (the
// segment fit of every channel) and in closed loop on the truth plant (or
// the calibrated model without one), by worst-case ITAE. The closed loop
// headlines an improvement only for a usable calibration: otherwise the
// calibrated model, and a design tuned on it, do not hold for the rig.
std::string Calibration::Comparison() const {
  std::string out;
  if (compare_.runs.size() == 2 && compare_.runs[0][1].ok &&
      compare_.runs[1][1].ok) {
    const auto& nom = compare_.runs[0][1].channels;
    const auto& cal = compare_.runs[1][1].channels;
    // A channel not better is worse, or as good when its RMS is within
    // the verdict's tolerance of the nominal's.
    std::string better, worse, same;
    for (std::size_t i = 0; i < nom.size() && i < cal.size(); ++i) {
      const bool as_good =
          i < verdict_.validation.size() && !verdict_.validation[i].worse;
      std::string& list = cal[i].fit_percent > nom[i].fit_percent ? better
                          : as_good                               ? same
                                                                  : worse;
      list += (list.empty() ? "" : ", ") + nom[i].name;
    }
    std::string fits;
    if (worse.empty() && same.empty()) {
      fits = "every channel better than nominal (" + better + ")";
    } else {
      if (!worse.empty()) fits = "worse than nominal on " + worse;
      if (!same.empty()) {
        fits += (fits.empty() ? "" : ", ") + std::string("as well as ") +
                "nominal on " + same + " (RMS within " +
                Sig(100 * verdict_options_.validation_rms_tolerance, 3) + " %)";
      }
    }
    out += "validation: the calibrated model fits " + fits + "\n";
  }
  const std::string plant = truth_ ? "truth" : "calibrated";
  const VerifyCell* nom = nullptr;
  const VerifyCell* cal = nullptr;
  for (const VerifyCell& c : cells_) {
    if (c.plant != plant) continue;
    (c.design == "nominal" ? nom : cal) = &c;
  }
  if (nom != nullptr && cal != nullptr) {
    const double a = cal->worst.itae, b = nom->worst.itae;
    const std::string errors =
        " (steady-state error " + Sig(cal->worst.steady_state_error * 1e3, 3) +
        " mm against " + Sig(nom->worst.steady_state_error * 1e3, 3) + " mm)";
    if (verdict_.level == VerdictLevel::kUsable) {
      out += "closed loop on the " + plant +
             " plant: the calibrated design's ITAE " + Sig(a, 3) +
             " m s^2 is " +
             (a < b ? Sig(100 * (b - a) / b, 2) + " % below"
                    : Sig(100 * (a - b) / b, 2) + " % above") +
             " the nominal design's " + Sig(b, 3) + errors + "\n";
    } else {
      out += "closed loop on the " + plant +
             " plant: the calibrated design's ITAE " + Sig(a, 3) +
             " m s^2, the nominal design's " + Sig(b, 3) + errors +
             "; no improvement is claimed: the calibration is " +
             ToString(verdict_.level) + "\n";
    }
  }
  return out;
}

}  // namespace hsd::app::calibrate
