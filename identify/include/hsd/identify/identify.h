// Identification of the drive parameters from a rig log: output error on
// the measured channels, multiple shooting over segments of the log, Ceres
// Levenberg-Marquardt with a Jacobian from CVODES forward sensitivities, and
// a covariance that says what the data determines. Options in, Summary out;
// user-input errors throw std::invalid_argument, solver failures are
// statuses.
#ifndef HSD_IDENTIFY_IDENTIFY_H_
#define HSD_IDENTIFY_IDENTIFY_H_

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hsd/identify/diagnostics.h"
#include "hsd/identify/output_channel.h"
#include "hsd/identify/parameter_space.h"
#include "hsd/model/log.h"
#include "hsd/model/parameters.h"

namespace hsd {

// Where the Jacobian comes from.
enum class JacobianMode {
  kSensitivity,  // CVODES forward sensitivities (the default)
  kNumeric,      // Ceres' central differences of the segment residuals
};

// Ceres' numeric differentiation scheme of JacobianMode::kNumeric.
enum class NumericMethod {
  kCentral,  // central differences: 2 evaluations per unknown
  kRidders,  // Ridders' extrapolation: several steps per unknown, accurate
};

// Robust loss applied to each measurement residual (in units of its sigma).
enum class RobustLoss { kNone, kHuber, kCauchy };

// Linear solver of the Levenberg-Marquardt step.
enum class StepSolver {
  kDenseSchur,            // Schur complement on the segment states
  kSparseNormalCholesky,  // sparse Cholesky of J^T J
  kDenseQr,               // dense QR of J (small problems)
};

std::string ToString(JacobianMode mode);
std::string ToString(RobustLoss loss);
std::string ToString(StepSolver solver);

struct IdentifyOptions {
  // Parameters to fit; empty: DefaultFreeParameters().
  std::vector<Param> free;
  // Of a fit over several logs: the free parameters fitted once per log
  // (load.mass, the sensor offsets) instead of once for all; each must be
  // free. The one-log Identify ignores it.
  std::vector<Param> per_log;
  // Bound overrides [unit of each parameter]; the rest: DefaultBounds().
  std::vector<ParameterBound> bounds;
  // Length of a shooting segment [s]. Shorter segments keep the problem
  // closer to linear (measured on rig_a: 0.2 s segments ran into local
  // minima from the nominal start, 0.1 s did not).
  double segment_length = 0.1;
  // Weight of the continuity residuals, which are the state defects at the
  // segment joints divided by the state scales [-]. 1 lets a joint open by
  // about one noise level, which measured as the most robust from a far
  // start; the noise-free optimum is continuous whatever the weight.
  double continuity_weight = 1.0;
  // The measured channels of the output error, in residual order, each with
  // its noise level (OutputChannel::noise_sigma, 0: estimated). They must
  // include x_p, p1 and p2 as measured states: their noise levels scale the
  // segment states.
  std::vector<OutputChannel> channels = DefaultOutputChannels();
  // Samples of the local quadratic fit to x_p that gives v_p at a segment
  // start when the log has no v_p [-].
  int velocity_window = 11;
  // Samples with x_p within end_stop_distance of 0 or cylinder.stroke touch
  // an end stop (EndStopContact, hsd/identify/log_check.h) [m]. A real
  // stop is not the model's contact law (docs/model.md section 2.7), and
  // the fit would put the difference into friction, so the segments are
  // cut around them and they are not fitted, unless fit_end_stops.
  double end_stop_distance = 5e-4;
  bool fit_end_stops = false;
  // Jacobian of the residuals.
  JacobianMode jacobian = JacobianMode::kSensitivity;
  // Scheme and relative step of the numeric Jacobian (the initial step for
  // Ridders) [-]. The step is relative to |unknown|; the segment
  // integrations are accurate to about rtol, so steps far below
  // rtol^(1/3) measure integration noise.
  NumericMethod numeric_method = NumericMethod::kCentral;
  double numeric_relative_step = 1e-4;
  // Robust loss on the measurement residuals, and its scale [sigma].
  RobustLoss loss = RobustLoss::kNone;
  double loss_scale = 3.0;
  // Number of starts: the start parameter file, then Latin hypercube points
  // in the (scaled) bounds [-].
  int starts = 1;
  // Seed of the Latin hypercube [-].
  std::uint64_t seed = 1;
  // Threads: parallel starts, or Ceres' parallel segment evaluation when
  // there is one start [-].
  int num_threads = 1;
  // Levenberg-Marquardt iteration limit [-].
  int max_iterations = 100;
  // Ceres' convergence tolerances [-].
  double function_tolerance = 1e-6;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  // The statistical stopping rule: a start ends only when the free
  // parameters' share of the cost decrease a full Gauss-Newton step from
  // its point predicts is below this [-] (the segment states' own share
  // moves no estimate). One standard deviation of the estimate is a cost
  // change of 0.5, so 0.05 leaves the estimate within about a third of its
  // uncertainty of the optimum. Ceres' tolerances, which are relative to the
  // size of all unknowns (dominated by the segment states), stop a run far
  // earlier on a long log. 0: Ceres' tolerances alone.
  double decrease_tolerance = 0.05;
  // Restarts (a fresh trust region from the point reached) of a start that
  // Ceres stopped while the predicted decrease is above decrease_tolerance
  // [-]. The iteration limit covers all of them.
  int max_restarts = 8;
  // Fit first with friction.stiction and friction.stribeck_velocity held
  // at their start values (when they are free with others), then all.
  bool staged_start = true;
  // Iteration limit of that first stage [-]. It is a warm-up: a few
  // iterations bring the other parameters near enough that the second
  // stage does not throw the held ones onto a bound; further ones, which
  // cannot fit what the held parameters explain, cost passes the second
  // stage repeats with every parameter free.
  int staged_iterations = 5;
  // On a long log that first stage fits only every k-th segment, each on
  // its own (no continuity rows), with k the largest of 1 ..
  // staged_segment_stride [-] that keeps at least staged_min_segments [-]
  // of them: a warm-up needs the parameters' effects, not every sample,
  // and costs a k-th of its passes. k = 1 (a short log, or a stride of 1)
  // fits every segment with the continuity rows, as the second stage.
  int staged_segment_stride = 4;
  int staged_min_segments = 50;
  // Initial trust region radius of Levenberg-Marquardt (in Ceres' Jacobi-
  // scaled unknowns) [-]. Ceres' default 1e4 let the first steps throw the
  // weakly determined friction parameters onto their bounds.
  double initial_trust_region_radius = 1.0;
  // Linear solver of each step.
  StepSolver step_solver = StepSolver::kSparseNormalCholesky;
  // Ceres sees each segment's measurement rows reduced to their
  // Gauss-Newton content (a QR of the segment's Jacobian: the same cost,
  // gradient and normal equations, hence the same steps, in 1 + the
  // segment's unknowns rows instead of one per sample and channel).
  bool compress_segments = true;
  // Error control on the sensitivities as well as the states (their rows
  // take the states' tolerances): more steps, a more accurate Jacobian.
  bool sensitivity_error_control = true;
  // CVODES relative tolerance of the segment integrations [-].
  double rtol = 1e-7;
  // CVODES absolute tolerance per state as a fraction of the state's
  // residual scale (sigma of x_p, p1, p2; sigma_x / segment_length for v_p)
  // [-].
  double atol_fraction = 1e-3;
  // Most CVODES steps between two samples [-].
  long max_steps = 20000;
  // Identifiability thresholds: relative standard deviation [-] and
  // |correlation| [-] above which a parameter is reported as not determined.
  double max_relative_std = 0.5;
  double max_correlation = 0.95;
  // The covariance takes each log's and channel's noise level re-estimated
  // from the residuals at the estimate (ChannelResidualStats::
  // sigma_optimum; a robust scale with a loss) as the sandwich of the fit
  // weighted by the levels it was given. false: the information is divided
  // by max(1, reduced chi-square) alike for every channel.
  bool reestimate_noise = false;
  // The mismatch diagnostics of the fitted trajectory.
  DiagnosticsOptions diagnostics;
  // Memory the fit may take [bytes], checked against
  // EstimateIdentifyMemory before any work; 0: no limit.
  double max_memory = 0;
  // Called with one line per Ceres iteration (iteration, cost, gradient
  // norm, step norm, elapsed time); nullptr: silent. Calls are serialised.
  std::function<void(std::string_view)> progress;

