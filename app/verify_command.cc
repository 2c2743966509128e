// hsd verify: the linearising controller, built on a model parameter set,
// in closed loop with a plant parameter set; step-response and whole-run
// figures, one column per gains file (side by side).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_common.h"
#include "commands.h"
#include "figures_json.h"
#include "hsd/controller/gains_file.h"
#include "hsd/controller/linearizing_controller.h"
#include "hsd/controller/requirements.h"
#include "hsd/controller/verification.h"
#include "hsd/model/atomic_file.h"
#include "hsd/model/file_hash.h"
#include "hsd/model/param_file.h"
#include "hsd/model/signal_spec.h"

namespace hsd::app {
namespace {

constexpr const char* kCmd = "verify";

struct VerifyOptions {
  std::string plant;
  std::vector<std::string> models;
  std::vector<std::string> gains;
  std::vector<std::string> references;
  std::vector<double> masses;
  std::string requirements;
  double duration = 0;  // 0: the requirements' duration, or 1 s
  double rtol = SimulatorOptions().rtol;
  std::string out;
  std::string report;
  bool allow_unstable = false;
  bool quiet = false;
};

// One controller: a gains file (or the model's own controller.* keys) and
// the model it linearises with.
struct Column {
  std::string label;       // "[1]"
  std::string gains_file;  // "" for the model's keys
  std::string model_file;  // "" for the plant file
  Parameters model;
  LinearizingGains gains;
};

std::string Row(const std::string& label,
                const std::vector<std::string>& cells) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "  %-30s", label.c_str());
  std::string line = buf;
  for (const std::string& c : cells) {
    std::snprintf(buf, sizeof buf, " %16s", c.c_str());
    line += buf;
  }
  return line + "\n";
}

// traces.csv -> traces.g1.m20.r1.csv, naming only the dimensions that vary.
std::string TracePath(const std::string& out, std::size_t gi, std::size_t ng,
                      double mass, std::size_t nm, std::size_t ri,
                      std::size_t nr) {
  if (ng == 1 && nm == 1 && nr == 1) return out;
  std::filesystem::path p(out);
  std::string tag;
  if (ng > 1) tag += ".g" + std::to_string(gi + 1);
  if (nm > 1) tag += ".m" + FormatNumber(mass);
  if (nr > 1) tag += ".r" + std::to_string(ri + 1);
  return (p.parent_path() / (p.stem().string() + tag + p.extension().string()))
      .string();
}

