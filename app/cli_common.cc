#include "cli_common.h"

#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <system_error>
#include <thread>
#include <tuple>

#include "hsd/model/atomic_file.h"
#include "hsd/model/experiments_file.h"
#include "hsd/model/internal/text.h"
#include "hsd/model/param_file.h"
#include "interrupt.h"

namespace hsd::app {
namespace fs = std::filesystem;

int ExitCodeFor(const std::exception& e) {
  if (dynamic_cast<const std::invalid_argument*>(&e) != nullptr ||
      dynamic_cast<const CLI::ParseError*>(&e) != nullptr) {
    return kExitBadInput;  // InputError is an std::invalid_argument
  }
  return kExitRunFailed;
}

std::string ExitCodesHelp(std::string_view failed,
                          std::string_view not_to_be_used) {
  return "\nExit codes: 0 ok, 1 " + std::string(failed) +
         ", 2 bad input (arguments, input files, an output that is an "
         "input or lies in a missing or read-only folder; nothing is "
         "written), " +
         (not_to_be_used.empty() ? std::string()
                                 : "3 " + std::string(not_to_be_used) + ", ") +
         "130 interrupted by SIGINT and 143 by SIGTERM (temporary files "
         "removed, children stopped).\n";
}

namespace {

// "hsd COMMAND: KIND: MESSAGE" on stderr.
void PrintTagged(std::string_view command, std::string_view kind,
                 std::string_view message) {
  PrintToStderr("hsd " + std::string(command) + ": " + std::string(kind) +
                ": " + std::string(message) + "\n");
}

}  // namespace

void PrintError(std::string_view command, std::string_view message) {
  PrintTagged(command, "error", message);
}

void PrintWarning(std::string_view command, std::string_view message) {
  PrintTagged(command, "warning", message);
}

void PrintNote(std::string_view command, std::string_view message) {
  PrintTagged(command, "note", message);
}

void RunStage(std::string_view command, int on_failure,
              const std::function<void()>& stage) {
  try {
    stage();
  } catch (const std::exception& e) {
    PrintError(command, e.what());
    throw CommandExit{on_failure == kExitForException ? ExitCodeFor(e)
                                                      : on_failure};
  }
}

void WriteOutput(std::string_view command, const std::string& path,
                 const std::function<std::string()>& text) {
  if (path.empty()) return;
  RunStage(command, kExitRunFailed, [&] { WriteFileAtomically(path, text()); });
}

void WriteOutput(std::string_view command, const std::string& path,
                 std::string_view text) {
  WriteOutput(command, path, [text] { return std::string(text); });
}

int RunFailed(std::string_view command, std::string_view message) {
  PrintError(command, message);
  return kExitRunFailed;
}

int RunCommand(std::string_view command, const std::function<int()>& body) {
  try {
    return body();
  } catch (const CommandExit& exit) {
    return exit.code;
  } catch (const std::exception& e) {
    PrintError(command, e.what());
    return ExitCodeFor(e);
  }
}

Parameters LoadParameters(const std::string& path,
                          const std::vector<std::string>& overrides) {
  Parameters p = path.empty() ? Parameters() : LoadParameterFile(path);
  for (const std::string& o : overrides) ApplyOverride(&p, o);
  std::string error;
  if (!p.IsValid(&error)) throw std::invalid_argument(error);
  return p;
}

Parameters LoadParameters(const ParamsCli& params) {
  return LoadParameters(params.file, params.overrides);
}

std::string Figure(double v) {
  if (std::isnan(v)) return "n/a";
  if (std::isinf(v)) return v > 0 ? "not settled" : "-inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

namespace {

// "T0:T1" in seconds of the re-based time; either side may be empty.
std::pair<double, double> ParseTimeRange(const std::string& flag,
                                         const std::string& text) {
  const std::size_t colon = text.find(':');
  const auto side = [&](std::string_view s, double empty) {
    if (s.empty()) return empty;
    double v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size() ||
        !std::isfinite(v)) {
      throw InputError(flag + " '" + text +
                       "' is not T0:T1 in seconds (either side may be "
                       "empty), e.g. 2.5:10");
    }
    return v;
  };
  if (colon == std::string::npos) {
    side("x", 0);  // throws the message above
  }
  const std::string_view view(text);
  const double t0 = side(view.substr(0, colon), -INFINITY);
  const double t1 = side(view.substr(colon + 1), INFINITY);
  if (!(t0 < t1)) {
    throw InputError(flag + " '" + text + "': T0 must be before T1");
  }
  return {t0, t1};
}

}  // namespace

LogReadOptions MakeLogReadOptions(const LogFormatCli& format) {
  LogReadOptions lo;
  lo.columns = ColumnMap::Parse(format.columns);
  lo.separator = ParseLogSeparator(format.separator, "--separator");
  lo.skip_lines = format.skip_lines;
  lo.drop_missing = format.drop_missing;
  if (format.windows.size() > 1) {
    throw InputError("--window is given " +
                     std::to_string(format.windows.size()) +
                     " times; give one window, and --exclude for the parts "
                     "to leave out");
  }
  for (const std::string& w : format.windows) {
    std::tie(lo.window_start, lo.window_end) = ParseTimeRange("--window", w);
  }
  for (const std::string& e : format.excludes) {
    lo.exclude.push_back(ParseTimeRange("--exclude", e));
  }
  std::string error;
  if (!lo.IsValid(&error)) throw InputError(error);
  return lo;
}

void AddParamsOptions(CLI::App* sub, std::string* params,
                      std::vector<std::string>* overrides,
                      const std::string& what) {
  sub->add_option("--params", *params,
                  what + " (TOML); default: the built-in nominal set");
  if (overrides != nullptr) {
    sub->add_option("--set", *overrides,
                    "Override one parameter of --params, KEY=VALUE in SI "
                    "units (repeatable)");
  }
}

void AddParamsOptions(CLI::App* sub, ParamsCli* params,
                      const std::string& what) {
  AddParamsOptions(sub, &params->file, &params->overrides, what);
}

void AddLogFormatOptions(CLI::App* sub, LogFormatCli* format,
                         const std::string& log_flag) {
  sub->add_option(
      "--column", format->columns,
      "Map a channel to a column of " + log_flag +
          " and its unit: CHANNEL=COLUMN[:UNIT[:MODIFIERS]], e.g. "
          "x_p=pos:mm, x_p=pos:mm:offset=-2.5,scale=1 (v * scale + offset, "
          "in UNIT), x_p=pos:%:full_scale=0.2, "
          "u=I:mA:min=4,max=20,full_scale=10 (repeatable); units: s, ms, "
          "us; m, cm, mm, um, in; m/s, mm/s, in/s; Pa, kPa, bar, MPa, psi, "
          "bar(g), bar(a), psi(g), psi(a) (absolute read as gauge); V, mV; "
          "N, kN, lbf, kgf");
  sub->add_option("--separator", format->separator,
                  "Field separator of " + log_flag +
                      " (',', ';', 'tab' or 'space' for runs of spaces); "
                      "default: detected from the header");
  sub->add_option("--skip-lines", format->skip_lines,
                  "Lines before the header of " + log_flag +
                      " to skip (a preamble); default: detected (the lines "
                      "before the first one whose field count the next "
                      "lines repeat)")
      ->check(WholeNumberIn(0, 1000000));
  sub->add_option("--window", format->windows,
                  "Read only the rows of " + log_flag +
                      " with T0 <= t <= T1, T0:T1 in seconds of the "
                      "re-based time (either side may be empty)");
  sub->add_option("--exclude", format->excludes,
                  "Leave out the rows of " + log_flag +
                      " with T0 <= t <= T1 (repeatable); the rows around "
                      "an exclusion are a gap, which no segment spans");
  sub->add_flag("--drop-missing", format->drop_missing,
                "Skip the rows of " + log_flag +
                    " with an empty or non-finite required value (counted "
                    "and reported; each leaves a gap) instead of refusing "
                    "the file");
}

int DefaultThreads() {
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

void AddThreadsOption(CLI::App* sub, int* threads, const std::string& what) {
  *threads = DefaultThreads();
  sub->add_option("--threads", *threads,
                  "Threads: " + what +
                      "; default (and 0): the available cores, here " +
                      std::to_string(DefaultThreads()))
      ->check(WholeNumberIn(0, 4096))
      ->transform(CLI::Validator(
          [](std::string& s) {
            if (s == "0") s = std::to_string(DefaultThreads());
            return std::string();
          },
          ""));
}

void AddRtolOption(CLI::App* sub, double* rtol, const std::string& what,
                   const std::string& why) {
  sub->add_option("--rtol", *rtol,
                  "Relative tolerance of CVODES for " + what + "; default " +
                      internal::Sig6(*rtol) + ": " + why)
      ->check(CLI::Validator(
          [](std::string& s) {
            double v = 0;
            const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
            if (r.ec != std::errc() || r.ptr != s.data() + s.size() ||
                !(v > 0 && v < 1)) {
              return "must be a number in (0, 1), got '" + s + "'";
            }
            return std::string();
          },
          "(0, 1)"));
}

void AddQuietOption(CLI::App* sub, bool* quiet, const std::string& what) {
  sub->add_flag("--quiet", *quiet, what);
}

void AddFitEndStopsOption(CLI::App* sub, bool* fit, double distance,
                          const std::string& what) {
  sub->add_flag("--fit-end-stops", *fit,
                "Fit the samples where x_p is within " +
                    internal::Sig6(distance) +
                    " m of 0 or cylinder.stroke (end-stop contact); "
                    "default: " +
                    what +
                    " leaves them out, since a real stop is not the model's "
                    "contact law and its force would go into friction");
}

namespace {

// The number of s, or false when s is not one.
bool ParseNumber(const std::string& s, double* v) {
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, *v);
  return r.ec == std::errc() && r.ptr == end;
}

}  // namespace

const CLI::Validator& PositiveNumber() {
  static const CLI::Validator v(
      [](std::string& s) {
        double x = 0;
        if (!ParseNumber(s, &x) || !(x > 0) || !std::isfinite(x)) {
          return "must be a positive number, got '" + s + "'";
        }
        return std::string();
      },
      "POSITIVE");
  return v;
}

const CLI::Validator& NonNegativeNumber() {
  static const CLI::Validator v(
      [](std::string& s) {
        double x = 0;
        if (!ParseNumber(s, &x) || !(x >= 0) || !std::isfinite(x)) {
          return "must be a number >= 0, got '" + s + "'";
        }
        return std::string();
      },
      "NONNEGATIVE");
  return v;
}

CLI::Validator WholeNumberIn(long long lo, long long hi) {
  const std::string range =
      "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& s) {
        long long x = 0;
        const char* end = s.data() + s.size();
        const auto r = std::from_chars(s.data(), end, x);
        if (r.ec != std::errc() || r.ptr != end || x < lo || x > hi) {
          return "must be a whole number in " + range + ", got '" + s + "'";
        }
        return std::string();
      },
      range);
}

