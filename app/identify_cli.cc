#include "identify_cli.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "cli_common.h"
#include "hsd/identify/parameter_space.h"
#include "hsd/identify/report.h"
#include "hsd/model/experiments_file.h"
#include "hsd/model/file_hash.h"
#include "hsd/model/internal/text.h"
#include "hsd/model/param_file.h"

namespace hsd::app {
namespace {

// Latin hypercube starts beyond this are a typo, not a plan: each start is
// a full fit.
constexpr long long kMaxStarts = 10000;

// --noise CHANNEL=SIGMA for the fitted channels.
void ApplyNoise(const std::string& text, IdentifyOptions* o) {
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos) {
    throw InputError("--noise '" + text +
                     "' is not CHANNEL=SIGMA (e.g. p1=2e4)");
  }
  const std::string name = text.substr(0, eq);
  if (OutputChannel* channel = FindOutputChannel(o->channels, name)) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(text.substr(eq + 1), &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != text.size() - eq - 1 || !(v > 0) ||
        !std::isfinite(v)) {
      throw InputError("--noise '" + text +
                       "': the sigma must be a positive number in "
                       "SI units");
    }
    channel->noise_sigma = v;
    return;
  }
  std::string names;
  for (std::size_t i = 0; i < o->channels.size(); ++i) {
    names += (i == 0                        ? ""
              : i + 1 == o->channels.size() ? " or "
                                            : ", ") +
             o->channels[i].name;
  }
  throw InputError("--noise '" + text + "': the channel must be " + names);
}

}  // namespace

double DefaultMaxMemory() {
  const long pages = sysconf(_SC_PHYS_PAGES);
  const long page = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return 0;
  return 0.5 * static_cast<double>(pages) * static_cast<double>(page);
}

double ParseMemorySize(const std::string& text) {
  std::size_t used = 0;
  double v = -1;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  std::string unit = text.substr(used);
  if (!unit.empty() && (unit.back() == 'B' || unit.back() == 'b')) {
    unit.pop_back();
  }
  double factor = 0;
  if (unit.empty()) {
    factor = 1;
  } else if (unit.size() == 1) {
    switch (std::toupper(static_cast<unsigned char>(unit[0]))) {
      case 'K':
        factor = 1e3;
        break;
      case 'M':
        factor = 1e6;
        break;
      case 'G':
        factor = 1e9;
        break;
      case 'T':
        factor = 1e12;
        break;
      default:
        break;
    }
  }
  if (used == 0 || factor == 0 || !(v >= 0) || !std::isfinite(v)) {
    throw InputError("--max-memory '" + text +
                     "' is not a size: give bytes or a number with K, M, G "
                     "or T (e.g. 512M, 2G); 0: no limit");
  }
  return v * factor;
}

