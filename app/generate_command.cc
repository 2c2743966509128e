// hsd generate: an emulated test rig. The truth parameters run in a
// proportional position loop following a built-in reference, and the
// sensors' readings are written as a rig log plus a sidecar that says how
// it was made.
#include <charconv>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "cli_common.h"
#include "commands.h"
#include "generate_internal.h"
#include "hsd/controller/rig_emulator.h"
#include "hsd/model/atomic_file.h"
#include "hsd/model/file_hash.h"
#include "hsd/model/internal/text.h"
#include "hsd/model/param_file.h"
#include "hsd/model/signal_spec.h"
#include "interrupt.h"
#include "run_bounds.h"

namespace hsd::app {
namespace {

using generate::GenerateOptions;
using generate::GeneratePlan;

constexpr const char* kCmd = "generate";
// Above these fractions of the run a log is a poor identification input:
// the loop was not in control, or the pressures were clipped by the model's
// cavitation-free orifice law. Warned about, not refused.
constexpr double kWarnSaturated = 0.02;
constexpr double kWarnPressureOutside = 0.02;
// A reference that starts farther than this from initial.position starts
// the run with a step [m].
constexpr double kWarnStartOffset = 1e-3;

// Numbers in messages: six significant digits, "1000" rather than "1e3".
constexpr auto Num = internal::Sig6;  // hsd/model/internal/text.h

bool ParseDouble(std::string_view text, double* value) {
  if (text.size() > 1 && text[0] == '+') text.remove_prefix(1);
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, *value);
  return !text.empty() && r.ec == std::errc() && r.ptr == end &&
         std::isfinite(*value);
}

// "CH=VALUE" of a sensor option: the channel and the value text.
std::pair<Channel, std::string> SensorAssignment(const std::string& option,
                                                 const std::string& text) {
  const std::size_t eq = text.find('=');
  const std::string name = text.substr(0, std::min(eq, text.size()));
  const std::optional<Channel> c = FindChannel(name);
  const std::string known = "x_p, p1, p2, x_s, v_p, force, p_s";
  if (eq == std::string::npos) {
    throw std::invalid_argument(
        option + " '" + text +
        "' is not CHANNEL=VALUE (sensor channels: " + known + ")");
  }
  if (!c || !SensorOptions::HasSensor(*c)) {
    throw std::invalid_argument(option + " '" + text +
                                "': unknown sensor channel '" + name +
                                "' (sensor channels: " + known + ")");
  }
  return {*c, text.substr(eq + 1)};
}

double SensorNumber(const std::string& option, const std::string& text,
                    const std::string& value) {
  double v = 0;
  if (!ParseDouble(value, &v)) {
    throw std::invalid_argument(option + " '" + text + "': '" + value +
                                "' is not a finite number");
  }
  return v;
}

// The sensor options of one number per channel, CHANNEL=VALUE: the
// option's texts and the channel's field they set.
struct SensorFlag {
  const char* flag;
  std::vector<std::string> GenerateOptions::*texts;
  double SensorChannel::*field;
  const char* help;
};
constexpr SensorFlag kSensorFlags[] = {
    {"--noise", &GenerateOptions::noise, &SensorChannel::noise_std,
     "Noise standard deviation of a sensor channel, CHANNEL=STD in its SI "
     "unit (repeatable); defaults: x_p=2e-6 m, p1=p2=2e4 Pa, "
     "x_s=v_p=force=0"},
    {"--quantum", &GenerateOptions::quantum, &SensorChannel::quantum,
     "Quantisation step of a sensor channel, CHANNEL=STEP (repeatable); "
     "defaults: x_p=1e-6 m, p1=p2=25e6/4095 Pa (12 bits over 0-25 MPa), "
     "x_s=1e-8 m, v_p=1e-6 m/s, force=0.1 N; 0: none"},
    {"--bias", &GenerateOptions::bias, &SensorChannel::bias,
     "Constant offset of a sensor channel, CHANNEL=VALUE (repeatable); "
     "default 0"},
    {"--gain", &GenerateOptions::gain, &SensorChannel::gain,
     "Relative gain error of a sensor channel, CHANNEL=VALUE (repeatable): "
     "it reads (1 + VALUE) times the true value, e.g. p1=0.01 for 1 % high; "
     "default 0"},
};

void ApplySensorOptions(const GenerateOptions& o, SensorOptions* s) {
  for (const SensorFlag& f : kSensorFlags) {
    for (const std::string& text : o.*f.texts) {
      const auto [c, value] = SensorAssignment(f.flag, text);
      s->channel(c).*f.field = SensorNumber(f.flag, text, value);
    }
  }
  for (const std::string& text : o.range) {
    const auto [c, value] = SensorAssignment("--range", text);
    const std::size_t colon = value.find(':');
    if (colon == std::string::npos) {
      throw std::invalid_argument("--range '" + text +
                                  "' is not CHANNEL=MIN:MAX");
    }
    s->channel(c).min = SensorNumber("--range", text, value.substr(0, colon));
    s->channel(c).max = SensorNumber("--range", text, value.substr(colon + 1));
  }
  for (const ChannelSpec& spec : ChannelTable()) {
    if (!SensorOptions::HasSensor(spec.id)) continue;
    std::string error;
    if (!s->channel(spec.id).IsValid(&error)) {
      throw std::invalid_argument("sensor channel " + std::string(spec.name) +
                                  ": " + error);
    }
  }
}

// The rates, the drop probability and the sensor options into o->rig.
void ApplyRigOptions(GenerateOptions* o) {
  if (!(o->duration >= 0) || !std::isfinite(o->duration)) {
    throw std::invalid_argument("--duration must be a positive number of s");
  }
  if (!(o->rig.sensor.sample_rate > 0) ||
      !std::isfinite(o->rig.sensor.sample_rate)) {
    throw std::invalid_argument("--rate must be a positive number of Hz, got " +
                                Num(o->rig.sensor.sample_rate));
  }
  if (!(o->rig.controller_rate > 0) || !std::isfinite(o->rig.controller_rate)) {
    throw std::invalid_argument(
        "--controller-rate must be a positive number of Hz, got " +
        Num(o->rig.controller_rate));
  }
  const double ratio = o->rig.controller_rate / o->rig.sensor.sample_rate;
  if (std::abs(ratio - std::round(ratio)) > 1e-9 * ratio ||
      std::round(ratio) < 1) {
    throw std::invalid_argument("--controller-rate (" +
                                Num(o->rig.controller_rate) +
                                " Hz) must be a whole multiple of --rate (" +
                                Num(o->rig.sensor.sample_rate) + " Hz)");
  }
  if (!(o->rig.sensor.drop_probability >= 0 &&
        o->rig.sensor.drop_probability < 1)) {
    throw std::invalid_argument("--drop must lie in [0, 1), got " +
                                Num(o->rig.sensor.drop_probability));
  }
  o->rig.feedback =
      o->feedback == "measured" ? RigFeedback::kMeasured : RigFeedback::kTrue;
  o->rig.sensor.seed = o->seed;
  ApplySensorOptions(*o, &o->rig.sensor);
}

// The run length into o->rig.duration, and the reference and load signals
// over it.
void ParseSignals(GenerateOptions* o, GeneratePlan* plan) {
  if (o->duration > 0) {
    o->rig.duration = o->duration;
  } else if (const auto length = SignalSpecLength(o->excitation)) {
    o->rig.duration = *length;
  } else {
    throw std::invalid_argument(
        "give --duration: the excitation does not say how long it lasts "
        "(a sequence whose segments all have 'for SECONDS' does)");
  }
  CheckSampling("--rate", o->rig.sensor.sample_rate, o->rig.duration);
  CheckControllerSteps("--controller-rate", o->rig.controller_rate,
                       o->rig.duration);
  SignalContext context;
  context.duration = o->rig.duration;
  try {
    plan->x_ref = ParseSignalSpec(o->excitation, context);
    CheckReference(*plan->x_ref, plan->truth, o->rig.margin);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("--excitation: " + std::string(e.what()));
  }
  if (!o->force.empty()) {
    try {
      plan->force = ParseSignalSpec(o->force, context);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("--force: " + std::string(e.what()));
    }
  }
}

// The written channels, their columns and units, and the number format.
RigLogFormat LogFormat(const GenerateOptions& o) {
  RigLogFormat format;
  for (const std::string& name : o.extra) {
    const std::optional<Channel> c = FindChannel(name);
    if (!c ||
        (*c != Channel::kXs && *c != Channel::kVp && *c != Channel::kXref &&
         *c != Channel::kForce && *c != Channel::kPs)) {
      throw std::invalid_argument(
          "--extra '" + name + "' is not one of x_s, v_p, x_ref, force, p_s");
    }
    if (std::find(format.channels.begin(), format.channels.end(), *c) ==
        format.channels.end()) {
      format.channels.push_back(*c);
    }
  }
  format.columns = ColumnMap::Parse(o.columns);
  for (const ChannelSpec& spec : ChannelTable()) {
    if (format.columns.column_given(spec.id) &&
        std::find(format.channels.begin(), format.channels.end(), spec.id) ==
            format.channels.end()) {
      throw std::invalid_argument("--column maps '" + std::string(spec.name) +
                                  "', which is not written (add --extra " +
                                  std::string(spec.name) + ")");
    }
  }
  std::string separator = o.separator;
  if (separator == "tab" || separator == "\\t") separator = "\t";
  if (separator.size() != 1) {
    throw std::invalid_argument("--separator takes one character");
  }
  format.separator = separator[0];
  format.decimal_comma = o.decimal_comma;
  format.comments = o.comments;
  format.resolution = LogResolutions(o.rig);
  std::string error;
  if (!format.IsValid(&error)) throw std::invalid_argument(error);
  return format;
}

// Checks every option and builds what the run needs; throws for bad input.
GeneratePlan Plan(GenerateOptions* o) {
  OutputPlan outputs;
  outputs.Input("--params", o->params);
  outputs.Output("--out", o->out);
  outputs.Output("--out's sidecar", o->out + ".meta.json");
  outputs.Check();
  GeneratePlan plan;
  plan.truth = LoadParameters(o->params, o->overrides);
  ApplyRigOptions(o);
  ParseSignals(o, &plan);
  std::string error;
  if (!o->rig.IsValid(&error)) throw std::invalid_argument(error);
  plan.format = LogFormat(*o);
  return plan;
}

// Warnings about a run that worked but makes a poor identification input.
void WarnAboutRun(const RigSummary& summary) {
  if (summary.saturated_fraction > kWarnSaturated) {
    PrintWarning(kCmd,
                 "the controller output was saturated in " +
                     Num(std::round(summary.saturated_fraction * 1000) / 10) +
                     " % of the samples; lower the reference's speed");
  }
  if (summary.pressure_outside_fraction > kWarnPressureOutside) {
    PrintWarning(
        kCmd,
        "p1 or p2 left [0, supply.pressure] in " +
            Num(std::round(summary.pressure_outside_fraction * 1000) / 10) +
            " % of the samples");
  }
}

int RunGenerate(GenerateOptions o) {
  for (double& a : o.rig.simulator.atol) a *= o.atol_scale;
  GeneratePlan plan;
  RunStage(kCmd, kExitBadInput, [&] { plan = Plan(&o); });

  const double x0 = plan.truth[Param::kInitialPosition];
  if (std::abs(plan.x_ref->Value(0.0) - x0) > kWarnStartOffset) {
    PrintWarning(kCmd,
                 "the reference starts at " + Num(plan.x_ref->Value(0.0)) +
                     " m but the piston at initial.position = " + Num(x0) +
                     " m: the run starts with a step");
  }
  RigLog log;
  const RigSummary summary =
      EmulateRig(plan.truth, *plan.x_ref, plan.force.get(), o.rig, &log);
  if (!summary.ok())
    return RunFailed(kCmd, summary.BriefReport() + "; no log written");
  WarnAboutRun(summary);

  std::string csv;
  RunStage(kCmd, kExitBadInput, [&] { csv = FormatRigLog(log, plan.format); });
  RunStage(kCmd, kExitRunFailed, [&] {
    const nlohmann::ordered_json meta = Sidecar(o, plan, summary, csv);
    WriteFileAtomically(o.out, csv);
    WriteFileAtomically(o.out + ".meta.json", meta.dump(2) + "\n");
  });
  if (!o.quiet) PrintToStderr(summary.BriefReport() + "\n");
  return kExitOk;
}

}  // namespace

