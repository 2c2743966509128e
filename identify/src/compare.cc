#include "hsd/identify/compare.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "channel_eval.h"
#include "diagnostics_internal.h"
#include "hsd/identify/identify.h"
#include "hsd/model/internal/csv_writer.h"
#include "hsd/model/internal/text.h"
#include "shooting_problem.h"

namespace hsd {
namespace {

constexpr auto Num = internal::Sig6;  // hsd/model/internal/text.h

using internal::Predict;
using internal::ShootingProblem;

IdentifyOptions ShootingOptions(const CompareOptions& o) {
  IdentifyOptions io;
  io.segment_length = o.segment_length;
  io.velocity_window = o.velocity_window;
  io.rtol = o.rtol;
  io.atol_fraction = o.atol_fraction;
  io.max_steps = o.max_steps;
  io.channels = o.channels;
  io.fit_end_stops = o.fit_end_stops;
  return io;
}

CompareRun Run(const ShootingProblem& problem, CompareMode mode) {
  CompareRun run;
  run.mode = mode;
  const std::vector<double> states = problem.StartStates();
  run.ok = problem.Simulate(nullptr, states.data(), &run.trace, &run.message);
  if (!run.ok) {
    run.trace.clear();
    return run;
  }
  for (std::size_t c = 0; c < problem.channels().size(); ++c) {
    const OutputChannel& ch = problem.channels()[c];
    const std::vector<double>& y = problem.measured(static_cast<int>(c));
    std::vector<double> y_hat(y.size());
    double ss = 0;
    long n = 0;
    for (std::size_t k = 0; k < y.size(); ++k) {
      y_hat[k] = Predict(ch, run.trace[k], problem.start());
      // NaN where no segment covers the sample (after a gap, in end-stop
      // contact).
      if (std::isfinite(y[k]) && std::isfinite(y_hat[k])) {
        ss += (y_hat[k] - y[k]) * (y_hat[k] - y[k]);
        ++n;
      }
    }
    ChannelFit fit;
    fit.name = ch.name;
    fit.kind = ch.kind;
    fit.fit_percent = FitPercent(y, y_hat);
    fit.rms = n > 0 ? std::sqrt(ss / static_cast<double>(n)) : 0.0;
    run.channels.push_back(fit);
    run.predicted.push_back(std::move(y_hat));
  }
  return run;
}

}  // namespace

bool CompareOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (!(segment_length > 0) || !std::isfinite(segment_length)) {
    return fail("segment_length = " + Num(segment_length) +
                " s must be positive");
  }
  if (velocity_window < 3) {
    return fail("velocity_window = " + std::to_string(velocity_window) +
                " must be at least 3 samples");
  }
  if (!(rtol > 0 && rtol < 1)) {
    return fail("rtol = " + Num(rtol) + " must lie in (0, 1)");
  }
  if (!(atol_fraction > 0) || !std::isfinite(atol_fraction)) {
    return fail("atol_fraction = " + Num(atol_fraction) + " must be positive");
  }
  if (max_steps < 1) {
    return fail("max_steps = " + std::to_string(max_steps) +
                " must be at least 1");
  }
  std::string diagnostics_error;
  if (!diagnostics.IsValid(&diagnostics_error)) {
    return fail("diagnostics: " + diagnostics_error);
  }
  return internal::ValidChannels(channels, error);
}

std::string ToString(CompareMode mode) {
  return mode == CompareMode::kFreeRun ? "free-run" : "segments";
}

bool CompareResult::ok() const {
  for (const auto& pair : runs) {
    for (const CompareRun& r : pair) {
      if (!r.ok) return false;
    }
  }
  return true;
}

double FitPercent(const std::vector<double>& y,
                  const std::vector<double>& y_hat) {
  double sum = 0;
  long n = 0;
  for (std::size_t k = 0; k < y.size() && k < y_hat.size(); ++k) {
    if (std::isfinite(y[k]) && std::isfinite(y_hat[k])) {
      sum += y[k];
      ++n;
    }
  }
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  const double mean = sum / static_cast<double>(n);
  double err = 0, spread = 0;
  for (std::size_t k = 0; k < y.size() && k < y_hat.size(); ++k) {
    if (std::isfinite(y[k]) && std::isfinite(y_hat[k])) {
      err += (y[k] - y_hat[k]) * (y[k] - y_hat[k]);
      spread += (y[k] - mean) * (y[k] - mean);
    }
  }
  if (spread == 0) {
    return err == 0 ? 100.0 : -std::numeric_limits<double>::infinity();
  }
  return 100.0 * (1.0 - std::sqrt(err / spread));
}

