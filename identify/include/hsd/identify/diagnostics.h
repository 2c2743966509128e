// Mismatch diagnostics of a fitted or simulated trajectory against a log
// (docs/model.md section 5): per measured channel the residual
// autocorrelation and its cross-correlation with u with the confidence
// bands of MATLAB's resid, and structured maps of the mean residual binned
// by spool opening, piston velocity, chamber pressure, flow drawn from the
// supply and time. A significant pattern becomes a Finding that names the
// likely cause and the parameter or channel to add (docs/model.md
// section 8). Options in, MismatchDiagnostics out.
#ifndef HSD_IDENTIFY_DIAGNOSTICS_H_
#define HSD_IDENTIFY_DIAGNOSTICS_H_

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hsd/identify/output_channel.h"
#include "hsd/model/parameters.h"
#include "hsd/model/units.h"

namespace hsd {

struct DiagnosticsOptions {
  // Largest lag of the auto- and cross-correlations [samples].
  int max_lag = 25;
  // Confidence of the per-lag bands drawn with the correlations; 0.99 gives
  // MATLAB resid's 2.58 / sqrt(N) [-].
  double band_confidence = 0.99;
  // Family-wise level of one diagnosis: the probability that residuals
  // without structure give any finding, Bonferroni over every test of every
  // channel [-].
  double family_level = 0.01;
  // Whether a Ljung-Box rejection is a finding. Off for segments started
  // from the measured state (hsd compare): the start's noise runs through
  // each segment, so a right model's residual is coloured there.
  bool whiteness_finding = true;
  // Smallest lag of u tested for a finding [samples]: in closed loop u reacts
  // to the noise of its own and earlier samples, so lags below 1 correlate
  // with the residual even when the model is right.
  int min_cross_lag = 1;
  // Quantile bins on each side of zero of the signed maps (spool opening,
  // piston velocity) [-].
  int bins_per_side = 5;
  // Quantile bins of the chamber-pressure and supply-draw maps [-].
  int bins = 10;
  // Consecutive windows of the time map [-].
  int time_windows = 10;
  // Fewest effective samples (samples / integrated autocorrelation time)
  // of a bin that is tested [-].
  double min_effective_samples = 20;
  // Smallest bin mean, as a fraction of the channel's residual standard
  // deviation, that counts as structure however many samples there are [-].
  double min_effect = 0.05;
  // Share of the best map's explained variance that the pressure,
  // velocity, supply-draw and time rules need to name their cause [-].
  double attribution_fraction = 0.5;
  // Smallest |correlation| of a lag that counts for the whiteness and the
  // cross-correlation findings, however many samples there are [-].
  double min_correlation = 0.05;