// --- OutputPlan ------------------------------------------------------------

namespace {

// The path with symlinks and ".." resolved as far as it exists.
fs::path Resolved(const std::string& path) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(path, ec), ec);
  if (ec) p = fs::absolute(path, ec).lexically_normal();
  return p;
}

bool SameFile(const std::string& a, const std::string& b) {
  if (Resolved(a) == Resolved(b)) return true;
  std::error_code ec;  // hard links
  return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

// Whether inner lies in (or is) the folder outer.
bool Within(const fs::path& inner, const fs::path& outer) {
  auto i = inner.begin();
  for (auto o = outer.begin(); o != outer.end(); ++o, ++i) {
    if (o->empty()) continue;  // a trailing separator
    if (i == inner.end() || *i != *o) return false;
  }
  return true;
}

std::string Named(const std::string& flag, const std::string& path) {
  return flag + " '" + path + "'";
}

constexpr const char* kNothing = "; nothing was written";

// The folder must exist and be writable.
void CheckWritableFolder(const std::string& flag, const std::string& path,
                         const fs::path& folder) {
  std::error_code ec;
  const fs::path dir = folder.empty() ? fs::path(".") : folder;
  const std::string shown = dir.string();
  if (!fs::exists(dir, ec)) {
    throw InputError(Named(flag, path) + ": the folder '" + shown +
                     "' does not exist" + kNothing);
  }
  if (!fs::is_directory(dir, ec)) {
    throw InputError(Named(flag, path) + ": '" + shown + "' is not a folder" +
                     kNothing);
  }
  if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    throw InputError(Named(flag, path) + ": the folder '" + shown +
                     "' is not writable" + kNothing);
  }
}

}  // namespace

