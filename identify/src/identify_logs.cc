// Identify over several logs: one shooting problem per log (its own
// segments, noise levels and start set), joined on one theta of the shared
// parameters and those fitted per log, solved as the one-log fit is, and
// the summary split into the shared estimates and each log's.
#include <algorithm>
#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include "diagnostics_internal.h"
#include "hsd/identify/identify.h"
#include "hsd/model/internal/text.h"
#include "hsd/model/units.h"
#include "identify_internal.h"
#include "multi_log_problem.h"

namespace hsd {
namespace {

std::string Key(Param p) { return std::string(Spec(p).key); }

bool Contains(const std::vector<Param>& ps, Param p) {
  return std::find(ps.begin(), ps.end(), p) != ps.end();
}

// "log 2 'b.csv'" for messages.
std::string LogName(const std::vector<Experiment>& experiments, std::size_t i) {
  const std::string n = "log " + std::to_string(i + 1);
  return experiments[i].name.empty() ? n : n + " '" + experiments[i].name + "'";
}

}  // namespace

namespace internal {

std::string LogsReport(const IdentifySummary& summary) {
  std::string out;
  for (const LogFitSummary& l : summary.logs) {
    out += "  log " + l.name + ": " + std::to_string(l.num_samples) +
           " samples in " + std::to_string(l.num_segments) + " segments\n";
    for (const ChannelResidualStats& c : l.channels) {
      const std::string unit = " " + std::string(SiUnit(c.kind).name);
      out += "    " + c.name + ": sigma " + Sig6(c.sigma) + unit +
             (c.sigma_estimated ? " (estimated)" : " (given)") + ", rms " +
             Sig6(c.rms) + unit + ", fit " + Sig6(c.fit_percent) + " %\n";
    }
    for (const ParameterEstimate& e : l.estimates) {
      out += "    " + EstimateLine(e) + "\n";
    }
  }
  return out;
}

}  // namespace internal

IdentifySummary Identify(const Parameters& start,
                         const std::vector<Experiment>& experiments,
                         const IdentifyOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  if (experiments.empty()) {
    throw std::invalid_argument("identification needs at least one log");
  }
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("invalid identify options: " + error);
  }
  if (!start.IsValid(&error)) throw std::invalid_argument(error);
  const std::vector<Param> free_params =
      options.free.empty() ? DefaultFreeParameters() : options.free;
  const std::vector<Param>& per_log = options.per_log;
  for (std::size_t q = 0; q < per_log.size(); ++q) {
    if (!Contains(free_params, per_log[q])) {
      throw std::invalid_argument(
          "per-log parameter " + Key(per_log[q]) +
          " is not a free parameter; free it (--free) to fit it per log");
    }
    if (std::find(per_log.begin(), per_log.begin() + q, per_log[q]) !=
        per_log.begin() + q) {
      throw std::invalid_argument("per-log parameter " + Key(per_log[q]) +
                                  " is given twice");
    }
  }
  // Each log's start set.
  std::vector<Parameters> starts;
  for (std::size_t i = 0; i < experiments.size(); ++i) {
    Parameters p = start;
    for (const auto& [param, value] : experiments[i].set) {
      if (Contains(free_params, param) && !Contains(per_log, param)) {
        throw std::invalid_argument(
            LogName(experiments, i) + " sets " + Key(param) +
            ", which is fitted and shared by every log; fit it per log "
            "(--per-log " +
            Key(param) + ") or leave it out of the free parameters");
      }
      try {
        p.Set(param, value);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(LogName(experiments, i) + ": " + e.what());
      }
    }
    if (!p.IsValid(&error)) {
      throw std::invalid_argument(LogName(experiments, i) + ": " + error);
    }
    starts.push_back(std::move(p));
  }
  auto name_of = [&](std::size_t i) {
    return experiments[i].name.empty() ? "log " + std::to_string(i + 1)
                                       : experiments[i].name;
  };

  if (experiments.size() == 1) {
    IdentifySummary summary = Identify(starts[0], experiments[0].log, options);
    LogFitSummary& l = summary.logs.emplace_back();
    l.name = name_of(0);
    l.num_samples = summary.num_samples;
    l.num_segments = summary.num_segments;
    l.channels = summary.channels;
    for (const Param p : per_log) {
      for (const ParameterEstimate& e : summary.estimates) {
        if (e.param == p) l.estimates.push_back(e);
      }
    }
    l.calibrated = summary.calibrated;
    l.diagnostics = summary.diagnostics;
    return summary;
  }

