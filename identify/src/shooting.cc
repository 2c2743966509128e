// The multiple-shooting problem: segment layout, residual scales, data-based
// segment states and the Ceres residual blocks.
#include <ceres/dynamic_numeric_diff_cost_function.h>
#include <ceres/problem.h>

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <mutex>
#include <stdexcept>

#include "channel_eval.h"
#include "compressed_cost.h"
#include "hsd/identify/identify.h"
#include "hsd/model/drive_model.h"
#include "hsd/model/internal/text.h"
#include "segment_cost.h"
#include "segment_integrator.h"
#include "shooting_layout.h"
#include "shooting_problem.h"
#include "workers.h"

namespace hsd {
namespace {

constexpr auto Num = internal::Sig6;  // hsd/model/internal/text.h

}  // namespace

namespace internal {

struct ShootingProblem::Impl {
  Parameters start;
  std::vector<FreeParameter> free;
  HydraulicLog hlog;
  ResidualLayout layout;
  std::vector<OutputChannel> channels;  // used, noise_sigma as used
  std::vector<bool> estimated;
  std::vector<std::vector<double>> y;  // per channel of `channels`
  // The measured states, for start_states only (then released).
  std::vector<double> x_p, p1, p2, v_p;  // v_p empty when not logged
  std::vector<double> start_states;      // see StartStates
  std::vector<std::pair<int, int>> segments;
  // Per segment: does it end where the next one starts (a continuity
  // residual joins them)? Not at a gap in the log, nor for the last one.
  std::vector<bool> joined;
  // Per sample: does a segment cover it? Samples of runs too short for a
  // segment (between two gaps) are not fitted.
  std::vector<bool> covered;
  EndStopSamples end_stops;
  int num_residuals = 0;
  int num_finite_residuals = 0;
  int velocity_window = 11;
  double numeric_step = 1e-6;
  bool numeric_ridders = false;
  int num_threads = 1;  // of Simulate

  // x_p, p1, p2 measured, v_p logged or from the local fit, scaled.
  std::vector<double> StartStates() const {
    // The logged pressures carry the start's sensor offsets; the states do
    // not (docs/model.md section 8).
    double offset[kNumHydraulic] = {0, 0, 0, 0};
    for (const OutputChannel& ch : channels) {
      if (ch.offset && (ch.state == kP1 || ch.state == kP2)) {
        offset[ch.state] = start[*ch.offset];
      }
    }
    std::vector<double> z;
    for (const auto& [k0, k1] : segments) {
      const auto k = static_cast<std::size_t>(k0);
      const double x[kNumHydraulic] = {x_p[k], EstimateVelocity(k0),
                                       p1[k] - offset[kP1],
                                       p2[k] - offset[kP2]};
      for (int i = 0; i < kNumHydraulic; ++i) {
        z.push_back(x[i] / layout.state_scale[i]);
      }
    }
    return z;
  }