  // Returns false and names the first bad field in *error.
  bool IsValid(std::string* error) const;
};

// How the run ended.
enum class IdentifyTermination {
  kConverged,      // a Ceres convergence tolerance was met
  kMaxIterations,  // max_iterations reached: the result is the last point
  kFailure,        // no start produced a usable fit (see message)
};

std::string ToString(IdentifyTermination termination);

// How a parameter's 95 % interval was made.
enum class IntervalKind {
  kNone,         // not determined: (-inf, +inf)
  kLogWald,      // log-scale entry: exp(ln(estimate) +- z std / estimate)
  kWald,         // estimate +- z std, inside the physical range
  kClippedWald,  // estimate +- z std cut to the table's physical range
};

// "none", "log-wald", "wald", "clipped-wald".
std::string ToString(IntervalKind kind);

struct ParameterEstimate {
  Param param;
  double start = 0;     // start value of the best start [unit]
  double estimate = 0;  // [unit]
  double lower_bound = 0, upper_bound = 0;  // fit bounds [unit]
  bool at_bound = false;                    // the estimate sits on a bound
  // Standard deviation [unit] (delta method for log-scale entries) and the
  // 95 % interval [unit] (exp of the theta interval for log-scale entries,
  // never outside the table's physical range); +inf / (-inf, +inf) when
  // the data does not determine the parameter.
  double std = 0;
  double lower95 = 0, upper95 = 0;
  IntervalKind interval_kind = IntervalKind::kNone;
  // The likelihood-ratio 95 % interval of a profile (hsd/identify/
  // profile.h) [unit], NaN when not profiled; open: a side reached the
  // profile's range.
  double profile_lower95 = std::numeric_limits<double>::quiet_NaN();
  double profile_upper95 = std::numeric_limits<double>::quiet_NaN();
  bool profile_open = false;
  bool identifiable = true;  // false: named in a warning
  // An extension of docs/model.md section 8 (IsExtension) whose 95 %
  // interval contains its off value: this log shows no such effect (a note
  // names it).
  bool negligible = false;
};

// Residual statistics of one measured channel at the estimate.
struct ChannelResidualStats {
  std::string name;                                  // OutputChannel::name
  QuantityKind kind = QuantityKind::kDimensionless;  // unit: SiUnit(kind)
  double sigma = 0;              // noise std used [SI unit of the channel]
  bool sigma_estimated = false;  // estimated from the data, not given
  // The noise std the residuals at the estimate give: their RMS, or with
  // a robust loss its scale E[psi^2] / E[psi']^2, the degrees of freedom
  // shared by the samples (with IdentifyOptions::reestimate_noise the
  // sigma the covariance uses when estimated; a given one is kept unless
  // this is larger) [SI unit of the channel]; 0: not computed.
  double sigma_optimum = 0;
  long samples = 0;    // finite samples used
  double mean = 0;     // mean residual model - data [SI]
  double std = 0;      // residual standard deviation [SI]
  double rms = 0;      // RMS residual [SI]
  double max_abs = 0;  // largest |residual| [SI]
  // 100 (1 - ||y - y_hat|| / ||y - mean(y)||) over the shooting segments.
  double fit_percent = 0;
};

// One start of a multistart run.
struct StartResult {
  int index = 0;  // 0: the start file, 1...: Latin hypercube points
  IdentifyTermination termination = IdentifyTermination::kFailure;
  std::string message;
  double initial_cost = 0, final_cost = 0;
  int iterations = 0;
  std::vector<double> start;      // per free parameter [unit]
  std::vector<double> estimates;  // per free parameter [unit]
  // The free parameters' share of the cost decrease a full Gauss-Newton
  // step predicts at the end [-] (NaN: not computed), and the restarts it
  // took to bring it below
  // IdentifyOptions::decrease_tolerance.
  double predicted_decrease = 0;
  int restarts = 0;
};

// One log of a fit over several logs: what it measured and what is
// known about it.
struct Experiment {
  std::string name;  // how the summary names it (the data file)
  Log log;
  // Parameter values known for this log only [SI unit of each parameter]
  // (load.mass, supply.pressure), replacing the start set's. A value of a
  // per_log parameter is its start value for this log; a shared free
  // parameter cannot be set per log.
  std::vector<std::pair<Param, double>> set;
};

// What a fit over several logs says about one of them.
struct LogFitSummary {
  std::string name;  // Experiment::name
  int num_samples = 0, num_segments = 0;
  // This log's channels at the estimate, each with the noise sigma
  // estimated from (or given for) this log.
  std::vector<ChannelResidualStats> channels;
  // This log's estimates of IdentifyOptions::per_log, in that order.
  std::vector<ParameterEstimate> estimates;
  // This log's parameter set: the start set, its Experiment::set, the
  // shared and its own estimates.
  Parameters calibrated;
  // The mismatch diagnostics of its fitted trajectory.
  MismatchDiagnostics diagnostics;
};

struct IdentifySummary {
  IdentifyTermination termination = IdentifyTermination::kFailure;
  std::string message;                       // Ceres' message, or what failed
  std::string ceres_termination;             // Ceres' TerminationType name
  Parameters calibrated;                     // start set with the estimates
  std::vector<ParameterEstimate> estimates;  // in free-set order
  // Correlation of the estimates (free-set order); NaN where not determined.
  std::vector<std::vector<double>> correlation;
  std::vector<ChannelResidualStats> channels;  // channels used, in order
  std::vector<std::string> warnings;  // identifiability, bounds, spread
  std::vector<std::string> notes;     // start values moved into bounds etc.
  // Segments whose integration at the estimate reaches a physically
  // impossible state (hsd/model/state_checks.h), and the first finding.
  // Segment joints whose state defect is far above its expected size (a
  // warning names them).
  int open_joints = 0;
  int impossible_segments = 0;
  std::string impossible_state;
  bool covariance_ok = false;  // ceres::Covariance succeeded
  // The estimate and covariance are those of exact continuity (the fit
  // refined to the constrained optimum, docs/model.md section 5.6), which
  // do not depend on IdentifyOptions::continuity_weight; false: those of
  // the weighted fit (open joints, or the refinement did not converge),
  // and constrained_steps the Gauss-Newton steps it took.
  bool constrained = false;
  int constrained_steps = 0;
  // 0.5 sum r^2 at the reported estimate: final_cost, or with constrained
  // the measurements' cost at exact continuity (what a profile compares):
  // that at the estimate plus what closing the joints left adds, as the
  // refinement's last Gauss-Newton step predicts.
  double estimate_cost = 0;
  int jacobian_rank = 0;    // numerical rank of the theta information
  double reduced_chi2 = 0;  // 2 cost / (residuals - unknowns)
  // (reduced_chi2 - 1) over its sampling spread (ReducedChi2Spread,
  // hsd/identify/verdict.h); a warning above VerdictOptions::chi2_sigmas.
  double chi2_spreads = 0;
  double initial_cost = 0, final_cost = 0;  // 0.5 sum r^2 [-]
  int iterations = 0;                       // of the best start
  // Of the best start: the free parameters' share of the cost decrease a
  // further Gauss-Newton step predicts [-] (below decrease_tolerance at the
  // optimum) and its restarts.
  double predicted_decrease = 0;
  int restarts = 0;
  int num_samples = 0, num_segments = 0, num_residuals = 0;
  // Samples in end-stop contact (IdentifyOptions::end_stop_distance): left
  // out of the fit, or fitted with fit_end_stops; a note names them.
  int end_stop_samples = 0;
  int num_unknowns = 0;           // free parameters + 4 per segment
  long jacobian_evaluations = 0;  // of the whole problem, all starts
  long residual_evaluations = 0;  // of the whole problem, all starts
  long segment_integrations = 0;  // CVODES segment solves, all starts
  int best_start = 0;
  std::vector<StartResult> starts;
  // Per free parameter: min and max estimate over the starts that reached
  // a cost within 1 % of the best [unit].
  std::vector<double> spread_min, spread_max;
  int starts_near_best = 0;
  double wall_time = 0;  // [s]
  // Residual correlations and maps of the fitted shooting trajectory, and
  // the findings (diagnostics.findings) that name what the model lacks.
  MismatchDiagnostics diagnostics;
  // A fit over several logs: one entry per log in order (empty for the
  // one-log Identify). estimates, correlation, spread_min/max and the
  // starts' values are then the shared parameters' only, calibrated is
  // the start set with the shared estimates, channels pool the logs'
  // residuals, and diagnostics is the first log's.
  std::vector<LogFitSummary> logs;