void OutputPlan::Input(std::string flag, std::string path) {
  if (!path.empty()) inputs_.push_back({std::move(flag), std::move(path)});
}

void OutputPlan::Output(std::string flag, std::string path) {
  if (!path.empty()) outputs_.push_back({std::move(flag), std::move(path)});
}

void OutputPlan::OutputFolder(std::string flag, std::string path) {
  if (!path.empty()) folders_.push_back({std::move(flag), std::move(path)});
}

void OutputPlan::Check(std::initializer_list<Path> inputs,
                       std::initializer_list<Path> outputs) {
  OutputPlan plan;
  for (const Path& in : inputs) plan.Input(in.flag, in.path);
  for (const Path& out : outputs) plan.Output(out.flag, out.path);
  plan.Check();
}

void OutputPlan::Check() const {
  for (std::size_t i = 0; i < outputs_.size(); ++i) {
    const Entry& o = outputs_[i];
    for (const Entry& in : inputs_) {
      if (SameFile(o.path, in.path)) {
        throw InputError(Named(o.flag, o.path) + " is the same file as " +
                         Named(in.flag, in.path) + kNothing);
      }
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (SameFile(o.path, outputs_[j].path)) {
        throw InputError(Named(o.flag, o.path) + " is the same file as " +
                         Named(outputs_[j].flag, outputs_[j].path) + kNothing);
      }
    }
    std::error_code ec;
    if (fs::is_directory(o.path, ec)) {
      throw InputError(Named(o.flag, o.path) + " is a folder" + kNothing);
    }
    CheckWritableFolder(o.flag, o.path, fs::path(o.path).parent_path());
  }
  for (const Entry& f : folders_) {
    const fs::path folder = Resolved(f.path);
    for (const Entry& in : inputs_) {
      if (Within(Resolved(in.path), folder)) {
        throw InputError(Named(in.flag, in.path) + " lies in the " + f.flag +
                         " folder '" + f.path + "'" + kNothing);
      }
    }
    // Created when missing: the nearest existing ancestor takes it.
    fs::path existing = fs::path(f.path);
    std::error_code ec;
    while (!existing.empty() && !fs::exists(existing, ec)) {
      existing = existing.parent_path();
    }
    if (existing == fs::path(f.path)) {
      if (!fs::is_directory(existing, ec)) continue;  // the command says so
      if (::access(existing.c_str(), W_OK | X_OK) != 0) {
        throw InputError(Named(f.flag, f.path) + " is not writable" + kNothing);
      }
      continue;
    }
    CheckWritableFolder(f.flag, f.path, existing);
  }
}

}  // namespace hsd::app