void AddFitOptions(CLI::App* sub, FitCliOptions* o) {
  // The default free set as the help names it: the extensions of
  // docs/model.md section 8 in it are left out of the list.
  std::string free;
  for (const Param p : DefaultFreeParameters()) {
    if (IsExtension(p, nullptr)) continue;
    free += (free.empty() ? "" : ", ") + std::string(Spec(p).key);
  }
  sub->add_option(
      "--free", o->free,
      "Parameters to fit, KEY,KEY,... (repeatable); default: " + free);
  sub->add_option("--fix", o->fix,
                  "Parameters to keep at their start value, KEY,KEY,... "
                  "(removed from the free set; repeatable)");
  sub->add_option("--bound", o->bounds,
                  "Bounds of a free parameter, KEY=LOWER:UPPER in SI units; "
                  "either side may be empty to keep its default (e.g. "
                  "friction.coulomb=0:500, leakage.internal=1e-14:); "
                  "defaults: log-scale keys nominal/100..nominal*100, others "
                  "the table range with an infinite side at 10x the start");
  std::string channels;
  for (const OutputChannel& c : IdentifyOptions().channels) {
    channels += (channels.empty() ? "" : ", ") + c.name;
  }
  sub->add_option("--noise", o->noise,
                  "Noise standard deviation of a channel in SI units, "
                  "CHANNEL=SIGMA (" +
                      channels +
                      "); default: estimated from the data (repeatable)");
  AddDefaultedOption(sub, "--segment-length", &o->segment_length,
                     "Length of a shooting segment [s]")
      ->check(PositiveNumber());
  AddDefaultedOption(sub, "--continuity-weight", &o->continuity_weight,
                     "Weight of the continuity residuals at the segment joints")
      ->check(PositiveNumber());
  AddDefaultedOption(
      sub, "--jacobian", &o->jacobian,
      "'sensitivity' (CVODES forward sensitivities) or 'numeric' "
      "(Ceres central differences, the reference)")
      ->check(CLI::IsMember({"sensitivity", "numeric"}));
  AddDefaultedOption(sub, "--loss", &o->loss,
                     "Robust loss on each measurement residual: none, huber or "
                     "cauchy")
      ->check(CLI::IsMember({"none", "huber", "cauchy"}));
  AddDefaultedOption(sub, "--loss-scale", &o->loss_scale,
                     "Scale of the robust loss, in noise standard deviations")
      ->check(PositiveNumber());
  AddDefaultedOption(sub, "--starts", &o->starts,
                     "Starts: the start file, then Latin hypercube points in "
                     "the bounds; the best fit is kept")
      ->check(WholeNumberIn(1, kMaxStarts));
  AddDefaultedOption(sub, "--seed", &o->seed, "Seed of the Latin hypercube");
  AddThreadsOption(sub, &o->threads,
                   "parallel starts, or parallel segments for one start");
  AddDefaultedOption(sub, "--max-iterations", &o->max_iterations,
                     "Levenberg-Marquardt iteration limit")
      ->check(WholeNumberIn(0, 1000000));
  sub->add_option("--max-memory", o->max_memory,
                  "Memory the fit may take, SIZE in bytes or with K, M, G "
                  "(e.g. 4G); the fit's estimate is checked before any "
                  "work; 0: no limit; default: half the physical memory");
  AddFitEndStopsOption(sub, &o->fit_end_stops,
                       IdentifyOptions().end_stop_distance, "the fit");
  AddRtolOption(sub, &o->rtol, "the segment integrations",
                "their error stays below the measurement noise and the "
                "sensitivities are accurate enough for Levenberg-Marquardt");
}

std::string UnresolvedDynamicsWarning(const Parameters& start, const Log& log) {
  using internal::Sig6;
  const std::vector<double>& t = log.channels[Index(Channel::kT)].values;
  // The median of the first intervals: the sampling, not a gap.
  std::vector<double> dt;
  for (std::size_t k = 1; k < t.size() && k <= 10001; ++k) {
    dt.push_back(t[k] - t[k - 1]);
  }
  if (dt.empty()) return "";
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  const double nyquist = 0.5 / dt[dt.size() / 2];
  const double f_h =
      start.HydraulicNaturalFrequency(0.5 * start[Param::kStroke]) /
      (2 * std::numbers::pi);
  if (!(f_h > nyquist)) return "";
  return "load.mass = " + Sig6(start[Param::kLoadMass]) +
         " kg and fluid.bulk_modulus = " + Sig6(start[Param::kBulkModulus]) +
         " Pa put the hydraulic natural frequency at mid-stroke at " +
         Sig6(f_h) + " Hz (docs/model.md section 3.2), above the log's " +
         "Nyquist frequency of " + Sig6(nyquist) +
         " Hz: the log cannot show these dynamics, so the fit is "
         "ill-conditioned and its stiff integrations take many times longer "
         "(up to --max-iterations iterations); check load.mass (piston, rod "
         "and load together) and fluid.bulk_modulus";
}

void PrintFitNotesAndWarnings(std::string_view command,
                              const IdentifySummary& summary,
                              std::size_t printed) {
  for (const std::string& n : summary.notes) PrintNote(command, n);
  for (std::size_t i = printed; i < summary.warnings.size(); ++i) {
    PrintWarning(command, summary.warnings[i]);
  }
}

IdentifyOptions MakeIdentifyOptions(const FitCliOptions& c) {
  IdentifyOptions o;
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
    throw InputError("--fix leaves no parameter to fit");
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
  o.fit_end_stops = c.fit_end_stops;
  o.max_memory =
      c.max_memory.empty() ? DefaultMaxMemory() : ParseMemorySize(c.max_memory);
  std::string error;
  if (!o.IsValid(&error)) throw InputError(error);
  return o;
}

IdentifyOutputs FormatIdentifyOutputs(const IdentifySummary& summary,
                                      const IdentifyOptions& options,
                                      const std::string& data_path,
                                      const std::string& start_path,
                                      std::string_view tool) {
  return FormatIdentifyOutputs(
      summary, options, std::vector<std::string>{data_path}, start_path, tool);
}

