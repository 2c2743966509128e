// Rig-like logs made inside the identification tests: a P position loop
// (PidController, kp = 200 V/m) around the drive with a known parameter set,
// simulated in-process by RunClosedLoop, with optional Gaussian noise drawn
// deterministically (std::mt19937_64 and Box-Muller on its raw integers, so
// the draws do not depend on the standard library's distributions).
#ifndef HSD_TESTS_IDENTIFY_TEST_UTIL_H_
#define HSD_TESTS_IDENTIFY_TEST_UTIL_H_

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "hsd/controller/closed_loop.h"
#include "hsd/controller/pid.h"
#include "hsd/identify/diagnostics.h"
#include "hsd/identify/identify.h"
#include "hsd/identify/output_channel.h"
#include "hsd/model/log.h"
#include "hsd/model/parameters.h"
#include "hsd/model/signal_spec.h"

namespace hsd::testing {

// Noise of a rig's sensors (docs/model.md, simulator.h): position 2 um,
// pressures 2e4 Pa.
inline constexpr double kSigmaX = 2e-6;
inline constexpr double kSigmaP = 2e4;

// A reference that moves the piston in both directions at several speeds
// (friction), with steps (bulk modulus, mass) and short holds (leakage),
// inside the stroke.
inline constexpr const char* kRichReference =
    "multisine:amplitude=0.025,offset=0.08,f_min=0.3,f_max=4,count=8,seed=3";
inline constexpr const char* kSquareReference =
    "square:amplitude=0.015,frequency=1.5,offset=0.07";

// A worn rig like datasets/rig_a/truth.toml: lower bulk modulus, more
// friction and leakage than nominal.
inline Parameters WornRigTruth() {
  Parameters p;
  p.Set(Param::kBulkModulus, 120e6);
  p.Set(Param::kViscousFriction, 650);
  p.Set(Param::kCoulombFriction, 160);
  p.Set(Param::kStictionFriction, 90);
  p.Set(Param::kStribeckVelocity, 0.012);
  p.Set(Param::kSealCoefficient, 0.025);
  p.Set(Param::kInternalLeakage, 4e-12);
  p.Set(Param::kExternalLeakage, 3e-13);
  return p;
}

struct TestLogOptions {
  std::string reference = kRichReference;
  double duration = 2.0;     // [s]
  double rtol = 1e-10;       // of the plant integration
  double atol_scale = 1e-3;  // times SimulatorOptions' atol
  bool with_xs = false;      // log the spool position
  bool with_vp = false;      // log the piston velocity
  bool with_ps = false;      // log the supply pressure at the valve
};

// Channel c of a log, from the samples k0 to n of a trajectory (value(k)).
template <typename Value>
void PutTrajectoryChannel(Log* log, Channel c, std::size_t k0, std::size_t n,
                          Value value) {
  LogChannel& ch = log->channels[Index(c)];
  ch.present = true;
  ch.column = std::string(Spec(c).name);
  ch.values.clear();
  for (std::size_t k = k0; k < n; ++k) ch.values.push_back(value(k));
}

// The log every test log starts from: t, u (applied), x_p, p1 and p2 of tr
// from sample k0 on, its lines numbered as below a CSV header.
inline Log TrajectoryLog(const ClosedLoopTrajectory& tr, std::size_t k0 = 0) {
  Log log;
  log.path = "in-memory";
  const std::size_t n = tr.plant.t.size();
  log.num_rows = static_cast<int>(n - k0);
  auto put = [&](Channel c, auto value) {
    PutTrajectoryChannel(&log, c, k0, n, value);
  };
  put(Channel::kT, [&](std::size_t k) { return tr.plant.t[k]; });
  put(Channel::kU, [&](std::size_t k) { return tr.plant.u[k]; });
  put(Channel::kXp, [&](std::size_t k) { return tr.plant.x[k][kXp]; });
  put(Channel::kP1, [&](std::size_t k) { return tr.plant.x[k][kP1]; });
  put(Channel::kP2, [&](std::size_t k) { return tr.plant.x[k][kP2]; });
  for (int k = 0; k < log.num_rows; ++k) log.lines.push_back(k + 2);
  return log;
}

// A noise-free closed-loop log of the drive with parameters truth, sampled
// at 1 kHz: t, u (applied), x_p, p1, p2 (and x_s, v_p, p_s on request)
// and x_ref.
inline Log MakeClosedLoopLog(const Parameters& truth,
                             const TestLogOptions& o = TestLogOptions()) {
  PidController pid(PidGains{});
  ClosedLoopOptions cl;
  cl.duration = o.duration;
  cl.simulator.rtol = o.rtol;
  for (double& a : cl.simulator.atol) a *= o.atol_scale;
  SignalContext ctx;
  ctx.duration = o.duration;
  const auto ref = ParseSignalSpec(o.reference, ctx);
  ClosedLoopTrajectory tr;
  const SimulationSummary s = RunClosedLoop(truth, pid, *ref, nullptr, cl, &tr);
  if (!s.ok()) throw std::runtime_error("test log: " + s.message);
  Log log = TrajectoryLog(tr);
  auto put = [&](Channel c, auto value) {
    PutTrajectoryChannel(&log, c, 0, tr.plant.t.size(), value);
  };
  put(Channel::kXref, [&](std::size_t k) { return tr.x_ref[k]; });
  if (o.with_xs) {
    put(Channel::kXs, [&](std::size_t k) { return tr.plant.x[k][kXs]; });
  }
  if (o.with_vp) {
    put(Channel::kVp, [&](std::size_t k) { return tr.plant.x[k][kVp]; });
  }
  if (o.with_ps) {
    put(Channel::kPs, [&](std::size_t k) { return tr.plant.supply[k]; });
  }
  return log;
}

// The finding of d with this id; nullptr when there is none.
inline const Finding* FindFinding(const MismatchDiagnostics& d,
                                  const std::string& id) {
  for (const Finding& f : d.findings) {
    if (f.id == id) return &f;
  }
  return nullptr;
}

// Every finding's message, one a line: what a failed expectation prints.
inline std::string FindingMessages(const MismatchDiagnostics& d) {
  std::string s;
  for (const Finding& f : d.findings) s += f.Message() + "\n";
  return s;
}

// Standard normal draws: Box-Muller on 53-bit uniforms from the raw output
// of mt19937_64, so a seed gives the same numbers on every platform.
class NormalSource {
 public:
  explicit NormalSource(std::uint64_t seed) : rng_(seed) {}
  double Next() {
    if (have_spare_) {
      have_spare_ = false;
      return spare_;
    }
    const double u1 = Uniform();
    const double u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * std::numbers::pi * u2);
    have_spare_ = true;
    return r * std::cos(2.0 * std::numbers::pi * u2);
  }