  double EstimateVelocity(int k0) const {
    return internal::EstimateVelocity(hlog.t, x_p, v_p, k0, velocity_window);
  }
};

ShootingProblem::ShootingProblem(const Parameters& start, const Log& log,
                                 std::vector<FreeParameter> free,
                                 const IdentifyOptions& options,
                                 bool single_segment)
    : impl_(std::make_unique<Impl>()) {
  Impl& im = *impl_;
  im.start = start;
  im.free = std::move(free);
  im.velocity_window = options.velocity_window;
  im.num_threads = options.num_threads;
  im.numeric_step = options.numeric_relative_step;
  im.numeric_ridders = options.numeric_method == NumericMethod::kRidders;

  for (const Channel c :
       {Channel::kT, Channel::kU, Channel::kXp, Channel::kP1, Channel::kP2}) {
    if (!log.has(c)) {
      throw std::invalid_argument(
          "the log has no channel '" + std::string(Spec(c).name) +
          "'; identification needs t, u, x_p, p1 and p2");
    }
  }
  const std::vector<double>& t = log.get(Channel::kT);
  const int n = static_cast<int>(t.size());
  for (const Channel c : {Channel::kT, Channel::kU}) {
    for (const double v : log.get(c)) {
      if (!std::isfinite(v)) {
        throw std::invalid_argument("the log's channel '" +
                                    std::string(Spec(c).name) +
                                    "' has a missing or non-finite value");
      }
    }
  }
  if (n < 2) {
    throw std::invalid_argument("the log has " + std::to_string(n) +
                                " sample(s); identification needs a time "
                                "series");
  }
  std::vector<double> dts(static_cast<std::size_t>(n - 1));
  for (int k = 1; k < n; ++k)
    dts[static_cast<std::size_t>(k - 1)] = t[k] - t[k - 1];
  const double dt = Median(dts);
  const int per_segment =
      single_segment
          ? n - 1
          : static_cast<int>(std::lround(options.segment_length / dt));
  if (per_segment < 2) {
    throw std::invalid_argument(
        "the segment length " + Num(options.segment_length) +
        " s spans fewer than 2 sample intervals of " + Num(dt) + " s");
  }
  if (n - 1 < per_segment) {
    throw std::invalid_argument(
        "the log spans " + Num(t.back() - t.front()) + " s (" +
        std::to_string(n) + " samples), shorter than one shooting segment of " +
        Num(options.segment_length) +
        " s; give a longer log or a shorter segment length");
  }
  // Rig logs lose rows. The input over a gap is unknown, so no segment
  // spans one: each run of regular samples is cut into its own segments,
  // and the two segments beside a gap are not joined by a continuity
  // residual (measured: 0.5 % of rows dropped at random from a 26 s log put
  // five parameters 4 to 17 std off the truth when segments spanned the
  // gaps). The free run of Compare (single_segment) must cross them.
  const double gap = kGapFactor * dt;
  if (!single_segment) {
    im.end_stops =
        FindEndStopSamples(log, start[Param::kStroke],
                           options.end_stop_distance, options.fit_end_stops);
  }
  const bool cut_contact = !options.fit_end_stops && im.end_stops.count > 0;
  SegmentLayout layout =
      CutSegments(t, dt, per_segment, single_segment, SpoolSettlingTime(start),
                  cut_contact ? &im.end_stops.contact : nullptr);
  im.segments = std::move(layout.segments);
  im.joined = std::move(layout.joined);
  im.covered = std::move(layout.covered);
  if (im.segments.empty() && cut_contact) {
    throw std::invalid_argument(
        "the log has no run of 3 regular samples out of end-stop contact; "
        "fit the contact with --fit-end-stops");
  }
  if (im.segments.empty()) {
    throw std::invalid_argument(
        "the log has no run of 3 regular samples between its gaps; "
        "identification needs stretches without missing rows");
  }
  const int m = static_cast<int>(im.segments.size());
  // The velocity scale of the continuity defects: one noise level of x_p
  // over one segment.
  const double segment_duration =
      std::min(per_segment,
               static_cast<int>(std::lround(options.segment_length / dt))) *
      dt;

  // Channels and their noise.
  for (const OutputChannel& ch : options.channels) {
    if (!LogHas(ch, log)) {
      if (ch.optional) continue;
      for (const Channel c : ch.reads) {
        if (log.has(c)) continue;
        throw std::invalid_argument(
            "the log has no channel '" + std::string(Spec(c).name) +
            "', which the output channel '" + ch.name + "' reads");
      }
    }
    for (const Param p : ch.depends_on) {
      for (const FreeParameter& f : im.free) {
        if (f.param != p) continue;
        throw std::invalid_argument("the output channel '" + ch.name +
                                    "' depends on " + std::string(Spec(p).key) +
                                    ", which must not be fitted");
      }
    }
    std::vector<double> y = Measure(ch, log);
    if (static_cast<int>(y.size()) != n) {
      throw std::invalid_argument("the output channel '" + ch.name +
                                  "' measures " + std::to_string(y.size()) +
                                  " samples of a log of " + std::to_string(n));
    }
    const bool estimate = !(ch.noise_sigma > 0);
    OutputChannel& used = im.channels.emplace_back(ch);
    if (estimate) {
      used.noise_sigma = std::max(EstimateNoiseSigma(y), ch.sigma_floor);
    }
    im.estimated.push_back(estimate);
    im.y.push_back(std::move(y));
    im.layout.sigma.push_back(used.noise_sigma);
    im.layout.state_of_channel.push_back(ch.state);
  }
  for (const auto& yc : im.y) im.layout.y.push_back(&yc);
  for (const OutputChannel& ch : im.channels) {
    im.layout.predicted.push_back(ch.state < 0 ? &ch : nullptr);
    int column = -1;
    for (std::size_t i = 0; i < im.free.size() && ch.offset; ++i) {
      if (im.free[i].param == *ch.offset) column = static_cast<int>(i);
    }
    im.layout.offset_column.push_back(column);
    im.layout.offset_value.push_back(ch.offset ? start[*ch.offset] : 0.0);
  }
  im.layout.parameters = &im.start;
  im.x_p = log.get(Channel::kXp);
  im.p1 = log.get(Channel::kP1);
  im.p2 = log.get(Channel::kP2);
  if (log.has(Channel::kVp)) im.v_p = log.get(Channel::kVp);
  // The noise of the channel that measures a state scales that state; v_p
  // takes one noise level of x_p over one segment.
  auto sigma_of_state = [&](int state) {
    for (const OutputChannel& ch : im.channels) {
      if (ch.state == state) return ch.noise_sigma;
    }
    throw std::invalid_argument(
        "the output channels measure no state " + std::to_string(state) +
        "; x_p, p1 and p2 must be measured: their noise scales the segment "
        "states");
  };
  const double sx = sigma_of_state(kXp);
  im.layout.state_scale = {sx, sx / segment_duration, sigma_of_state(kP1),
                           sigma_of_state(kP2)};
  im.layout.continuity_weight = options.continuity_weight;
  if (options.loss == RobustLoss::kHuber) {
    im.layout.loss_function =
        std::make_unique<ceres::HuberLoss>(options.loss_scale);
  } else if (options.loss == RobustLoss::kCauchy) {
    im.layout.loss_function =
        std::make_unique<ceres::CauchyLoss>(options.loss_scale);
  }
  im.layout.tolerances.rtol = options.rtol;
  for (int i = 0; i < kNumHydraulic; ++i) {
    im.layout.tolerances.atol[i] =
        options.atol_fraction * im.layout.state_scale[i];
  }
  im.layout.tolerances.max_steps = options.max_steps;
  im.layout.tolerances.sensitivity_error_control =
      options.sensitivity_error_control;

  // The spool over the whole log, from the logged x_s at the first sample
  // when there is one, else from the parameter file's initial spool state.
  HydraulicLog& h = im.hlog;
  h.t = t;
  h.u = GapFilledInput(t, log.get(Channel::kU), dt, gap);
  SpoolState s0{start[Param::kInitialSpoolPosition],
                start[Param::kInitialSpoolVelocity]};
  if (log.has(Channel::kXs) && std::isfinite(log.get(Channel::kXs)[0])) {
    s0.x = log.get(Channel::kXs)[0];
  }
  h.spool = std::make_unique<SpoolTrajectory>(start, *h.u, s0);
  if (log.has(Channel::kForce)) {
    h.force = log.get(Channel::kForce);
    for (const double v : h.force) {
      if (!std::isfinite(v)) {
        throw std::invalid_argument(
            "the log's channel 'force' has a missing or non-finite value");
      }
    }
  }
  h.constant_force = start[Param::kLoadForce];
  // The supply port (docs/model.md section 8): a logged p_s replaces the
  // supply model; without one a sagging supply (R_sag > 0, or free) is a
  // fifth state of every segment.
  bool sag_free = false;
  for (const FreeParameter& f : im.free) {
    sag_free = sag_free || f.param == Param::kSagResistance ||
               f.param == Param::kSagTimeConstant;
  }
  if (log.has(Channel::kPs)) {
    if (sag_free) {
      throw std::invalid_argument(
          "supply.sag_resistance and supply.sag_time_constant cannot be "
          "fitted with a logged p_s, which replaces the supply model; "
          "leave them fixed or do not map p_s");
    }
    h.supply = log.get(Channel::kPs);
    for (const double v : h.supply) {
      if (!std::isfinite(v)) {
        throw std::invalid_argument(
            "the log's channel 'p_s' has a missing or non-finite value");
      }
    }
  } else {
    h.sag = sag_free || start[Param::kSagResistance] > 0;
  }
  if (h.sag) {
    h.p1 = im.p1;
    h.p2 = im.p2;
    for (const OutputChannel& ch : im.channels) {
      std::vector<double>* p = ch.state == kP1   ? &h.p1
                               : ch.state == kP2 ? &h.p2
                                                 : nullptr;
      if (p == nullptr || !ch.offset) continue;
      for (double& v : *p) v -= start[*ch.offset];
    }
    h.gap = gap;
  }
  h.base = start.values();
  h.free = im.free;
  im.layout.integrators = std::make_unique<IntegratorPool>(
      im.hlog, im.layout.state_scale, im.layout.tolerances);
  im.layout.spool_x.resize(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    im.layout.spool_x[static_cast<std::size_t>(k)] = h.spool->At(t[k]).x;
  }
  int joints = 0;
  for (int j = 0; j < m; ++j) {
    im.num_residuals += SegmentCost::NumResiduals(
        im.layout, im.segments[j].first, im.segments[j].second,
        !im.joined[static_cast<std::size_t>(j)]);
    joints += im.joined[static_cast<std::size_t>(j)];
  }
  im.num_finite_residuals = kNumHydraulic * joints;
  for (const auto& yc : im.y) {
    for (int k = 0; k < n; ++k) {
      im.num_finite_residuals += im.covered[static_cast<std::size_t>(k)] &&
                                 std::isfinite(yc[static_cast<std::size_t>(k)]);
    }
  }
  im.start_states = im.StartStates();
  for (std::vector<double>* v : {&im.x_p, &im.p1, &im.p2, &im.v_p}) {
    std::vector<double>().swap(*v);
  }
}

ShootingProblem::~ShootingProblem() = default;

int ShootingProblem::num_theta() const {
  return static_cast<int>(impl_->free.size());
}
int ShootingProblem::num_segments() const {
  return static_cast<int>(impl_->segments.size());
}
int ShootingProblem::num_samples() const {
  return static_cast<int>(impl_->hlog.t.size());
}
int ShootingProblem::num_residuals() const { return impl_->num_residuals; }
int ShootingProblem::num_finite_residuals() const {
  return impl_->num_finite_residuals;
}
const std::vector<FreeParameter>& ShootingProblem::free() const {
  return impl_->free;
}
const std::vector<OutputChannel>& ShootingProblem::channels() const {
  return impl_->channels;
}
bool ShootingProblem::sigma_estimated(int channel) const {
  return impl_->estimated[static_cast<std::size_t>(channel)];
}
const std::vector<double>& ShootingProblem::measured(int channel) const {
  return impl_->y[static_cast<std::size_t>(channel)];
}
const Parameters& ShootingProblem::start() const { return impl_->start; }
const std::array<double, 4>& ShootingProblem::state_scale() const {
  return impl_->layout.state_scale;
}
double ShootingProblem::time(int k) const {
  return impl_->hlog.t[static_cast<std::size_t>(k)];
}
std::pair<int, int> ShootingProblem::segment(int j) const {
  return impl_->segments[static_cast<std::size_t>(j)];
}

const EndStopSamples& ShootingProblem::end_stops() const {
  return impl_->end_stops;
}

std::vector<double> ShootingProblem::StartTheta() const {
  std::vector<double> theta;
  for (const FreeParameter& f : impl_->free)
    theta.push_back(f.ToTheta(f.start));
  return theta;
}

std::vector<double> ShootingProblem::StartStates() const {
  return impl_->start_states;
}

Parameters ShootingProblem::ParametersAt(const double* theta) const {
  Parameters p = impl_->start;
  for (std::size_t i = 0; i < impl_->free.size(); ++i) {
    const FreeParameter& f = impl_->free[i];
    p.Set(f.param, std::clamp(f.FromTheta(theta[i]), f.lower, f.upper));
  }
  return p;
}

ShootingProblem::ShootingProblem() = default;

bool ShootingProblem::joined(int j) const {
  return impl_->joined[static_cast<std::size_t>(j)];
}

std::unique_ptr<ceres::CostFunction> ShootingProblem::SegmentCostFunction(
    int j, JacobianMode mode, ShootingCounters* counters) const {
  const Impl& im = *impl_;
  const int nt = num_theta();
  const auto [k0, k1] = im.segments[static_cast<std::size_t>(j)];
  // Unjoined: the segment's own last sample is fitted and there is no
  // continuity residual (at a gap, and at the end of the log).
  const bool last = !im.joined[static_cast<std::size_t>(j)];
  auto segment =
      std::make_unique<SegmentCost>(im.hlog, im.layout, k0, k1, last, counters);
  std::unique_ptr<ceres::CostFunction> cost;
  if (mode == JacobianMode::kSensitivity) {
    cost = std::move(segment);
  } else {
    const int rows = segment->num_residuals();
    ceres::NumericDiffOptions nd;
    nd.relative_step_size = im.numeric_step;
    nd.ridders_relative_initial_step_size = im.numeric_step;
    auto* functor = new SegmentResidualFunctor(std::move(segment));
    auto add_blocks = [&](auto* numeric) {
      numeric->AddParameterBlock(nt);
      numeric->AddParameterBlock(kNumHydraulic);
      if (!last) numeric->AddParameterBlock(kNumHydraulic);
      numeric->SetNumResiduals(rows);
      cost.reset(numeric);
    };
    if (im.numeric_ridders) {
      add_blocks(
          new ceres::DynamicNumericDiffCostFunction<SegmentResidualFunctor,
                                                    ceres::RIDDERS>(
              functor, ceres::TAKE_OWNERSHIP, nd));
    } else {
      add_blocks(
          new ceres::DynamicNumericDiffCostFunction<SegmentResidualFunctor,
                                                    ceres::CENTRAL>(
              functor, ceres::TAKE_OWNERSHIP, nd));
    }
  }
  return cost;
}

std::pair<std::unique_ptr<ceres::CostFunction>,
          std::unique_ptr<ceres::CostFunction>>
ShootingProblem::SeparateSegmentCostFunctions(
    int j, ShootingCounters* counters) const {
  const Impl& im = *impl_;
  const auto [k0, k1] = im.segments[static_cast<std::size_t>(j)];
  if (!joined(j)) {
    return {SegmentCostFunction(j, JacobianMode::kSensitivity, counters),
            nullptr};
  }
  return SeparateSegmentCosts(im.hlog, im.layout, k0, k1, counters);
}

void ShootingProblem::AddResidualBlocks(ceres::Problem* problem, double* theta,
                                        double* states, JacobianMode mode,
                                        ShootingCounters* counters,
                                        bool separate_continuity,
                                        bool compress) const {
  const Impl& im = *impl_;
  const int m = num_segments();
  const int nt = num_theta();
  const bool separate =
      separate_continuity && mode == JacobianMode::kSensitivity;
  const bool compressed = compress && mode == JacobianMode::kSensitivity;
  // The measurement blocks first: Ceres evaluates the blocks in order on
  // each thread, so a continuity block finds its segment's integration.
  std::vector<std::pair<int, std::unique_ptr<ceres::CostFunction>>> joints;
  for (int j = 0; j < m; ++j) {
    std::vector<double*> blocks = {theta, states + kNumHydraulic * j};
    std::unique_ptr<ceres::CostFunction> cost;
    if (separate) {
      auto costs = SeparateSegmentCostFunctions(j, counters);
      cost = std::move(costs.first);
      if (costs.second) joints.emplace_back(j, std::move(costs.second));
    } else {
      cost = SegmentCostFunction(j, mode, counters);
      if (joined(j)) blocks.push_back(states + kNumHydraulic * (j + 1));
    }
    if (compressed) cost = Compress(std::move(cost));
    problem->AddResidualBlock(cost.release(), nullptr, blocks);
  }
  for (auto& [j, cost] : joints) {
    problem->AddResidualBlock(cost.release(), nullptr, theta,
                              states + kNumHydraulic * j,
                              states + kNumHydraulic * (j + 1));
  }
  for (int i = 0; i < nt; ++i) {
    const FreeParameter& f = im.free[static_cast<std::size_t>(i)];
    problem->SetParameterLowerBound(theta, i, f.theta_lower());
    problem->SetParameterUpperBound(theta, i, f.theta_upper());
  }
}

bool ShootingProblem::Simulate(const double* theta, const double* states,
                               std::vector<ModelOutput>* x,
                               std::string* error) const {
  const Impl& im = *impl_;
  // Samples no segment covers stay NaN.
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  x->assign(im.hlog.t.size(), {kNaN, kNaN, kNaN, kNaN, kNaN});
  // Segments on several threads: a joint sample is the next segment's
  // start state, which that segment writes, so no two write one sample.
  const int m = num_segments();
  std::atomic<int> next{0};
  std::mutex mutex;
  int failed = m;  // the first failed segment, whose error is reported
  std::string first_error;
  auto work = [&]() {
    SegmentIntegrator integrator(im.hlog, im.layout.state_scale,
                                 im.layout.tolerances);
    std::string e;
    for (int j = next++; j < m; j = next++) {
      {
        const std::lock_guard<std::mutex> lock(mutex);
        if (failed < j) return;
      }
      const auto [k0, k1] = im.segments[static_cast<std::size_t>(j)];
      double x0[kNumHydraulic];
      for (int i = 0; i < kNumHydraulic; ++i) {
        x0[i] = states[kNumHydraulic * j + i] * im.layout.state_scale[i];
      }
      const int k_end = im.joined[static_cast<std::size_t>(j)] ? k1 - 1 : k1;
      auto record = [&, k0 = k0](int i, const double* s, const double*) {
        if (k0 + i > k_end) return;
        const auto k = static_cast<std::size_t>(k0 + i);
        (*x)[k] = {s[0], s[1], s[2], s[3], im.layout.spool_x[k]};
      };
      if (!integrator.Run(theta, x0, k0, k1, false, record, &e)) {
        const std::lock_guard<std::mutex> lock(mutex);
        if (j < failed) {
          failed = j;
          first_error = e;
        }
        return;
      }
    }
  };
  RunOnWorkers(std::max(1, std::min(im.num_threads, m)), work);
  if (failed < m) {
    if (error != nullptr) *error = first_error;
    return false;
  }
  return true;
}

bool ShootingProblem::ResidualStatistics(
    const double* theta, const double* states,
    std::vector<ChannelResidualStats>* stats, std::string* error) const {
  const Impl& im = *impl_;
  stats->clear();
  std::vector<ModelOutput> x;
  if (!Simulate(theta, states, &x, error)) return false;
  // The fitted sensor offsets are part of the prediction.
  const Parameters at = theta != nullptr ? ParametersAt(theta) : im.start;
  for (std::size_t c = 0; c < im.channels.size(); ++c) {
    const OutputChannel& ch = im.channels[c];
    ChannelResidualStats st;
    st.name = ch.name;
    st.kind = ch.kind;
    st.sigma = im.layout.sigma[c];
    st.sigma_estimated = im.estimated[c];
    double sum = 0, sum2 = 0, ysum = 0;
    for (std::size_t k = 0; k < x.size(); ++k) {
      const double y = im.y[c][k];
      if (!std::isfinite(y) || !im.covered[k]) continue;
      const double r = Predict(ch, x[k], at) - y;
      ++st.samples;
      sum += r;
      sum2 += r * r;
      ysum += y;
      st.max_abs = std::max(st.max_abs, std::abs(r));
    }
    if (st.samples > 0) {
      const double n = static_cast<double>(st.samples);
      const double ymean = ysum / n;
      double spread = 0;
      for (std::size_t k = 0; k < x.size(); ++k) {
        const double y = im.y[c][k];
        if (std::isfinite(y) && im.covered[k]) {
          spread += (y - ymean) * (y - ymean);
        }
      }
      st.mean = sum / n;
      st.rms = std::sqrt(sum2 / n);
      st.std = std::sqrt(std::max(0.0, sum2 / n - st.mean * st.mean));
      st.fit_percent =
          spread > 0 ? 100.0 * (1.0 - std::sqrt(sum2 / spread)) : 0.0;
    }
    stats->push_back(st);
  }
  return true;
}

}  // namespace internal
}  // namespace hsd