  // Returns false and names the first bad field in *error.
  bool IsValid(std::string* error) const;
};

// What a diagnosis is computed from: the residuals model - data of each
// channel at every sample (NaN where there is none) and the model
// trajectory that the maps bin by.
struct ResidualTrace {
  struct Channel {
    std::string name;                                  // OutputChannel::name
    QuantityKind kind = QuantityKind::kDimensionless;  // unit: SiUnit(kind)
    int state = -1;  // OutputChannel::state (kP1, kP2 pick the map pressure)
    std::vector<double> residual;  // model - data per sample [SI]
  };
  std::vector<double> t;           // sample times [s]
  std::vector<double> u;           // coil voltage [V]
  std::vector<ModelOutput> model;  // x_p, v_p, p1, p2, x_s [m, m/s, Pa, m]
  std::vector<Channel> channels;
  // First sample of each piece the model was restarted at (the shooting
  // segments); empty: one run from the first sample.
  std::vector<std::size_t> segment_starts;
};

// Flow drawn from the supply port P at every model sample [m^3/s]: Q1 into
// chamber 1 for x_s >= 0 and -Q2 into chamber 2 for x_s < 0 (DriveModel
// terms, docs/model.md section 2), at least 0; NaN where the model is.
std::vector<double> SupplyDraw(const Parameters& params,
                               const std::vector<ModelOutput>& model);

// One bin of a residual map.
struct ResidualBin {
  double lower = 0, upper = 0;   // bin edges [SI unit of the variable]
  double center = 0;             // mean of the variable in the bin [SI]
  long samples = 0;              // finite residuals in the bin
  double effective_samples = 0;  // samples / the map's autocorrelation time
  double mean = 0;               // mean residual (channel mean removed) [SI]
  double standard_error = 0;     // of the mean, from effective_samples [SI]
  bool tested = false;           // enough effective samples to be tested
  bool significant = false;      // |mean| > threshold * standard_error
};

// The mean residual binned by one variable.
struct ResidualMap {
  std::string variable;  // "x_s", "v_p", "pressure", "supply_draw", "t"
  std::string unit;      // SI unit of the variable
  std::vector<ResidualBin> bins;
  // Integrated autocorrelation time of the residual with the bin means
  // removed [samples].
  double autocorrelation_time = 1;
  // Weighted least-squares slope of the bin means over the bin centres and
  // its z value (slope / standard error) [SI per SI unit, -].
  double slope = 0, slope_z = 0;
  // Fraction of the residual variance the bin means explain [-]: the rules
  // of the pressure, velocity, supply-draw and time maps fire only for maps
  // explaining at least attribution_fraction of the channel's best map, so
  // one pattern seen through correlated variables is named once.
  double explained = 0;
};

struct ChannelDiagnostics {
  std::string name;
  QuantityKind kind = QuantityKind::kDimensionless;
  long samples = 0;  // finite residuals N
  double mean = 0;   // mean residual [SI]
  double std = 0;    // residual standard deviation [SI]
  // Integrated autocorrelation time of the residual [samples] and the
  // effective sample size N / tau the mean's standard error uses.
  double autocorrelation_time = 1;
  double mean_standard_error = 0;  // [SI]
  // Normalised autocorrelation at lags 0..max_lag (1 at lag 0) and its
  // per-lag band: +-band_z / sqrt(N).
  std::vector<double> autocorrelation;
  double autocorrelation_band = 0;
  // Normalised cross-correlation of the residual at t + lag with u at t,
  // lags -max_lag..max_lag; its band +-band_z sqrt(P / N) with P the sum
  // over lags of the product of the residual's and u's autocorrelations
  // (Ljung, System Identification, 2nd ed., section 16.6).
  std::vector<double> cross_correlation;
  double cross_correlation_band = 0;
  // Ljung-Box statistic over lags 1..max_lag and its p-value (chi-square
  // with max_lag degrees of freedom), and the fraction of those lags
  // outside the band.
  double ljung_box = 0, ljung_box_p = 1;
  double fraction_outside_band = 0;
  std::vector<ResidualMap> maps;  // x_s, v_p, pressure, supply_draw, t
  // Chamber pressures only: the residual regressed on the within-segment
  // integrals of the rate errors of air and of a supply sag the model
  // lacks (docs/model.md section 5.9), with the pressure change and a
  // constant. air: about air_fraction E / (n p_atm) [-]; sag: about the
  // missing supply.sag_resistance [Pa s/m^3]; their z values, and the RMS
  // residual each term explains [Pa]. rates_ok false: not computed.
  bool rates_ok = false;
  double air_coefficient = 0, air_z = 0, air_amplitude = 0;
  double sag_coefficient = 0, sag_z = 0, sag_amplitude = 0;
};

enum class FindingSeverity { kWarning };

std::string ToString(FindingSeverity severity);

// One significant pattern and what it suggests. The same cause on several
// channels is one finding naming them all.
struct Finding {
  FindingSeverity severity = FindingSeverity::kWarning;
  std::string id;       // "valve_overlap", "sensor_offset", ...
  std::string channel;  // "p1", "p1, p2"
  std::string pattern;  // "residuals jump at x_s = 0 in both directions"
  // What was measured ("|z| = 7.3 > 4.1"): value exceeds threshold, in the
  // units the statistic names.
  std::string statistic;
  double value = 0, threshold = 0;
  std::string cause;   // "valve overlap"
  std::string action;  // "free `valve.overlap`"; "" when there is none
  std::vector<std::string> advice;  // the parameter keys or channels to add

  // "p1: residuals jump at x_s = 0 in both directions (|z| = 7.3 > 4.1):
  // valve overlap, free `valve.overlap`".
  std::string Message() const;
};

struct MismatchDiagnostics {
  bool ok = false;
  std::string message;     // why there is no diagnosis when !ok
  int max_lag = 0;         // [samples]
  double sample_time = 0;  // median sample spacing [s]
  double band_z = 0;       // per-lag band in standard deviations
  int num_tests = 0;       // tests the family-wise level is split over
  double threshold = 0;    // |z| a test must exceed (Bonferroni)
  double family_level = 0;
  std::vector<ChannelDiagnostics> channels;
  std::vector<Finding> findings;  // strongest first

  // One line per channel and one per finding.
  std::string BriefReport() const;
};

// The diagnosis of trace. Throws std::invalid_argument for invalid options
// or a trace whose vectors differ in length; a trace too short to
// diagnose gives ok = false with the reason.
MismatchDiagnostics DiagnoseResiduals(const ResidualTrace& trace,
                                      const Parameters& params,
                                      const DiagnosticsOptions& options);

// The diagnosis for report.json and tools/plot.py: findings with their
// messages, and per channel the correlations, bands and maps.
nlohmann::json DiagnosticsJson(const MismatchDiagnostics& diagnostics);

// Upper tail of the chi-square distribution with dof degrees of freedom at
// x, and the standard normal quantile at probability p in (0, 1).
double ChiSquareSurvival(double x, double dof);
double NormalQuantile(double p);

}  // namespace hsd

#endif  // HSD_IDENTIFY_DIAGNOSTICS_H_
