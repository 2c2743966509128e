#include "hsd/controller/rig_emulator.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "hsd/controller/pid.h"
#include "hsd/model/internal/text.h"
#include "hsd/model/internal/validation.h"

namespace hsd {
namespace {

// Random stream numbers (StreamSeed): one per sensor channel, by Channel
// index, and one for the dropped rows.
constexpr std::uint64_t kDropStream = 100;

// Numbers in messages: six significant digits, "0.005" rather than
// "5e-3".
constexpr auto Num = internal::Sig6;  // hsd/model/internal/text.h

std::string Percent(double fraction) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(1);
  os << 100.0 * fraction << " %";
  return os.str();
}

// The P(ID) loop of the rig: closes the valve in holds, feeds back the true
// or the measured position, and rounds its output to the analog output's
// resolution. Update is called once per sample, in order, so the sample
// count indexes the precomputed position noise.
class RigController final : public Controller {
 public:
  RigController(const PidGains& gains, const RigEmulatorOptions& options,
                const SpecSignal& reference,
                const std::vector<double>& position_noise)
      : pid_(gains),
        options_(options),
        reference_(reference),
        position_noise_(position_noise),
        u_max_(gains.u_max) {}

  double SampleTime() const override { return pid_.SampleTime(); }

  void Reset() override {
    pid_.Reset();
    sample_ = 0;
    saturated_ = false;
  }

  double Update(double t, const State& x, double x_ref) override {
    const std::size_t k = sample_++;
    if (reference_.InHold(t)) {
      saturated_ = false;
      return 0.0;
    }
    State seen = x;
    if (options_.feedback == RigFeedback::kMeasured &&
        k < position_noise_.size()) {
      seen[kXp] = options_.sensor.x_p.Read(x[kXp], position_noise_[k]);
    }
    double u = pid_.Update(t, seen, x_ref);
    saturated_ = pid_.Saturated();
    const double q = options_.u_resolution;
    if (q > 0) u = std::clamp(q * std::round(u / q), -u_max_, u_max_);
    return u;
  }

  bool Saturated() const override { return saturated_; }