  IdentifySummary summary;
  summary.calibrated = start;
  // Each log's free list: the shared entries are the first log's, so that
  // every log reads theta alike; the per-log ones start from the log's set.
  const int np = static_cast<int>(per_log.size());
  std::vector<std::vector<FreeParameter>> lists;
  std::vector<FreeParameter> global;
  for (std::size_t i = 0; i < experiments.size(); ++i) {
    std::vector<std::string> notes;
    lists.push_back(
        MakeFreeParameters(starts[i], free_params, options.bounds, &notes));
    for (std::string& n : notes) {
      const bool repeated =
          i > 0 && std::find(summary.notes.begin(), summary.notes.end(), n) !=
                       summary.notes.end();
      if (!repeated)
        summary.notes.push_back(LogName(experiments, i) + ": " + n);
    }
  }
  for (const FreeParameter& f : lists[0]) {
    if (!Contains(per_log, f.param)) global.push_back(f);
  }
  const int n_shared = static_cast<int>(global.size());
  std::vector<std::vector<int>> columns(experiments.size());
  for (std::size_t i = 0; i < experiments.size(); ++i) {
    for (const Param p : per_log) {
      for (const FreeParameter& f : lists[i]) {
        if (f.param == p) global.push_back(f);
      }
    }
    int shared = 0;
    for (FreeParameter& f : lists[i]) {
      const auto q = std::find(per_log.begin(), per_log.end(), f.param);
      if (q == per_log.end()) {
        f = global[static_cast<std::size_t>(shared)];
        columns[i].push_back(shared++);
      } else {
        columns[i].push_back(n_shared + static_cast<int>(i) * np +
                             static_cast<int>(q - per_log.begin()));
      }
    }
  }
  std::vector<std::unique_ptr<internal::ShootingProblem>> problems;
  for (std::size_t i = 0; i < experiments.size(); ++i) {
    try {
      problems.push_back(std::make_unique<internal::ShootingProblem>(
          starts[i], experiments[i].log, lists[i], options));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(LogName(experiments, i) + ": " + e.what());
    }
  }
  const internal::MultiLogProblem problem(std::move(problems), global, columns);

  std::vector<LogFitSummary> logs(experiments.size());
  for (std::size_t i = 0; i < experiments.size(); ++i) {
    logs[i].name = name_of(i);
    logs[i].num_samples = problem.log(static_cast<int>(i)).num_samples();
    logs[i].num_segments = problem.log(static_cast<int>(i)).num_segments();
    logs[i].calibrated = starts[i];
  }
  // Each log's statistics and diagnostics at the best start.
  auto diagnose = [&](const std::vector<double>& theta,
                      const std::vector<double>& states) {
    for (std::size_t i = 0; i < logs.size(); ++i) {
      const int li = static_cast<int>(i);
      const internal::ShootingProblem& lp = problem.log(li);
      const std::vector<double> th = problem.LogTheta(li, theta.data());
      const double* z = problem.LogStates(li, states.data());
      std::string why;
      if (!lp.ResidualStatistics(th.data(), z, &logs[i].channels, &why)) {
        logs[i].channels.clear();
      }
      logs[i].calibrated = problem.LogParametersAt(li, theta.data());
      logs[i].diagnostics = internal::DiagnoseShooting(
          lp, th.data(), z, experiments[i].log, options.diagnostics);
    }
    return logs[0].diagnostics;
  };
  // The names, for the per-log warnings of the analysis.
  summary.logs = logs;
  summary = internal::SolveProblem(problem, global, options, std::move(summary),
                                   t0, diagnose);

  // Split the estimates: the shared ones stay, each log gets its own. A
  // log's calibrated set holds the reported estimates (the diagnostics
  // read the weighted fit, which exact continuity moves).
  if (summary.estimates.size() == global.size()) {
    for (std::size_t i = 0; i < logs.size(); ++i) {
      for (int q = 0; q < np; ++q) {
        logs[i].estimates.push_back(summary.estimates[static_cast<std::size_t>(
            n_shared + static_cast<int>(i) * np + q)]);
      }
      if (!summary.ok()) continue;
      for (int q = 0; q < n_shared; ++q) {
        const ParameterEstimate& e = summary.estimates[q];
        logs[i].calibrated.Set(e.param, e.estimate);
      }
      for (const ParameterEstimate& e : logs[i].estimates) {
        logs[i].calibrated.Set(e.param, e.estimate);
      }
    }
  }
  const auto ns = static_cast<std::size_t>(n_shared);
  auto crop = [ns](std::vector<double>* v) {
    if (v->size() > ns) v->resize(ns);
  };
  if (summary.estimates.size() > ns) summary.estimates.resize(ns);
  if (summary.correlation.size() > ns) summary.correlation.resize(ns);
  for (std::vector<double>& row : summary.correlation) crop(&row);
  crop(&summary.spread_min);
  crop(&summary.spread_max);
  for (StartResult& s : summary.starts) {
    crop(&s.start);
    crop(&s.estimates);
  }
  summary.calibrated = start;
  if (summary.ok()) {
    for (const ParameterEstimate& e : summary.estimates) {
      summary.calibrated.Set(e.param, e.estimate);
    }
  }
  if (np > 0) {
    std::string keys;
    for (const Param p : per_log) keys += (keys.empty() ? "" : ", ") + Key(p);
    summary.notes.push_back(
        "the calibrated parameter set keeps the shared estimates and the "
        "start values of " +
        keys +
        ", which are fitted per log: each log's estimates are listed with "
        "the log in the summary and in the report (logs)");
  }
  // Analyze re-estimated each log's noise levels (analysis.h).
  for (std::size_t i = 0; i < logs.size() && i < summary.logs.size(); ++i) {
    const std::vector<ChannelResidualStats>& re = summary.logs[i].channels;
    std::vector<ChannelResidualStats>& c = logs[i].channels;
    for (std::size_t k = 0; k < c.size() && k < re.size(); ++k) {
      if (c[k].name == re[k].name) c[k].sigma_optimum = re[k].sigma_optimum;
    }
  }
  summary.logs = std::move(logs);
  summary.wall_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  return summary;
}

}  // namespace hsd