CompareResult Compare(const Log& log, const std::vector<Parameters>& sets,
                      const CompareOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("invalid compare options: " + error);
  }
  CompareResult result;
  const IdentifyOptions io = ShootingOptions(options);
  for (const Parameters& p : sets) {
    if (!p.IsValid(&error)) throw std::invalid_argument(error);
    // Both problems check the log; the free run is one segment.
    const ShootingProblem segments(p, log, {}, io);
    const ShootingProblem free_run(p, log, {}, io, true);
    if (result.channels.empty()) {
      result.channels = segments.channels();
      result.t = log.get(Channel::kT);
      result.num_segments = segments.num_segments();
    }
    CompareRun segment_run = Run(segments, CompareMode::kSegments);
    if (segment_run.ok) {
      const std::vector<double> states = segments.StartStates();
      segment_run.diagnostics = internal::DiagnoseShooting(
          segments, nullptr, states.data(), log, options.diagnostics);
    }
    result.runs.push_back(
        {Run(free_run, CompareMode::kFreeRun), std::move(segment_run)});
  }
  return result;
}

std::string FormatCompareTable(const CompareResult& result,
                               const std::vector<std::string>& labels) {
  std::ostringstream os;
  std::size_t width = 10;
  for (const std::string& l : labels) width = std::max(width, l.size());
  char buf[512];
  std::snprintf(buf, sizeof buf, "%-3s  %-*s  %-8s  %-7s  %10s  %s\n", "set",
                static_cast<int>(width), "parameters", "mode", "channel",
                "fit [%]", "RMS error");
  os << buf;
  for (std::size_t i = 0; i < result.runs.size(); ++i) {
    const std::string label = i < labels.size() ? labels[i] : "";
    for (const CompareRun& run : result.runs[i]) {
      if (!run.ok) {
        std::snprintf(buf, sizeof buf, "%-3zu  %-*s  %-8s  failed: %s\n", i + 1,
                      static_cast<int>(width), label.c_str(),
                      ToString(run.mode).c_str(), run.message.c_str());
        os << buf;
        continue;
      }
      for (const ChannelFit& f : run.channels) {
        const std::string unit(SiUnit(f.kind).name);
        std::snprintf(buf, sizeof buf,
                      "%-3zu  %-*s  %-8s  %-7s  %10.3f  %.4g %s\n", i + 1,
                      static_cast<int>(width), label.c_str(),
                      ToString(run.mode).c_str(), f.name.c_str(), f.fit_percent,
                      f.rms, unit.c_str());
        os << buf;
      }
    }
  }
  return os.str();
}

std::string FormatCompareCsv(const Log& log, const CompareResult& result) {
  std::string out = "t";
  std::vector<std::vector<double>> measured;
  for (const OutputChannel& c : result.channels) {
    out += "," + c.name;
    measured.push_back(internal::Measure(c, log));
  }
  for (std::size_t i = 0; i < result.runs.size(); ++i) {
    for (const CompareRun& run : result.runs[i]) {
      const std::string suffix =
          (run.mode == CompareMode::kFreeRun ? "_free_" : "_segments_") +
          std::to_string(i + 1);
      for (const OutputChannel& c : result.channels) {
        out += "," + c.name + suffix;
      }
    }
  }
  out += "\n";
  internal::CsvWriter w;
  w.Text(out);
  for (std::size_t k = 0; k < result.t.size(); ++k) {
    w.Number(result.t[k]);
    for (const std::vector<double>& y : measured) w.Number(y[k]);
    for (const auto& pair : result.runs) {
      for (const CompareRun& run : pair) {
        for (std::size_t c = 0; c < result.channels.size(); ++c) {
          if (run.ok) {
            w.Number(run.predicted[c][k]);
          } else {
            w.Field("nan");
          }
        }
      }
    }
    w.EndRow();
  }
  out = w.Take();
  return out;
}

}  // namespace hsd