 private:
  PidController pid_;
  const RigEmulatorOptions& options_;
  const SpecSignal& reference_;
  const std::vector<double>& position_noise_;
  double u_max_;
  std::size_t sample_ = 0;
  bool saturated_ = false;
};

// Decimals that print a value of resolution r (in the file's unit): the
// fewest that write every multiple of r exactly when r has a short
// decimal form (1e-6, 0.002, 0.5), else enough for a hundredth of r; -1
// for the shortest exact text.
int Decimals(double r) {
  if (!(r > 0) || !std::isfinite(r)) return -1;
  // r 10^d stays below 1e9, where a double still resolves 1e-6.
  double scaled = r;
  for (int d = 0; d <= 15 && scaled < 1e9; ++d, scaled *= 10) {
    const double whole = std::round(scaled);
    if (whole >= 1 && std::abs(scaled - whole) <= 1e-6) return d;
  }
  return static_cast<int>(std::max(0.0, std::ceil(2.0 - std::log10(r))));
}

void AppendNumber(double v, int decimals, bool decimal_comma,
                  std::string* out) {
  char buf[64];
  const auto result = decimals < 0
                          ? std::to_chars(buf, buf + sizeof buf, v)
                          : std::to_chars(buf, buf + sizeof buf, v,
                                          std::chars_format::fixed, decimals);
  if (result.ec != std::errc()) {
    throw std::logic_error("number does not fit its buffer");
  }
  std::string_view text(buf, static_cast<std::size_t>(result.ptr - buf));
  // A reading that rounds to zero prints as "0.000", not "-0.000".
  if (text.starts_with('-') &&
      text.find_first_not_of("0.", 1) == std::string_view::npos) {
    text.remove_prefix(1);
  }
  const std::size_t start = out->size();
  out->append(text);
  if (decimal_comma) std::replace(out->begin() + start, out->end(), '.', ',');
}

// A column name as the reader takes it: quoted when it holds the
// separator or a quote, or starts like a comment.
std::string HeaderField(const std::string& name, char separator) {
  if (name.find(separator) == std::string::npos &&
      name.find('"') == std::string::npos && !name.starts_with('#')) {
    return name;
  }
  std::string quoted = "\"";
  for (char c : name) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

}  // namespace

SimulatorOptions RigEmulatorOptions::PlantSimulatorOptions() {
  SimulatorOptions o;
  o.rtol = 1e-9;
  for (double& a : o.atol) a *= 1e-3;
  return o;
}

bool RigEmulatorOptions::IsValid(std::string* error) const {
  const auto fail = internal::FailInto(error);
  if (!(duration > 0) || !std::isfinite(duration)) {
    return fail("duration must be a positive number of s, got " +
                Num(duration));
  }
  if (!(controller_rate > 0) || !std::isfinite(controller_rate)) {
    return fail("controller_rate must be a positive number of Hz, got " +
                Num(controller_rate));
  }
  if (!(u_resolution >= 0) || !std::isfinite(u_resolution)) {
    return fail("u_resolution must be a finite number of V >= 0, got " +
                Num(u_resolution));
  }
  if (!(margin >= 0) || !std::isfinite(margin)) {
    return fail("margin must be a finite number of m >= 0, got " + Num(margin));
  }
  PidGains gains;
  gains.kp = kp;
  gains.ki = ki;
  gains.kd = kd;
  gains.sample_time = 1.0 / controller_rate;
  std::string what;
  if (!gains.IsValid(&what)) return fail(what);
  if (!sensor.IsValid(&what)) return fail("sensor." + what);
  const double ratio = controller_rate / sensor.sample_rate;
  if (!(std::round(ratio) >= 1) ||
      std::abs(ratio - std::round(ratio)) > 1e-9 * ratio) {
    return fail("controller_rate (" + Num(controller_rate) +
                " Hz) must be a whole multiple of sensor.sample_rate (" +
                Num(sensor.sample_rate) + " Hz)");
  }
  if (!simulator.IsValid(&what)) return fail("simulator: " + what);
  return true;
}

std::string ToString(RigStatus status) {
  static constexpr std::array<std::string_view, 3> kNames = {
      "success", "solver failure", "end stop"};
  return std::string(internal::EnumName(status, kNames, "unknown"));
}

std::string RigSummary::BriefReport() const {
  std::ostringstream os;
  os << "rig: " << ToString(status) << ", " << controller_samples
     << " controller samples, " << rows << " rows logged (" << dropped_rows
     << " dropped), output saturated in " << Percent(saturated_fraction)
     << ", holds " << Percent(hold_fraction)
     << ", p1 or p2 outside [0, p_s] in " << Percent(pressure_outside_fraction)
     << ", " << simulation.steps << " solver steps";
  if (end_stop_contact) os << "; the piston touched an end stop";
  if (!message.empty()) os << "; " << message;
  return os.str();
}

const std::vector<double>& RigLog::get(Channel c) const {
  if (const std::vector<double>* v = SensorMember(*this, c)) return *v;
  if (c == Channel::kT) return t;
  if (c == Channel::kU) return u;
  if (c == Channel::kXref) return x_ref;
  throw std::invalid_argument("no such channel");
}

std::vector<double>& RigLog::get(Channel c) {
  return const_cast<std::vector<double>&>(
      static_cast<const RigLog&>(*this).get(c));
}

void RigLog::Clear() {
  for (const ChannelSpec& spec : ChannelTable()) get(spec.id).clear();
}

void CheckReference(const SpecSignal& x_ref, const Parameters& truth,
                    double margin) {
  const double stroke = truth[Param::kStroke];
  const double lo = margin;
  const double hi = stroke - margin;
  if (!(lo <= hi)) {
    throw std::invalid_argument("margin " + Num(margin) +
                                " m leaves no room in the stroke of " +
                                Num(stroke) + " m");
  }
  if (x_ref.Min() < lo || x_ref.Max() > hi) {
    throw std::invalid_argument(
        "x_ref spans [" + Num(x_ref.Min()) + ", " + Num(x_ref.Max()) +
        "] m, outside [margin, stroke - margin] = [" + Num(lo) + ", " +
        Num(hi) + "] m (cylinder.stroke " + Num(stroke) + " m, margin " +
        Num(margin) + " m)");
  }
}

RigSummary EmulateRig(const Parameters& truth, const SpecSignal& x_ref,
                      const Signal* force, const RigEmulatorOptions& options,
                      RigLog* log, ClosedLoopTrajectory* truth_run) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("invalid rig options: " + error);
  }
  if (!truth.IsValid(&error)) {
    throw std::invalid_argument("invalid truth parameters: " + error);
  }
  CheckReference(x_ref, truth, options.margin);

  ClosedLoopOptions loop;
  loop.sample_time = 1.0 / options.controller_rate;
  loop.duration = options.duration;
  loop.simulator = options.simulator;
  loop.simulator.end_stop =
      options.allow_end_stops ? EndStopPolicy::kContact : EndStopPolicy::kError;
  // The same sample count RunClosedLoop uses.
  const auto samples = static_cast<std::size_t>(std::floor(
                           loop.duration / loop.sample_time + 1e-9)) +
                       1;

  // The noise of every sensor channel at every controller sample, drawn
  // before the run so that the controller (measured feedback) and the log
  // see the same readings, each channel from its own stream.
  std::array<std::vector<double>, kNumChannels> noise;
  for (const ChannelSpec& spec : ChannelTable()) {
    if (!SensorOptions::HasSensor(spec.id)) continue;
    NormalSource source(StreamSeed(options.sensor.seed, Index(spec.id)));
    std::vector<double>& z = noise[Index(spec.id)];
    z.resize(samples);
    for (double& v : z) v = source.Next();
  }

  PidGains gains;
  gains.kp = options.kp;
  gains.ki = options.ki;
  gains.kd = options.kd;
  gains.u_max = truth[Param::kMaxVoltage];
  gains.sample_time = loop.sample_time;
  RigController controller(gains, options, x_ref, noise[Index(Channel::kXp)]);

  ClosedLoopTrajectory local_run;
  ClosedLoopTrajectory& run = truth_run != nullptr ? *truth_run : local_run;
  RigSummary summary;
  summary.simulation =
      RunClosedLoop(truth, controller, x_ref, force, loop, &run);
  const SimulationSummary& sim = summary.simulation;
  summary.end_stop_contact = sim.end_stop_contact;
  if (sim.status == SimulationStatus::kEndStop) {
    summary.status = RigStatus::kEndStop;
    summary.message = sim.message;
  } else if (!sim.ok()) {
    summary.status = RigStatus::kSolverFailure;
    summary.message = sim.message;
  }

  const std::size_t n = run.plant.t.size();
  summary.controller_samples = static_cast<long>(n);
  const double ps = truth[Param::kSupplyPressure];
  long saturated = 0, held = 0, outside = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const State& x = run.plant.x[k];
    if (run.saturated[k]) ++saturated;
    if (x_ref.InHold(run.plant.t[k])) ++held;
    if (x[kP1] < 0 || x[kP1] > ps || x[kP2] < 0 || x[kP2] > ps) ++outside;
  }
  if (n > 0) {
    const auto count = static_cast<double>(n);
    summary.saturated_fraction = static_cast<double>(saturated) / count;
    summary.hold_fraction = static_cast<double>(held) / count;
    summary.pressure_outside_fraction = static_cast<double>(outside) / count;
  }

  // The logger samples every m-th controller sample; a dropped row is
  // decided by its own stream, one draw per candidate row.
  const auto m = static_cast<std::size_t>(
      std::round(options.controller_rate / options.sensor.sample_rate));
  std::mt19937_64 drops(StreamSeed(options.sensor.seed, kDropStream));
  const SensorOptions& sensor = options.sensor;
  log->Clear();
  for (std::size_t k = 0; k < n; k += m) {
    if (sensor.drop_probability > 0 &&
        UniformFromBits(drops()) < sensor.drop_probability) {
      ++summary.dropped_rows;
      continue;
    }
    const State& x = run.plant.x[k];
    const auto read = [&](Channel c, double value) {
      return sensor.channel(c).Read(value, noise[Index(c)][k]);
    };
    log->t.push_back(run.plant.t[k]);
    log->u.push_back(run.plant.u[k]);
    log->x_p.push_back(read(Channel::kXp, x[kXp]));
    log->p1.push_back(read(Channel::kP1, x[kP1]));
    log->p2.push_back(read(Channel::kP2, x[kP2]));
    log->x_s.push_back(read(Channel::kXs, x[kXs]));
    log->v_p.push_back(read(Channel::kVp, x[kVp]));
    log->x_ref.push_back(run.x_ref[k]);
    log->force.push_back(read(Channel::kForce, run.force[k]));
    log->p_s.push_back(read(Channel::kPs, run.plant.supply[k]));
  }
  summary.rows = static_cast<long>(log->size());
  return summary;
}