 private:
  // In (0, 1): never 0, so the logarithm is finite.
  double Uniform() {
    return (static_cast<double>(rng_() >> 11) + 0.5) * 0x1.0p-53;
  }
  std::mt19937_64 rng_;
  double spare_ = 0;
  bool have_spare_ = false;
};

// Adds white Gaussian noise to x_p (sigma_x) and p1, p2 (sigma_p).
inline void AddNoise(Log* log, double sigma_x, double sigma_p,
                     std::uint64_t seed) {
  NormalSource normal(seed);
  for (const Channel c : {Channel::kXp, Channel::kP1, Channel::kP2}) {
    const double sigma = c == Channel::kXp ? sigma_x : sigma_p;
    for (double& v : log->channels[Index(c)].values) v += sigma * normal.Next();
  }
}

// A closed-loop log of the worn rig (WornRigTruth) over duration [s] on
// reference; with noise_seed, noisy at the rig's sensor levels.
inline Log WornRigLog(double duration,
                      std::optional<std::uint64_t> noise_seed = std::nullopt,
                      std::string reference = kRichReference) {
  TestLogOptions lo;
  lo.duration = duration;
  lo.reference = std::move(reference);
  Log log = MakeClosedLoopLog(WornRigTruth(), lo);
  if (noise_seed) AddNoise(&log, kSigmaX, kSigmaP, *noise_seed);
  return log;
}

// Identification options with the noise levels of x_p, p1 and p2 given as
// the rig's (kSigmaX, kSigmaP) instead of estimated from the data, and the
// integration tolerances rtol and atol_fraction.
inline IdentifyOptions GivenNoiseOptions(
    double rtol = IdentifyOptions().rtol,
    double atol_fraction = IdentifyOptions().atol_fraction) {
  IdentifyOptions o;
  o.rtol = rtol;
  o.atol_fraction = atol_fraction;
  FindOutputChannel(o.channels, "x_p")->noise_sigma = kSigmaX;
  FindOutputChannel(o.channels, "p1")->noise_sigma = kSigmaP;
  FindOutputChannel(o.channels, "p2")->noise_sigma = kSigmaP;
  return o;
}

// The log as CSV in SI units, with the channel names as column names.
inline std::string FormatLogCsv(const Log& log) {
  std::string out;
  std::vector<Channel> cols;
  for (const ChannelSpec& spec : ChannelTable()) {
    if (log.has(spec.id)) {
      out += (cols.empty() ? "" : ",") + std::string(spec.name);
      cols.push_back(spec.id);
    }
  }
  out += "\n";
  char buf[40];
  for (int k = 0; k < log.num_rows; ++k) {
    for (std::size_t i = 0; i < cols.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%s%.17g", i == 0 ? "" : ",",
                    log.get(cols[i])[static_cast<std::size_t>(k)]);
      out += buf;
    }
    out += "\n";
  }
  return out;
}

// log without the rows whose keep entry is false (keep has one entry a
// row); the lines are cut to the new row count.
inline Log KeepRows(const Log& full, const std::vector<bool>& keep) {
  Log log = full;
  for (LogChannel& ch : log.channels) {
    if (!ch.present) continue;
    std::vector<double> kept;
    for (std::size_t k = 0; k < ch.values.size(); ++k) {
      if (keep[k]) kept.push_back(ch.values[k]);
    }
    ch.values = kept;
  }
  log.num_rows = static_cast<int>(log.channels[0].values.size());
  log.lines.resize(static_cast<std::size_t>(log.num_rows));
  return log;
}

}  // namespace hsd::testing

#endif  // HSD_TESTS_IDENTIFY_TEST_UTIL_H_