IdentifyOutputs FormatIdentifyOutputs(
    const IdentifySummary& summary, const IdentifyOptions& options,
    const std::vector<std::string>& data_paths, const std::string& start_path,
    std::string_view tool) {
  IdentificationProvenance src;
  std::string data_path;
  for (const std::string& path : data_paths) {
    const std::string sha = Sha256File(path);
    data_path += (data_path.empty() ? "" : ", ") + path;
    src.data_sha256 += (src.data_sha256.empty() ? "" : ", ") + sha;
    if (data_paths.size() > 1) src.log_sha256.push_back(sha);
  }
  src.data_file = data_path;
  src.start_file = start_path;
  src.date = UtcNow();
  src.version = ToolkitVersion();
  FormatOptions fo;
  fo.header = "Calibrated by " + std::string(tool) + " " + src.version +
              " on " + src.date + " from " + data_path + " (sha256 " +
              src.data_sha256 +
              ").\nThe [identification] table at the end holds the "
              "estimates, their uncertainty and the run.";
  // A fitted value is no longer the table's assumption or the paper's.
  for (const ParameterEstimate& e : summary.estimates) {
    fo.sources[e.param] = "fitted by " + std::string(tool) + " to " +
                          data_path + " (see [identification])";
  }
  fo.extra_toml = FormatIdentificationToml(summary, options, src);
  IdentifyOutputs out;
  out.toml = FormatParameterToml(summary.calibrated, fo);
  out.report = IdentificationReportJson(summary, options, src);
  return out;
}

CLI::Option* AddFitDataOptions(CLI::App* sub, FitDataCli* o,
                               const std::string& data_help, bool per_log) {
  CLI::Option* data = sub->add_option(
      "--data", o->data,
      data_help + (per_log ? "; repeatable: several logs fitted together, "
                             "every parameter shared unless --per-log"
                           : "; repeatable: one table per log"));
  CLI::Option* experiments =
      sub->add_option("--experiments", o->experiments,
                      "Experiments file (TOML): one [[log]] table per log "
                      "with data = \"FILE\" (relative to this file) and "
                      "optionally set = { \"load.mass\" = 20.0 } (values "
                      "known for that log, SI units), columns = { x_p = "
                      "\"pos:mm\" } and separator, as --column and "
                      "--separator; instead of --data")
          ->check(CLI::ExistingFile);
  data->excludes(experiments);
  if (!per_log) return data;
  sub->add_option("--per-log", o->per_log,
                  "Fit KEY once per log instead of once for all logs "
                  "(repeatable or KEY,KEY; e.g. load.mass, the sensor "
                  "offsets); it must be free");
  return data;
}

void RequireFitData(const FitDataCli& o) {
  if (o.data.empty() && o.experiments.empty()) {
    throw InputError(
        "give the rig log with --data (or several with --data "
        "A --data B, or --experiments FILE)");
  }
}

FitData LoadFitData(const FitDataCli& o, const LogReadOptions& format) {
  RequireFitData(o);
  FitData out;
  if (!o.experiments.empty()) {
    out.several = true;
    for (const ExperimentEntry& e :
         ReadExperimentsFile(o.experiments, format)) {
      out.experiments.push_back({e.path, ReadLog(e.path, e.read), e.set});
      out.paths.push_back(e.path);
    }
  } else {
    out.several = o.data.size() > 1;
    for (const std::string& path : o.data) {
      out.experiments.push_back({path, ReadLog(path, format), {}});
      out.paths.push_back(path);
    }
  }
  std::string keys;
  for (const std::string& k : o.per_log) keys += k + ",";
  out.per_log = ParseParameterList(keys);
  if (!out.per_log.empty() && !out.several) {
    throw InputError(
        "--per-log needs several logs (--data A --data B or "
        "--experiments)");
  }
  return out;
}

std::vector<Parameters> SetsForExperiment(const std::vector<Parameters>& sets,
                                          const Experiment& e) {
  std::vector<Parameters> at = sets;
  for (Parameters& p : at) {
    for (const auto& [param, value] : e.set) p.Set(param, value);
    std::string error;
    if (!p.IsValid(&error)) throw InputError(e.name + ": " + error);
  }
  return at;
}

IdentifySummary IdentifyFitData(const Parameters& start, const FitData& data,
                                IdentifyOptions options) {
  if (!data.several) return Identify(start, data.experiments[0].log, options);
  options.per_log = data.per_log;
  return Identify(start, data.experiments, options);
}

}  // namespace hsd::app