bool RigLogFormat::IsValid(std::string* error) const {
  const auto fail = internal::FailInto(error);
  if (channels.empty() || channels.front() != Channel::kT) {
    return fail("the first column must be the time t");
  }
  for (std::size_t i = 0; i < channels.size(); ++i) {
    if (Index(channels[i]) < 0 || Index(channels[i]) >= kNumChannels) {
      return fail("unknown channel");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (channels[j] == channels[i]) {
        return fail("channel '" + std::string(Spec(channels[i]).name) +
                    "' is written twice");
      }
    }
  }
  if (separator != ',' && separator != ';' && separator != '\t') {
    return fail("the separator must be ',', ';' or a tab");
  }
  if (decimal_comma && separator == ',') {
    return fail("a decimal comma needs the separator ';' or a tab");
  }
  for (const std::string& line : comments) {
    if (line.find('\n') != std::string::npos) {
      return fail("a comment line holds a line break");
    }
  }
  return true;
}

std::array<double, kNumChannels> LogResolutions(
    const RigEmulatorOptions& options) {
  std::array<double, kNumChannels> r{};
  r[Index(Channel::kT)] = 1.0 / options.sensor.sample_rate;
  r[Index(Channel::kU)] = options.u_resolution;
  r[Index(Channel::kXref)] = options.sensor.x_p.quantum;
  for (const ChannelSpec& spec : ChannelTable()) {
    if (SensorOptions::HasSensor(spec.id)) {
      r[Index(spec.id)] = options.sensor.channel(spec.id).quantum;
    }
  }
  return r;
}