  bool ok() const { return termination != IdentifyTermination::kFailure; }
  // A few lines for humans: termination, cost, iterations, estimates.
  std::string BriefReport() const;
};

// What a fit of `samples` samples in `segments` shooting segments with
// `channels` measured channels and `free` free parameters takes at most
// [bytes], with `parallel_starts` starts solved at once. Per sample and
// start: Ceres' Jacobian, channels x (free + 8) doubles, twice (its sparse
// normal-equations solver copies it to append the Levenberg-Marquardt
// diagonal), and 4 residual vectors; per sample once: the log and the
// problem's copies (200 bytes); per segment the unknowns, the analysis'
// J^T J and the integrator pool (4 KB); 16 MB of code and fixed buffers.
// Measured: 940 bytes per sample for 3 channels and 8 free parameters,
// where this says 1064.
double EstimateIdentifyMemory(long samples, long segments, int channels,
                              int free, int parallel_starts);

// Fits options.free (default set) to the log, from start. The log needs
// t, u, x_p, p1, p2 and what the channels that are not optional read (v_p
// and force are used when present). Throws std::invalid_argument for
// invalid options, a parameter list or bounds MakeFreeParameters rejects, a
// log without a needed channel, a channel that depends on a free parameter
// and a log shorter than one segment. Solver failures are in the summary.
IdentifySummary Identify(const Parameters& start, const Log& log,
                         const IdentifyOptions& options);

// Fits options.free to several logs at once: every free parameter is
// shared by all logs except options.per_log, which are fitted once per
// log. Each log has its own shooting segments, noise levels (per channel)
// and start set (start with its Experiment::set). One experiment is the
// one-log Identify on its log and set (per_log has no meaning then) with
// summary.logs filled. Throws as the one-log Identify does (a log's
// problem named by its Experiment::name), and for no experiments, a
// per_log parameter that is not free and a set key that is a shared free
// parameter.
IdentifySummary Identify(const Parameters& start,
                         const std::vector<Experiment>& experiments,
                         const IdentifyOptions& options);

// Noise standard deviation of a sampled channel from its high-frequency
// content, assuming white noise on a smooth signal: 1.4826 * MAD of the
// third difference / sqrt(20) (the third difference of white noise has
// variance 20 sigma^2, and that of a smooth signal is tiny at rig sample
// rates). Falls back to the RMS of the third difference when the MAD is 0
// (quantised, still data); NaN samples are skipped. 0 when there is nothing
// to estimate from.
double EstimateNoiseSigma(const std::vector<double>& y);

}  // namespace hsd

#endif  // HSD_IDENTIFY_IDENTIFY_H_