int RunVerify(const VerifyOptions& o) {
  Parameters plant;
  std::vector<Column> columns;
  Requirements requirements;
  bool have_requirements = false;
  std::vector<std::string> references;
  std::vector<std::unique_ptr<SpecSignal>> signals;
  std::vector<double> masses;
  double duration = 1.0;
  SimulatorOptions sim;
  sim.rtol = o.rtol;
  try {
    OutputPlan plan;
    plan.Input("--plant", o.plant);
    for (const std::string& m : o.models) plan.Input("--model", m);
    for (const std::string& g : o.gains) plan.Input("--gains", g);
    plan.Input("--requirements", o.requirements);
    plan.Output("--out", o.out);
    plan.Output("--report", o.report);
    plan.Check();
    plant = LoadParameters(o.plant, {});
    if (!o.requirements.empty()) {
      requirements = LoadRequirementsFile(o.requirements);
      have_requirements = true;
      duration = requirements.duration;
    }
    if (o.duration > 0) duration = o.duration;
    if (!(duration > 0) || !std::isfinite(duration)) {
      throw std::invalid_argument("--duration must be a positive number of s");
    }
    if (o.models.size() > 1 && o.models.size() != o.gains.size()) {
      throw std::invalid_argument(
          "give --model once or once per --gains (" +
          std::to_string(o.gains.size()) + " --gains, " +
          std::to_string(o.models.size()) + " --model)");
    }
    const std::size_t n = std::max<std::size_t>(1, o.gains.size());
    for (std::size_t i = 0; i < n; ++i) {
      Column c;
      c.label = "[" + std::to_string(i + 1) + "]";
      c.model_file = o.models.empty()       ? ""
                     : o.models.size() == 1 ? o.models[0]
                                            : o.models[i];
      c.model = c.model_file.empty() ? plant : LoadParameters(c.model_file, {});
      if (o.gains.empty()) {
        c.gains = LinearizingGains::FromParameters(c.model);
      } else {
        c.gains_file = o.gains[i];
        GainsFileInfo info;
        c.gains = LoadGainsFile(c.gains_file, &info);
        const std::string model_path =
            c.model_file.empty() ? o.plant : c.model_file;
        if (!info.model_sha256.empty() && !model_path.empty() &&
            Sha256File(model_path) != info.model_sha256) {
          PrintWarning(kCmd, c.gains_file +
                                 " was tuned on a model file with "
                                 "another SHA-256 than " +
                                 model_path);
        }
      }
      std::string why;
      if (!IsHurwitz(c.gains, &why)) {
        const std::string what =
            (c.gains_file.empty() ? "the model's controller gains"
                                  : "gains file '" + c.gains_file + "'") +
            ": the linear closed loop is not Hurwitz (" + why + ")";
        if (!o.allow_unstable) {
          throw std::invalid_argument(
              what + "; pass --allow-unstable to simulate it anyway");
        }
        PrintWarning(kCmd, what + "; simulating it anyway");
      }
      columns.push_back(std::move(c));
    }
    masses = o.masses;
    if (masses.empty()) {
      masses = have_requirements ? DesignMasses(requirements, plant)
                                 : std::vector<double>{plant[Param::kLoadMass]};
    }
    for (const double m : masses) {
      if (!(m > 0) || !std::isfinite(m)) {
        throw std::invalid_argument("--mass must be a positive number of kg");
      }
    }
    references = o.references;
    if (references.empty()) {
      references = have_requirements ? ReferenceSet(requirements, plant)
                                     : DefaultReferences(plant, duration);
    }
    SignalContext context;
    context.duration = duration;
    for (const std::string& r : references) {
      signals.push_back(ParseSignalSpec(r, context));
      if (!signals.back()->holds().empty()) {
        throw std::invalid_argument(
            "--reference '" + r +
            "' has a hold segment; holds close the valve for rig logs "
            "(hsd generate), the controller under test tracks every "
            "reference");
      }
      const double lo = signals.back()->Min(), hi = signals.back()->Max();
      if (lo < 0 || hi > plant[Param::kStroke]) {
        throw std::invalid_argument(
            "--reference '" + r + "' leaves the stroke [0, " +
            FormatNumber(plant[Param::kStroke]) + "] m of the plant");
      }
    }
    std::string error;
    if (!sim.IsValid(&error)) throw std::invalid_argument(error);
  } catch (const std::exception& e) {
    PrintError(kCmd, e.what());
    return kExitBadInput;
  }

  // Every (column, mass, reference) run, in that order.
  const std::size_t nc = columns.size(), nm = masses.size(),
                    nr = references.size();
  std::vector<VerificationRun> runs(nc * nm * nr);
  auto at = [&](std::size_t c, std::size_t m, std::size_t r) -> auto& {
    return runs[(c * nm + m) * nr + r];
  };
  bool failed = false;
  VerificationOptions vo;
  vo.duration = duration;
  vo.simulator = sim;
  for (std::size_t c = 0; c < nc; ++c) {
    for (std::size_t m = 0; m < nm; ++m) {
      Parameters p = plant;
      p.Set(Param::kLoadMass, masses[m]);
      for (std::size_t r = 0; r < nr; ++r) {
        VerificationRun& run = at(c, m, r);
        try {
          run = RunVerification(p, columns[c].model, columns[c].gains,
                                *signals[r], vo);
        } catch (const std::exception& e) {
          PrintError(kCmd, e.what());
          return ExitCodeFor(e);
        }
        if (!run.simulation.ok()) {
          failed = true;
          PrintError(kCmd, columns[c].label + " mass " +
                               FormatNumber(masses[m]) + " kg, reference " +
                               std::to_string(r + 1) + ": " +
                               run.simulation.message);
        } else if (run.simulation.end_stop_contact) {
          PrintWarning(kCmd,
                       columns[c].label + " mass " + FormatNumber(masses[m]) +
                           " kg: the piston reached an end stop at t = " +
                           Figure(run.simulation.first_contact_time) + " s");
        }
      }
    }
  }

  std::ostringstream os;
  os << "plant: " << (o.plant.empty() ? "nominal" : o.plant) << "\n";
  for (const Column& c : columns) {
    os << c.label << " gains "
       << (c.gains_file.empty() ? "(the model's controller.* keys)"
                                : c.gains_file)
       << ", model "
       << (c.model_file.empty() ? "(the plant file)" : c.model_file) << ": a0 "
       << Figure(c.gains.a0) << ", a1 " << Figure(c.gains.a1) << ", a2 "
       << Figure(c.gains.a2) << ", k_s " << Figure(c.gains.k_s) << ", k_i "
       << Figure(c.gains.k_i) << ", T_s " << Figure(c.gains.sample_time)
       << " s\n";
  }
  bool missed = false;
  std::vector<std::string> header;
  for (const Column& c : columns) header.push_back(c.label);
  for (std::size_t m = 0; m < nm; ++m) {
    for (std::size_t r = 0; r < nr; ++r) {
      os << "\nmass " << FormatNumber(masses[m]) << " kg, reference "
         << references[r] << " over " << FormatNumber(duration) << " s\n";
      os << Row("", header);
      const auto& steps0 = at(0, m, r).figures.steps;
      for (std::size_t s = 0; s < steps0.size(); ++s) {
        const ReferenceStep& st = steps0[s].step;
        os << "  step " << s + 1 << " at " << FormatNumber(st.time)
           << " s: " << FormatNumber(st.from) << " -> " << FormatNumber(st.to)
           << " m\n";
        auto cells = [&](auto field) {
          std::vector<std::string> v;
          for (std::size_t c = 0; c < nc; ++c) {
            const auto& steps = at(c, m, r).figures.steps;
            v.push_back(s < steps.size() ? Figure(field(steps[s])) : "n/a");
          }
          return v;
        };
        os << Row("  rise time 10-90 % [s]",
                  cells([](const StepMetrics& x) { return x.rise_time; }));
        os << Row("  settling time 2 % [s]",
                  cells([](const StepMetrics& x) { return x.settling_time; }));
        os << Row("  overshoot [%]",
                  cells([](const StepMetrics& x) { return x.overshoot; }));
        os << Row("  steady-state error [m]", cells([](const StepMetrics& x) {
                    return x.steady_state_error;
                  }));
      }
      auto run_cells = [&](auto field) {
        std::vector<std::string> v;
        for (std::size_t c = 0; c < nc; ++c) {
          v.push_back(Figure(field(at(c, m, r).figures.run)));
        }
        return v;
      };
      os << "  whole run\n";
      os << Row("  ITAE [m s^2]",
                run_cells([](const RunMetrics& x) { return x.itae; }));
      os << Row("  RMS tracking error [m]",
                run_cells([](const RunMetrics& x) { return x.rms_error; }));
      os << Row("  peak |u| [V]",
                run_cells([](const RunMetrics& x) { return x.peak_u; }));
      os << Row("  saturated fraction [-]", run_cells([](const RunMetrics& x) {
                  return x.saturated_fraction;
                }));
    }
    if (have_requirements) {
      os << "\nmass " << FormatNumber(masses[m]) << " kg: requirements of "
         << o.requirements << "\n";
      for (std::size_t c = 0; c < nc; ++c) {
        const std::span<const VerificationRun> mine(&at(c, m, 0), nr);
        const auto v = Violations(requirements, SummarizeRuns(masses[m], mine));
        os << "  " << columns[c].label << " ";
        if (v.empty()) {
          os << "met\n";
        } else {
          missed = true;
          os << "MISSED:";
          for (std::size_t i = 0; i < v.size(); ++i) {
            os << (i > 0 ? ";" : "") << " " << v[i];
          }
          os << "\n";
        }
      }
    }
  }
  std::cout << os.str();

  try {
    if (!o.out.empty()) {
      for (std::size_t c = 0; c < nc; ++c) {
        for (std::size_t m = 0; m < nm; ++m) {
          for (std::size_t r = 0; r < nr; ++r) {
            const std::string path =
                TracePath(o.out, c, nc, masses[m], nm, r, nr);
            WriteFileAtomically(path,
                                FormatClosedLoopCsv(at(c, m, r).trajectory));
            if (!o.quiet) std::cerr << "hsd verify: wrote " << path << "\n";
          }
        }
      }
    }
    if (!o.report.empty()) {
      nlohmann::json j;
      j["plant"] = o.plant;
      j["duration"] = duration;
      j["references"] = references;
      j["masses"] = masses;
      j["columns"] = nlohmann::json::array();
      for (std::size_t c = 0; c < nc; ++c) {
        nlohmann::json col;
        col["gains_file"] = columns[c].gains_file;
        col["model_file"] = columns[c].model_file;
        col["gains"] = {{"a0", columns[c].gains.a0},
                        {"a1", columns[c].gains.a1},
                        {"a2", columns[c].gains.a2},
                        {"k_s", columns[c].gains.k_s},
                        {"k_i", columns[c].gains.k_i},
                        {"sample_time", columns[c].gains.sample_time},
                        {"g_min", columns[c].gains.g_min}};
        col["runs"] = nlohmann::json::array();
        for (std::size_t m = 0; m < nm; ++m) {
          for (std::size_t r = 0; r < nr; ++r) {
            nlohmann::json run = ClosedLoopFiguresJson(at(c, m, r).figures);
            run["mass"] = masses[m];
            run["reference"] = references[r];
            run["simulated"] = at(c, m, r).simulation.ok();
            col["runs"].push_back(run);
          }
        }
        j["columns"].push_back(col);
      }
      WriteFileAtomically(o.report, j.dump(2) + "\n");
    }
  } catch (const std::exception& e) {
    PrintError(kCmd, e.what());
    return kExitRunFailed;
  }
  if (failed) return kExitRunFailed;
  return missed ? kExitRunFailed : kExitOk;
}

}  // namespace