std::string FormatRigLog(const RigLog& log, const RigLogFormat& format) {
  std::string error;
  if (!format.IsValid(&error)) {
    throw std::invalid_argument("invalid log format: " + error);
  }
  struct Column {
    const std::vector<double>* values;
    double to_si;
    int decimals;
  };
  std::vector<Column> columns;
  std::string out;
  for (const std::string& line : format.comments) {
    out += line.empty() ? "#\n" : "# " + line + "\n";
  }
  for (std::size_t i = 0; i < format.channels.size(); ++i) {
    const Channel c = format.channels[i];
    const Unit& unit = format.columns.unit(c);
    const std::vector<double>& values = log.get(c);
    if (values.size() != log.size()) {
      throw std::invalid_argument("log channel '" + std::string(Spec(c).name) +
                                  "' has " + std::to_string(values.size()) +
                                  " values for " + std::to_string(log.size()) +
                                  " rows");
    }
    columns.push_back({&values, unit.to_si,
                       Decimals(format.resolution[Index(c)] / unit.to_si)});
    if (i > 0) out += format.separator;
    out += HeaderField(format.columns.column(c), format.separator);
  }
  out += '\n';
  out.reserve(out.size() + log.size() * 8 * columns.size());
  for (std::size_t k = 0; k < log.size(); ++k) {
    for (std::size_t i = 0; i < columns.size(); ++i) {
      if (i > 0) out += format.separator;
      AppendNumber((*columns[i].values)[k] / columns[i].to_si,
                   columns[i].decimals, format.decimal_comma, &out);
    }
    out += '\n';
  }
  return out;
}

}  // namespace hsd
