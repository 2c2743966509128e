// Validation of parameter sets on a log: each set is simulated on the log's
// u and compared with the measured channels, with the fit of MATLAB's
// compare, 100 (1 - ||y - y_hat|| / ||y - mean(y)||), and the RMS error.
// Two modes: a free run over the whole log from its first sample, and the
// shooting segments, each started from the data. Rig logs are taken in
// closed loop, and the cylinder integrates flow, so a free run on the
// logged u drifts in position whatever the parameters; the segment fit is
// the meaningful one for x_p, the free run shows the long-term behaviour.
#ifndef HSD_IDENTIFY_COMPARE_H_
#define HSD_IDENTIFY_COMPARE_H_

#include <array>
#include <string>
#include <vector>

#include "hsd/identify/diagnostics.h"
#include "hsd/identify/output_channel.h"
#include "hsd/model/log.h"
#include "hsd/model/parameters.h"

namespace hsd {

struct CompareOptions {
  // Length of a segment of the segment mode [s].
  double segment_length = 0.1;
  // Samples of the local quadratic fit to x_p that gives v_p at a start
  // when the log has no v_p [-].
  int velocity_window = 11;
  // CVODES relative tolerance [-].
  double rtol = 1e-8;
  // CVODES absolute tolerance per state as a fraction of the channel's
  // noise level estimated from the data [-].
  double atol_fraction = 1e-3;
  // Most CVODES steps between two samples [-].
  long max_steps = 20000;
  // The segment mode leaves out the samples in end-stop contact, as the
  // fit does (IdentifyOptions::fit_end_stops); true keeps them.
  bool fit_end_stops = false;
  // The channels compared (those the log has), as IdentifyOptions::channels.
  std::vector<OutputChannel> channels = DefaultOutputChannels();
  // The mismatch diagnostics of each set's segment run; no whiteness
  // finding, since a segment started from the measured state carries its
  // noise (see DiagnosticsOptions::whiteness_finding).
  DiagnosticsOptions diagnostics = [] {
    DiagnosticsOptions o;
    o.whiteness_finding = false;
    return o;
  }();

  bool IsValid(std::string* error) const;
};

enum class CompareMode {
  kFreeRun,   // one run from the log's first sample to its end
  kSegments,  // segment_length pieces, each started from the data
};

std::string ToString(CompareMode mode);

struct ChannelFit {
  std::string name;                                  // OutputChannel::name
  QuantityKind kind = QuantityKind::kDimensionless;  // unit: SiUnit(kind)
  double fit_percent = 0;  // [%]; 100 is a perfect fit
  double rms = 0;          // RMS of model - data [SI unit of the channel]
};

struct CompareRun {
  CompareMode mode = CompareMode::kFreeRun;
  bool ok = false;
  std::string message;               // what failed when !ok
  std::vector<ChannelFit> channels;  // in the order of CompareResult
  // Model x_p, v_p, p1, p2, x_s at every sample [m, m/s, Pa, Pa, m].
  std::vector<ModelOutput> trace;
  // The model's prediction of each channel of CompareResult at every
  // sample [SI].
  std::vector<std::vector<double>> predicted;
  // Residual correlations, maps and findings; of the segment run only (the
  // free run drifts whatever the parameters).
  MismatchDiagnostics diagnostics;
};

struct CompareResult {
  std::vector<OutputChannel> channels;  // measured channels compared
  std::vector<double> t;                // sample times [s]
  int num_segments = 0;                 // of the segment mode
  // runs[i] = {free run, segments} of parameter set i.
  std::vector<std::array<CompareRun, 2>> runs;

  bool ok() const;
};

// 100 (1 - ||y - y_hat|| / ||y - mean(y)||) over the samples where both are
// finite; -inf when y is constant and y_hat differs from it.
double FitPercent(const std::vector<double>& y,
                  const std::vector<double>& y_hat);

// Simulates every set on the log in both modes. The free run starts from
// the first sample: x_p, p1, p2 as measured, v_p as logged or from the
// local fit, the spool from the parameter set's initial.spool_* keys (x_s
// from the log when it has one). Throws std::invalid_argument for invalid
// options, a log without t, u, x_p, p1, p2 or shorter than one segment;
// a failed simulation is a run with ok = false.
CompareResult Compare(const Log& log, const std::vector<Parameters>& sets,
                      const CompareOptions& options);

// The table for humans: one row per set, mode and channel with fit % and
// RMS (with the channel's unit), labels naming the sets.
std::string FormatCompareTable(const CompareResult& result,
                               const std::vector<std::string>& labels);

// The traces for plotting: t, the measured channels, then per set i
// (1-based) and mode the model channels, named like "x_p_free_1" and
// "x_p_segments_1". SI units.
std::string FormatCompareCsv(const Log& log, const CompareResult& result);

}  // namespace hsd

#endif  // HSD_IDENTIFY_COMPARE_H_
