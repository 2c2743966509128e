// hsd generate's sidecar, OUT.meta.json: the command as typed, the log's
// hash and layout, the truth file's hashes, the controller, the sensor
// model and the run's summary.
#include <algorithm>
#include <fstream>
#include <iterator>
#include <string>

#include "cli_common.h"
#include "generate_internal.h"
#include "hsd/model/file_hash.h"
#include "hsd/model/internal/text.h"
#include "hsd/model/param_file.h"

namespace hsd::app::generate {
namespace {

// The command as typed, for the sidecar: argv from /proc/self/cmdline with
// the program shown as "hsd" (the build folder is not part of how a log was
// made), each argument quoted for a POSIX shell when it needs to be.
std::string CommandLine() {
  const std::string raw =
      internal::ReadFileText("/proc/self/cmdline", "command line");
  std::vector<std::string> args;
  std::string current;
  for (char c : raw) {
    if (c == '\0') {
      args.push_back(current);
      current.clear();
    } else {
      current += c;
    }
  }
  if (args.empty()) return "hsd generate";
  args[0] = "hsd";
  std::string out;
  for (const std::string& a : args) {
    if (!out.empty()) out += ' ';
    const bool plain =
        !a.empty() && a.find_first_not_of(
                          "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVW"
                          "XYZ0123456789_@%+=:,./-") == std::string::npos;
    if (plain) {
      out += a;
      continue;
    }
    out += '\'';
    for (char c : a) {
      if (c == '\'') {
        out += "'\\''";
      } else {
        out += c;
      }
    }
    out += '\'';
  }
  return out;
}

nlohmann::ordered_json ChannelJson(const SensorChannel& c) {
  nlohmann::ordered_json j = {
      {"noise_std", c.noise_std},
      {"quantum", c.quantum},
      {"bias", c.bias},
      // JSON has no infinity: an open end of the range is null.
      {"min", std::isfinite(c.min) ? nlohmann::ordered_json(c.min) : nullptr},
      {"max", std::isfinite(c.max) ? nlohmann::ordered_json(c.max) : nullptr},
  };
  // Written only when set, so that the sidecars of logs without one keep
  // their bytes.
  if (c.gain != 0) j["gain"] = c.gain;
  return j;
}

// The sidecar's "log" block: the CSV's hash, size and layout.
nlohmann::ordered_json LogJson(const std::string& csv,
                               const RigLogFormat& format,
                               const RigSummary& summary) {
  nlohmann::ordered_json jlog;
  jlog["sha256"] = Sha256Hex(csv);
  jlog["rows"] = summary.rows;
  jlog["dropped_rows"] = summary.dropped_rows;
  jlog["separator"] = std::string(1, format.separator);
  jlog["decimal_comma"] = format.decimal_comma;
  nlohmann::ordered_json cols = nlohmann::ordered_json::array();
  for (Channel c : format.channels) {
    nlohmann::ordered_json col;
    col["channel"] = std::string(Spec(c).name);
    col["column"] = format.columns.column(c);
    col["unit"] = std::string(format.columns.unit(c).name);
    cols.push_back(col);
  }
  jlog["columns"] = cols;
  return jlog;
}

// The sidecar's "truth" block; throws when the parameter file cannot be
// hashed.
nlohmann::ordered_json TruthJson(const GenerateOptions& o,
                                 const Parameters& truth) {
  nlohmann::ordered_json j = {
      {"file", o.params.empty() ? nlohmann::ordered_json(nullptr)
                                : nlohmann::ordered_json(o.params)},
      {"sha256", o.params.empty()
                     ? nlohmann::ordered_json(nullptr)
                     : nlohmann::ordered_json(Sha256File(o.params))},
      {"overrides", o.overrides},
      // The parameters actually used, overrides applied, as the canonical file
      // text FormatParameterToml writes.
      {"effective_sha256", Sha256Hex(FormatParameterToml(truth))},
  };
  // The real-rig extensions the plant has (docs/model.md section 8), only
  // when it has any, so a plain plant's sidecar stays as it was.
  nlohmann::ordered_json extensions = nlohmann::ordered_json::object();
  for (const Param p : kExtensionParams) {
    if (truth[p] != Spec(p).nominal) extensions[Spec(p).key] = truth[p];
  }
  if (!extensions.empty()) j["extensions"] = extensions;
  return j;
}

nlohmann::ordered_json ControllerJson(const GenerateOptions& o,
                                      const Parameters& truth) {
  return {
      {"law", "u = kp (x_ref - x_p) + ki integral - kd v_p, zero-order hold"},
      {"kp", o.rig.kp},
      {"ki", o.rig.ki},
      {"kd", o.rig.kd},
      {"rate", o.rig.controller_rate},
      {"u_resolution", o.rig.u_resolution},
      {"u_max", truth[Param::kMaxVoltage]},
      {"feedback", o.feedback},
      {"margin", o.rig.margin},
  };
}

nlohmann::ordered_json SensorJson(const SensorOptions& sensor,
                                  const RigLogFormat& format) {
  nlohmann::ordered_json jsensor;
  jsensor["seed"] = sensor.seed;
  jsensor["sample_rate"] = sensor.sample_rate;
  jsensor["drop_probability"] = sensor.drop_probability;
  jsensor["noise"] = "Gaussian, Box-Muller over std::mt19937_64";
  nlohmann::ordered_json jchannels;
  for (const ChannelSpec& spec : ChannelTable()) {
    // The supply pressure's sensor is described only when it is logged.
    const bool written =
        spec.id != Channel::kPs ||
        std::find(format.channels.begin(), format.channels.end(), spec.id) !=
            format.channels.end();
    if (SensorOptions::HasSensor(spec.id) && written) {
      jchannels[std::string(spec.name)] = ChannelJson(sensor.channel(spec.id));
    }
  }
  jsensor["channels"] = jchannels;
  return jsensor;
}

nlohmann::ordered_json SummaryJson(const RigSummary& summary,
                                   const SimulatorOptions& simulator) {
  return {
      {"status", ToString(summary.status)},
      {"controller_samples", summary.controller_samples},
      {"saturated_fraction", summary.saturated_fraction},
      {"hold_fraction", summary.hold_fraction},
      {"pressure_outside_fraction", summary.pressure_outside_fraction},
      {"end_stop_contact", summary.end_stop_contact},
      {"rtol", simulator.rtol},
      {"atol", simulator.atol},
  };
}

}  // namespace

// OUT.meta.json: how the log was made. Throws like TruthJson.
nlohmann::ordered_json Sidecar(const GenerateOptions& o,
                               const GeneratePlan& plan,
                               const RigSummary& summary,
                               const std::string& csv) {
  nlohmann::ordered_json meta;
  meta["generator"] = "hsd generate";
  meta["hsd_version"] = HSD_VERSION;
  meta["command"] = CommandLine();
  meta["log"] = LogJson(csv, plan.format, summary);
  meta["truth"] = TruthJson(o, plan.truth);
  meta["excitation"] = o.excitation;
  meta["force"] = o.force.empty() ? nlohmann::ordered_json(nullptr)
                                  : nlohmann::ordered_json(o.force);
  meta["duration"] = o.rig.duration;
  meta["controller"] = ControllerJson(o, plan.truth);
  meta["sensor"] = SensorJson(o.rig.sensor, plan.format);
  meta["summary"] = SummaryJson(summary, o.rig.simulator);
  return meta;
}

}  // namespace hsd::app::generate
