// hsd profile: the profile likelihood of one fitted parameter (every other
// free parameter re-fitted with it held at points of a range) and its
// likelihood-ratio 95 % interval next to the Wald one, with --plot its
// picture.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <string>

#include "check_cli.h"
#include "cli_common.h"
#include "commands.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/profile.h"
#include "hsd/model/atomic_file.h"
#include "hsd/model/internal/text.h"
#include "hsd/model/log.h"
#include "identify_cli.h"
#include "interrupt.h"
#include "plot_script.h"
#include "profile_cli.h"

namespace hsd::app {
namespace {

constexpr const char* kCmd = "profile";

struct ProfileCliOptions {
  ParamsCli params;
  std::string data;
  LogFormatCli format;
  std::string parameter;
  int points = ProfileOptions().points;
  std::string range;
  std::string out;
  std::string plot;
  FitCliOptions fit;
  bool quiet = false;
};

// "LO:HI" to the two ends; throws std::invalid_argument.
void ParseRange(const std::string& text, double* lo, double* hi) {
  const auto colon = text.find(':');
  std::size_t used_lo = 0, used_hi = 0;
  try {
    if (colon == std::string::npos) throw std::invalid_argument("");
    const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
    *lo = std::stod(a, &used_lo);
    *hi = std::stod(b, &used_hi);
    if (used_lo != a.size() || used_hi != b.size()) {
      throw std::invalid_argument("");
    }
  } catch (const std::exception&) {
    throw std::invalid_argument("--range '" + text +
                                "': expected LO:HI (two numbers)");
  }
}

// tools/plot.py profile's arguments for the written profile: what the CSV
// does not hold (the estimate, both intervals, the threshold, the open
// sides, the scale), each number to the last digit.
std::vector<std::string> PlotArguments(const ProfileSummary& p,
                                       const ProfileCliOptions& c) {
  const auto g = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return std::string(buf);
  };
  std::vector<std::string> args = {
      c.out,         c.plot,
      "--estimate",  g(p.estimate),
      "--wald",      g(p.wald_lower) + ":" + g(p.wald_upper),
      "--interval",  g(p.lower95) + ":" + g(p.upper95),
      "--threshold", g(p.threshold)};
  if (p.lower_open) args.push_back("--lower-open");
  if (p.upper_open) args.push_back("--upper-open");
  if (Spec(p.parameter).log_scale) args.push_back("--log");
  return args;
}

int RunProfile(const ProfileCliOptions& c) {
  Parameters start;
  Log log;
  IdentifyOptions o;
  ProfileOptions po;
  RunStage(kCmd, kExitBadInput, [&] {
    OutputPlan::Check({{"--params", c.params.file}, {"--data", c.data}},
                      {{"--out", c.out}, {"--plot", c.plot}});
    if (!c.plot.empty() && c.out.empty()) {
      throw InputError("--plot draws the profile it writes: give --out");
    }
    start = LoadParameters(c.params);
    log = ReadLog(c.data, MakeLogReadOptions(c.format));
    o = MakeIdentifyOptions(c.fit);
    double lower = std::numeric_limits<double>::quiet_NaN();
    double upper = lower;
    if (!c.range.empty()) ParseRange(c.range, &lower, &upper);
    po = MakeProfileOptions(c.parameter, c.points, o.num_threads, lower, upper);
    RequireLogPassesChecks(log, start, o.free);
  });

  ProfileSummary profile;
  RunStage(kCmd, kExitForException, [&] {
    profile = FitAndProfile(start, log, o, po, [&](const IdentifySummary& f) {
                if (!c.quiet) PrintToStderr(f.BriefReport());
              }).profile;
  });
  std::cout << profile.Brief() << "\n";
  std::cout << "  " << profile.points.size() << " points, "
            << internal::Sig6(profile.wall_time /
                              static_cast<double>(profile.points.size()))
            << " s per point (" << po.num_threads << " at once)\n";
  for (const ProfilePoint& p : profile.points) {
    if (!p.ok) {
      PrintWarning(kCmd, "the re-fit at " + internal::Sig6(p.value) +
                             " failed: " + p.message);
    }
  }
  if (!c.out.empty()) {
    RunStage(kCmd, kExitRunFailed,
             [&] { WriteFileAtomically(c.out, ProfileCsv(profile)); });
  }
  if (!c.plot.empty()) {
    RunStage(kCmd, kExitRunFailed,
             [&] { RunPlotScript("profile", PlotArguments(profile, c)); });
  }
  return kExitOk;
}

}  // namespace

ProfileOptions MakeProfileOptions(const std::string& parameter, int points,
                                  int threads, double lower, double upper) {
  const std::vector<Param> key = ParseParameterList(parameter);
  if (key.size() != 1) {
    throw std::invalid_argument("--parameter takes one key, got '" + parameter +
                                "'");
  }
  ProfileOptions po;
  po.parameter = key[0];
  po.points = points;
  po.num_threads = threads;
  po.lower = lower;
  po.upper = upper;
  std::string why;
  if (!po.IsValid(&why)) throw std::invalid_argument(why);
  return po;
}

FitProfile FitAndProfile(
    const Parameters& start, const Log& log, const IdentifyOptions& o,
    const ProfileOptions& po,
    const std::function<void(const IdentifySummary&)>& fitted) {
  FitProfile r;
  r.fit = Identify(start, log, o);
  if (!r.fit.ok()) throw std::runtime_error("the fit failed: " + r.fit.message);
  if (fitted) fitted(r.fit);
  r.profile = ProfileLikelihood(r.fit, log, o, po);
  return r;
}

namespace {

void AddProfileOptions(CLI::App* sub, ProfileCliOptions* o) {
  AddParamsOptions(sub, &o->params, "Start parameter file");
  sub->add_option("--data", o->data, "Rig log (CSV), as for hsd identify")
      ->required();
  AddLogFormatOptions(sub, &o->format, "--data");
  sub->add_option("--parameter", o->parameter,
                  "The parameter to profile (a key of the free set)")
      ->required();
  sub->add_option("--points", o->points,
                  "Points of the profile, evenly spaced in the fitting scale "
                  "(logarithmic for log-scale keys)")
      ->capture_default_str();
  sub->add_option("--range", o->range,
                  "LO:HI in the parameter's unit (default: the estimate +- 4 "
                  "Wald std, cut to the fit bounds)");
  sub->add_option("--out", o->out,
                  "Profile (CSV): value, ok, cost, delta, iterations and the "
                  "re-fitted parameters");
  sub->add_option("--plot", o->plot,
                  "Picture (PNG) of --out: the profile's cost rise against "
                  "the parameter, the 95 % threshold, the likelihood-ratio "
                  "and the Wald intervals, drawn by tools/plot.py profile "
                  "with matplotlib (HSD_PYTHON, HSD_PLOT_SCRIPT as for hsd "
                  "calibrate)");
  AddFitOptions(sub, &o->fit);
  AddQuietOption(sub, &o->quiet, "No fit summary on stderr");
}

}  // namespace

Command ProfileCommand() {
  return MakeCommand<ProfileCliOptions>(
      kCmd, RunProfile,
      "Profile likelihood of one parameter: fit as hsd identify does, then "
      "hold the parameter at points of a range, re-fit every other free "
      "parameter at each, and print the likelihood-ratio 95 % interval "
      "(where the cost rises by chi2_1(0.95) / 2 = 1.92 noise variances) "
      "next to the Wald one.",
      ExitCodesHelp("the fit or every profile point failed"),
      AddProfileOptions);
}

}  // namespace hsd::app
