// hsd identify: fit drive parameters to a rig log (multiple shooting,
// Ceres, CVODES sensitivities) and write a calibrated parameter file.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>

#include "cli_common.h"
#include "commands.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/report.h"
#include "hsd/model/atomic_file.h"
#include "hsd/model/file_hash.h"
#include "hsd/model/log.h"
#include "hsd/model/param_file.h"

namespace hsd::app {
namespace {

constexpr const char* kCmd = "identify";

struct IdentifyCliOptions {
  std::string params;
  std::vector<std::string> overrides;
  std::string data;
  std::vector<std::string> columns;
  std::string separator;
  std::string out;
  std::string report;
  std::vector<std::string> free;
  std::vector<std::string> fix;
  std::vector<std::string> bounds;
  std::vector<std::string> noise;
  double segment_length = IdentifyOptions().segment_length;
  double continuity_weight = IdentifyOptions().continuity_weight;
  std::string jacobian = "sensitivity";
  std::string loss = "none";
  double loss_scale = IdentifyOptions().loss_scale;
  int starts = 1;
  std::uint64_t seed = 1;
  int threads = 1;
  int max_iterations = IdentifyOptions().max_iterations;
  double rtol = IdentifyOptions().rtol;
  bool quiet = false;
};

// --noise CHANNEL=SIGMA for the fitted channels.
void ApplyNoise(const std::string& text, IdentifyOptions* o) {
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos) {
    throw std::invalid_argument("--noise '" + text +
                                "' is not CHANNEL=SIGMA (e.g. p1=2e4)");
  }
  const std::string name = text.substr(0, eq);
  for (std::size_t i = 0; i < kFitChannels.size(); ++i) {
    if (Spec(kFitChannels[i]).name != name) continue;
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(text.substr(eq + 1), &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != text.size() - eq - 1 || !(v > 0) ||
        !std::isfinite(v)) {
      throw std::invalid_argument("--noise '" + text +
                                  "': the sigma must be a positive number in "
                                  "SI units");
    }
    o->noise_sigma[i] = v;
    return;
  }
  throw std::invalid_argument("--noise '" + text +
                              "': the channel must be x_p, p1, p2 or x_s");
}

int RunIdentify(const IdentifyCliOptions& c) {
  Parameters start;
  Log log;
  IdentifyOptions o;
  try {
    start = LoadParameters(c.params, c.overrides);
    LogReadOptions lo;
    lo.columns = ColumnMap::Parse(c.columns);
    if (c.separator.size() > 1) {
      throw std::invalid_argument("--separator takes one character");
    }
    lo.separator = c.separator.empty() ? 0 : c.separator[0];
    std::string error;
    if (!lo.IsValid(&error)) throw std::invalid_argument(error);
    log = ReadLog(c.data, lo);

    std::vector<Param> free;
    for (const std::string& f : c.free) {
      for (const Param p : ParseParameterList(f)) {
        if (std::find(free.begin(), free.end(), p) == free.end()) {
          free.push_back(p);
        }
      }
    }
    if (free.empty()) free = DefaultFreeParameters();
    for (const std::string& f : c.fix) {
      for (const Param p : ParseParameterList(f)) {
        free.erase(std::remove(free.begin(), free.end(), p), free.end());
      }
    }
    o.free = free;
    if (o.free.empty()) {
      throw std::invalid_argument("--fix leaves no parameter to fit");
    }
    for (const std::string& b : c.bounds) o.bounds.push_back(ParseBound(b));
    for (const std::string& n : c.noise) ApplyNoise(n, &o);
    o.segment_length = c.segment_length;
    o.continuity_weight = c.continuity_weight;
    o.jacobian = c.jacobian == "numeric" ? JacobianMode::kNumeric
                                         : JacobianMode::kSensitivity;
    o.loss = c.loss == "huber"    ? RobustLoss::kHuber
             : c.loss == "cauchy" ? RobustLoss::kCauchy
                                  : RobustLoss::kNone;
    o.loss_scale = c.loss_scale;
    o.starts = c.starts;
    o.seed = c.seed;
    o.num_threads = c.threads;
    o.max_iterations = c.max_iterations;
    o.rtol = c.rtol;
    if (!c.quiet) {
      o.progress = [](std::string_view line) {
        std::cerr << "hsd identify: " << line << "\n";
      };
    }
    if (!o.IsValid(&error)) throw std::invalid_argument(error);
  } catch (const std::exception& e) {
    PrintError(kCmd, e.what());
    return kExitBadInput;
  }

  IdentifySummary summary;
  try {
    summary = Identify(start, log, o);
  } catch (const std::invalid_argument& e) {
    PrintError(kCmd, e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    PrintError(kCmd, e.what());
    return kExitRunFailed;
  }
  if (!c.quiet) std::cerr << summary.BriefReport();
  if (!summary.ok()) {
    PrintError(kCmd, "the fit failed: " + summary.message);
    return kExitRunFailed;
  }
  for (const std::string& n : summary.notes) PrintWarning(kCmd, n);
  for (const std::string& w : summary.warnings) PrintWarning(kCmd, w);

  try {
    IdentificationProvenance src;
    src.data_file = c.data;
    src.data_sha256 = Sha256File(c.data);
    src.start_file = c.params;
    src.date = UtcNow();
    src.version = ToolkitVersion();
    FormatOptions fo;
    fo.header = "Calibrated by hsd identify " + src.version + " on " +
                src.date + " from " + c.data + " (sha256 " + src.data_sha256 +
                ").\nThe [identification] table at the end holds the "
                "estimates, their uncertainty and the run.";
    fo.extra_toml = FormatIdentificationToml(summary, o, src);
    const std::string toml = FormatParameterToml(summary.calibrated, fo);
    std::string report;
    if (!c.report.empty()) {
      report = IdentificationReportJson(summary, o, src).dump(2) + "\n";
    }
    WriteFileAtomically(c.out, toml);
    if (!c.report.empty()) WriteFileAtomically(c.report, report);
  } catch (const std::exception& e) {
    PrintError(kCmd, e.what());
    return kExitRunFailed;
  }
  return kExitOk;
}

}  // namespace

void AddIdentifyCommand(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<IdentifyCliOptions>();
  CLI::App* sub = app.add_subcommand(
      "identify",
      "Fit drive parameters (by default bulk modulus, leakages and friction) "
      "to a rig log by multiple shooting: output error on x_p, p1, p2 (and "
      "x_s when logged), each segment's start state estimated, the Jacobian "
      "from CVODES forward sensitivities. Writes a complete parameter file "
      "with an [identification] table.");
  sub->add_option("--params", o->params,
                  "Start parameter file (TOML); default: the nominal set")
      ->check(CLI::ExistingFile);
  sub->add_option("--set", o->overrides,
                  "Override one start parameter, KEY=VALUE in SI units "
                  "(repeatable)");
  sub->add_option("--data", o->data,
                  "Rig log (CSV) with t, u, x_p, p1, p2 (x_s, v_p, force used "
                  "when present)")
      ->required();
  sub->add_option("--column", o->columns,
                  "Map a channel to a column of --data and its unit: "
                  "CHANNEL=COLUMN[:UNIT], e.g. x_p=pos:mm (repeatable)");
  sub->add_option("--separator", o->separator,
                  "Field separator of --data; default: detected");
  sub->add_option("--out", o->out, "Calibrated parameter file (TOML)")
      ->required();
  sub->add_option("--report", o->report,
                  "Report (JSON): estimates, correlation matrix, residual "
                  "statistics, fit %, multistart spread");
  sub->add_option("--free", o->free,
                  "Parameters to fit, KEY,KEY,... (repeatable); default: "
                  "fluid.bulk_modulus, leakage.internal, leakage.external, "
                  "friction.viscous, friction.coulomb, friction.stiction, "
                  "friction.stribeck_velocity, friction.seal_coefficient");
  sub->add_option("--fix", o->fix,
                  "Parameters to keep at their start value, KEY,KEY,... "
                  "(removed from the free set; repeatable)");
  sub->add_option("--bound", o->bounds,
                  "Bounds of a free parameter, KEY=LOWER:UPPER in SI units; "
                  "either side may be empty to keep its default (e.g. "
                  "friction.coulomb=0:500, leakage.internal=1e-14:); "
                  "defaults: log-scale keys nominal/100..nominal*100, others "
                  "the table range with an infinite side at 10x the start");
  sub->add_option("--noise", o->noise,
                  "Noise standard deviation of a channel in SI units, "
                  "CHANNEL=SIGMA (x_p, p1, p2, x_s); default: estimated from "
                  "the data (repeatable)");
  sub->add_option("--segment-length", o->segment_length,
                  "Length of a shooting segment [s]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--continuity-weight", o->continuity_weight,
                  "Weight of the continuity residuals at the segment joints")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--jacobian", o->jacobian,
                  "'sensitivity' (CVODES forward sensitivities) or 'numeric' "
                  "(Ceres central differences, the reference)")
      ->capture_default_str()
      ->check(CLI::IsMember({"sensitivity", "numeric"}));
  sub->add_option("--loss", o->loss,
                  "Robust loss on each measurement residual: none, huber or "
                  "cauchy")
      ->capture_default_str()
      ->check(CLI::IsMember({"none", "huber", "cauchy"}));
  sub->add_option("--loss-scale", o->loss_scale,
                  "Scale of the robust loss, in noise standard deviations")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--starts", o->starts,
                  "Starts: the start file, then Latin hypercube points in "
                  "the bounds; the best fit is kept")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--seed", o->seed, "Seed of the Latin hypercube")
      ->capture_default_str();
  sub->add_option("--threads", o->threads,
                  "Threads: parallel starts, or parallel segments for one "
                  "start")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--max-iterations", o->max_iterations,
                  "Levenberg-Marquardt iteration limit")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--rtol", o->rtol,
                  "Relative tolerance of the CVODES segment integrations")
      ->capture_default_str();
  sub->add_flag("--quiet", o->quiet,
                "No per-iteration progress and no summary on stderr");
  commands->entries.emplace_back(sub, [o] { return RunIdentify(*o); });
}

}  // namespace hsd::app