void AddVerifyCommand(CLI::App& app, Commands* commands) {
  auto o = std::make_shared<VerifyOptions>();
  CLI::App* sub = app.add_subcommand(
      "verify",
      "Run the linearising controller (MODEL.md section 4), built on --model, "
      "in closed loop with --plant, and report per reference step the rise "
      "time (10-90 %), settling time (2 % band), overshoot and steady-state "
      "error, and over the run ITAE, RMS tracking error, peak |u| and the "
      "saturated fraction. Repeat --gains (and --model) for side-by-side "
      "columns.");
  sub->add_option("--plant", o->plant, "Plant parameter file (TOML)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--model", o->models,
                  "Parameter file the controller linearises with: once for "
                  "every --gains, or once per --gains in the same order; "
                  "default: the plant file")
      ->check(CLI::ExistingFile);
  sub->add_option("--gains", o->gains,
                  "Gains file (hsd tune --out), repeatable: one column each; "
                  "default: the controller.* keys of the model file")
      ->check(CLI::ExistingFile);
  sub->add_option("--reference", o->references,
                  "Position reference x_ref [m], NAME[:key=value,...] "
                  "(repeatable); default: the --requirements reference set, "
                  "else a 50 mm step up from initial.position at t = 0 and "
                  "back down at half the run");
  sub->add_option("--mass", o->masses,
                  "Plant load.mass [kg] (repeatable); the controller keeps "
                  "its model's mass; default: the --requirements masses plus "
                  "the plant's, else the plant's");
  sub->add_option("--requirements", o->requirements,
                  "Requirements file (req.toml, see hsd tune): check every "
                  "column against it; exit code 1 when one is missed")
      ->check(CLI::ExistingFile);
  sub->add_option("--duration", o->duration,
                  "Run length [s]; default: the requirements' duration, or "
                  "1 s")
      ->check(NonNegativeNumber());
  AddRtolOption(sub, &o->rtol, "the closed loops",
                "the tolerance hsd tune scores designs at, so the figures "
                "verify what was tuned");
  sub->add_option("--out", o->out,
                  "Closed-loop traces (CSV: t,x_ref,u,x_p,v_p,a_p,p1,p2,x_s,"
                  "v_s,force, SI); with several runs one file each, named "
                  "FILE.g<k>.m<mass>.r<k>.csv for the dimensions that vary");
  sub->add_option("--report", o->report,
                  "All figures as JSON (inf and NaN written as null)");
  sub->add_flag("--allow-unstable", o->allow_unstable,
                "Simulate gains whose linear closed loop is not Hurwitz "
                "(otherwise an error, exit code 2) with a warning");
  AddQuietOption(sub, &o->quiet, "No file list on stderr");
  sub->footer(
      ExitCodesHelp("a run failed or a requirement was missed; gains that "
                    "are not Hurwitz without --allow-unstable are bad input "
                    "(2)") +
      "\n"
      "Identified against nominal gains on the true plant (one column each):\n"
      "  hsd tune --params datasets/nominal.toml --out nominal_gains.toml\n"
      "  hsd tune --params identified.toml --out identified_gains.toml\n"
      "  hsd verify --plant datasets/rig_a/truth.toml \\\n"
      "      --model identified.toml --gains identified_gains.toml \\\n"
      "      --model datasets/nominal.toml --gains nominal_gains.toml \\\n"
      "      --mass 20 --mass 100 --mass 125\n"
      "\nBuilt-in reference signals (--reference):\n" +
      SignalSpecHelp());
  commands->entries.emplace_back(sub, [o] { return RunVerify(*o); });
}

}  // namespace hsd::app