Command GenerateCommand() {
  return MakeCommand<GenerateOptions>(
      kCmd, RunGenerate,
      "Emulate a test rig: run the drive with the --params (truth) "
      "parameters in a proportional position loop u = kp (x_ref - x_p), "
      "sampled with zero-order hold and clamped to spool.max_voltage, "
      "following the reference --excitation; log u (the applied voltage), "
      "x_p, p1, p2 through the sensor model (bias, Gaussian noise, "
      "quantisation, ADC range, dropped rows), and write the log CSV plus "
      "OUT.meta.json (command, truth file SHA-256, seed, sensor settings). "
      "The same command and seed give the same bytes.",

      ExitCodesHelp("the emulated run failed (an end stop, a solver "
                    "failure); no log written") +
          "\nThe log has the columns t,u,x_p,p1,p2 (then the --extra ones) in "
          "SI "
          "units\n(s, V, m, Pa, Pa; x_s m, v_p m/s, x_ref m, force N, p_s Pa) "
          "unless "
          "--column says\notherwise, one row per logger sample; numbers carry "
          "as "
          "few digits as their\nquantisation allows. The controller runs at "
          "--controller-rate; the logger takes\nevery (controller-rate / "
          "rate)-th "
          "sample; u is the voltage applied from that\nsample on. Noise: each "
          "channel has its own random stream derived from --seed.\n\nReference "
          "signals (--excitation, in m; --force, in N):\n" +
          SignalSpecHelp(),
      [](CLI::App* sub, GenerateOptions* o) {
        AddParamsOptions(sub, &o->params, &o->overrides,
                         "Truth parameter file");
        sub->add_option(
               "--excitation", o->excitation,
               "Position reference x_ref [m], a signal spec or a sequence "
               "(see below); it must stay within [margin, stroke - "
               "margin]; hold segments close the valve")
            ->required();
        sub->add_option(
            "--force", o->force,
            "Load force [N] over time, a signal spec (e.g. steps:...); "
            "default: the constant load.force");
        sub->add_option("--duration", o->duration,
                        "Run length [s]; default: the excitation's length when "
                        "every segment has 'for SECONDS'");
        sub->add_option("--out", o->out,
                        "Output log (CSV); the sidecar is OUT.meta.json")
            ->required();
        AddDefaultedOption(
            sub, "--kp", &o->rig.kp,
            "Proportional gain [V/m]; the default is well damped from "
            "20 to 125 kg (see README)");
        AddDefaultedOption(sub, "--ki", &o->rig.ki, "Integral gain [V/(m s)]");
        AddDefaultedOption(sub, "--kd", &o->rig.kd,
                           "Derivative gain on the piston velocity [V s/m]");
        AddDefaultedOption(
            sub, "--controller-rate", &o->rig.controller_rate,
            "Controller sample rate [Hz], a whole multiple of --rate");
        AddDefaultedOption(
            sub, "--u-resolution", &o->rig.u_resolution,
            "Resolution of the rig's analog output [V]; the controller "
            "output is rounded to it; 0: none");
        AddDefaultedOption(
            sub, "--feedback", &o->feedback,
            "Position the controller sees: 'true' (the true state) or "
            "'measured' (the logged x_p reading, noise included)")
            ->check(CLI::IsMember({"true", "measured"}));
        AddDefaultedOption(sub, "--margin", &o->rig.margin,
                           "Distance the reference keeps from both ends of the "
                           "stroke [m]");
        sub->add_flag("--allow-end-stops", o->rig.allow_end_stops,
                      "Let the piston touch an end stop (the model's stiff "
                      "contact) instead of failing the run");
        AddRtolOption(
            sub, &o->rig.simulator.rtol, "the emulated plant",
            "far below the simulator's 1e-6: the log stands for a real "
            "rig, so its integration error must be far below the "
            "sensor noise");
        std::string atol;
        for (const double a : o->rig.simulator.atol) {
          atol += (atol.empty() ? "" : ", ") + Num(a);
        }
        AddDefaultedOption(sub, "--atol-scale", &o->atol_scale,
                           "Factor on the plant's absolute tolerances (" +
                               atol +
                               " for x_p, v_p, p1, p2, x_s, v_s in SI units)")
            ->check(PositiveNumber());
        AddDefaultedOption(sub, "--rate", &o->rig.sensor.sample_rate,
                           "Logger sample rate [Hz]");
        AddDefaultedOption(sub, "--seed", &o->seed,
                           "Seed of the sensor noise and the dropped rows");
        for (const SensorFlag& f : kSensorFlags) {
          sub->add_option(f.flag, o->*f.texts, f.help);
        }
        sub->add_option("--range", o->range,
                        "Converter range of a sensor channel, CHANNEL=MIN:MAX; "
                        "readings are clipped to it (repeatable); defaults: "
                        "p1=p2=p_s=0:25e6 Pa, the others unbounded");
        AddDefaultedOption(
            sub, "--drop", &o->rig.sensor.drop_probability,
            "Probability that a row is missing from the log [-]");
        sub->add_option(
               "--extra", o->extra,
               "Also log these channels: x_s, v_p, x_ref, force, p_s "
               "(the supply pressure at the valve, the sag state of "
               "supply.sag_resistance > 0; comma-separated or repeated)")
            ->delimiter(',');
        sub->add_option(
            "--column", o->columns,
            "Name and unit of a written channel, CHANNEL=COLUMN[:UNIT] "
            "as the log reader's --column takes it (repeatable), e.g. "
            "x_p=pos_mm:mm; default: the channel name in SI");
        AddDefaultedOption(sub, "--separator", &o->separator,
                           "Field separator: ',', ';' or 'tab'");
        sub->add_flag("--decimal-comma", o->decimal_comma,
                      "Write 1,5 for 1.5 (with --separator ';' or 'tab')");
        sub->add_option(
            "--comment", o->comments,
            "A '#' comment line at the top of the log (repeatable)");
        AddQuietOption(sub, &o->quiet, "No summary line on stderr");
      });
}

}  // namespace hsd::app
