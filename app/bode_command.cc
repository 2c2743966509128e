// hsd bode: frequency responses of the drive linearised at an operating
// point, of its closed loop with a gains file (linearising or PID), and
// Welch's estimate from a log (hsd/controller/frequency_response.h).
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_common.h"
#include "commands.h"
#include "hsd/controller/frequency_response.h"
#include "hsd/controller/gains_file.h"
#include "hsd/model/log.h"
#include "plot_script.h"

namespace hsd::app {
namespace {

constexpr const char* kCmd = "bode";

struct BodeCliOptions {
  std::vector<std::string> params;
  OperatingPoint point;
  std::string gains;
  std::string controller = std::string(LinearizingFamily().name);
  std::string data;
  LogFormatCli format;
  int segment = 1024;
  double f_min = 0.5;
  double f_max = 200;
  int points = 200;
  std::string out;
  std::string data_out;
  std::string plot;
};

std::string G(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// Magnitude [dB] and phase [deg] columns of h along the grid, the phase
// unwrapped from its first point.
void AppendColumns(const std::vector<std::complex<double>>& h,
                   std::vector<std::string>* rows) {
  double previous = 0;
  for (std::size_t k = 0; k < h.size(); ++k) {
    double phase = std::arg(h[k]) * 180 / std::numbers::pi;
    if (k > 0) phase -= 360 * std::round((phase - previous) / 360);
    previous = phase;
    (*rows)[k] += "," + G(20 * std::log10(std::abs(h[k]))) + "," + G(phase);
  }
}

int RunBode(const BodeCliOptions& c) {
  std::vector<Parameters> sets;
  std::vector<std::string> labels;
  GainSet gains;
  Log log;
  RunStage(kCmd, kExitBadInput, [&] {
    OutputPlan plan;
    for (const std::string& p : c.params) plan.Input("--params", p);
    plan.Input("--gains", c.gains);
    plan.Input("--data", c.data);
    plan.Output("--out", c.out);
    plan.Output("--data-out", c.data_out);
    plan.Output("--plot", c.plot);
    plan.Check();
    if (c.params.empty()) {
      sets.push_back(Parameters());
      labels.push_back("built-in nominal");
    }
    for (const std::string& p : c.params) {
      sets.push_back(LoadParameters(p, {}));
      labels.push_back(p);
    }
    if (!c.gains.empty()) {
      gains = LoadGainsFile(c.gains, FindControllerFamily(c.controller));
    }
    if (!c.data.empty()) {
      LogReadOptions o = MakeLogReadOptions(c.format);
      o.required_channels = {Channel::kT, Channel::kU, Channel::kXp};
      log = ReadLog(c.data, o);
    }
    if (c.data_out.empty() != c.data.empty()) {
      throw InputError("--data and --data-out go together");
    }
    if (!c.plot.empty() && c.out.empty()) {
      throw InputError("--plot draws the files it is given: give --out");
    }
  });
  std::vector<double> f;
  std::vector<LinearizedDrive> drives;
  std::vector<LinearizedLoop> loops;
  SpectralEstimate estimate;
  RunStage(kCmd, kExitBadInput, [&] {
    f = LogFrequencies(c.f_min, c.f_max, c.points);
    for (const Parameters& p : sets) {
      drives.push_back(LinearizeDrive(p, c.point));
      if (!c.gains.empty())
        loops.push_back(LinearizeLoop(drives.back(), gains));
    }
    if (!c.data.empty()) {
      estimate = EstimateResponse(log.get(Channel::kT), log.get(Channel::kU),
                                  log.get(Channel::kXp), c.segment);
    }
  });

  std::string head = "f_hz";
  std::vector<std::string> rows(f.size());
  for (std::size_t k = 0; k < f.size(); ++k) rows[k] = G(f[k]);
  for (std::size_t i = 0; i < drives.size(); ++i) {
    const LinearizedDrive& d = drives[i];
    const std::string n = std::to_string(i + 1);
    std::printf(
        "set %s (%s): x_p %.4g m, m_p %.4g kg: hydraulic natural frequency "
        "%.4g rad/s (%.4g Hz), damping %.3g; docs/model.md section 3.2 "
        "sqrt(E_ol (A1^2/V1 + A2^2/V2) / m_p) = %.4g rad/s\n",
        n.c_str(), labels[i].c_str(), d.x[kXp], d.params[Param::kLoadMass],
        d.natural_frequency, d.natural_frequency / (2 * std::numbers::pi),
        d.damping, d.formula_natural_frequency);
    for (const auto& [name, state] :
         {std::pair{"x_p", int{kXp}}, {"p1", int{kP1}}, {"p2", int{kP2}}}) {
      std::vector<std::complex<double>> h;
      for (double fk : f) h.push_back(OpenLoopResponse(d, state, fk));
      head += std::string(",") + name + "_mag_db_" + n + "," + name +
              "_phase_deg_" + n;
      AppendColumns(h, &rows);
    }
    if (!loops.empty()) {
      std::vector<std::complex<double>> t, s;
      double peak = 0;
      for (double fk : f) {
        const ClosedLoopPoint p = ClosedLoopResponse(loops[i], fk);
        t.push_back(p.t);
        s.push_back(p.s);
        peak = std::max(peak, std::abs(p.s));
      }
      head += ",T_mag_db_" + n + ",T_phase_deg_" + n + ",S_mag_db_" + n +
              ",S_phase_deg_" + n;
      AppendColumns(t, &rows);
      AppendColumns(s, &rows);
      std::printf(
          "set %s closed loop (%s): bandwidth %.4g Hz (-3 dB of x_ref to "
          "x_p), peak sensitivity %.3g (%.3g dB)\n",
          n.c_str(), c.gains.c_str(), Bandwidth(loops[i], c.f_min, c.f_max),
          peak, 20 * std::log10(peak));
    }
  }
  std::string text = head + "\n";
  for (const std::string& r : rows) text += r + "\n";
  WriteOutput(kCmd, c.out, text);
  if (c.data.empty()) return kExitOk;

  // The estimate with each set's model response at its frequencies.
  std::string dhead = "f_hz,coherence";
  std::vector<std::string> drows(estimate.f.size());
  for (std::size_t k = 0; k < estimate.f.size(); ++k) {
    drows[k] = G(estimate.f[k]) + "," + G(estimate.coherence[k]);
  }
  dhead += ",data_mag_db,data_phase_deg";
  AppendColumns(estimate.h, &drows);
  for (std::size_t i = 0; i < drives.size(); ++i) {
    std::vector<std::complex<double>> h;
    for (double fk : estimate.f)
      h.push_back(OpenLoopResponse(drives[i], kXp, fk));
    const std::string n = std::to_string(i + 1);
    dhead += ",x_p_mag_db_" + n + ",x_p_phase_deg_" + n;
    AppendColumns(h, &drows);
  }
  std::string dtext = dhead + "\n";
  for (const std::string& r : drows) dtext += r + "\n";
  WriteOutput(kCmd, c.data_out, dtext);
  return kExitOk;
}

// --plot: tools/plot.py bode on the written files, as hsd calibrate runs
// it, each set labelled with its file.
int DrawBode(const BodeCliOptions& c) {
  RunStage(kCmd, kExitRunFailed, [&] {
    std::vector<std::string> args = {c.out, c.plot};
    if (!c.data_out.empty()) {
      args.push_back("--data");
      args.push_back(c.data_out);
    }
    for (const std::string& p : c.params) {
      args.push_back("--label");
      args.push_back(p);
    }
    RunPlotScript("bode", args);
  });
  return kExitOk;
}

int RunBodeAndDraw(const BodeCliOptions& c) {
  const int code = RunBode(c);
  if (code != kExitOk || c.plot.empty()) return code;
  return DrawBode(c);
}

}  // namespace

Command BodeCommand() {
  return MakeCommand<BodeCliOptions>(
      kCmd, RunBodeAndDraw,
      "Frequency responses of the drive linearised at rest at an operating "
      "point (u to x_p, p1, p2; the hydraulic natural frequency and damping "
      "printed), of the closed loop with --gains of the linearising or the "
      "PID controller (x_ref to x_p, the "
      "sensitivity, the -3 dB bandwidth), and with --data Welch's estimate "
      "of the log's u to x_p with its coherence beside each set's model. "
      "--plot (or tools/plot.py bode) draws them.",
      ExitCodesHelp("an output could not be written"),
      [](CLI::App* sub, BodeCliOptions* o) {
        AddInputFileOption(
            sub, "--params", &o->params,
            "Parameter file (TOML); repeat for several sets, e.g. "
            "nominal and calibrated; default: the built-in set");
        sub->add_option("--position", o->point.position,
                        "Piston position of the operating point [m]; default "
                        "initial.position");
        sub->add_option("--mass", o->point.mass,
                        "Moving mass [kg]; default load.mass")
            ->check(PositiveNumber());
        AddInputFileOption(sub, "--gains", &o->gains,
                           "Gains file of --controller, for the closed loop");
        sub->add_option(
               "--controller", o->controller,
               "Controller family of --gains: " + ControllerFamilyNames())
            ->capture_default_str();
        AddInputFileOption(
            sub, "--data", &o->data,
            "Log (CSV) with t, u, x_p for the spectral estimate");
        AddLogFormatOptions(sub, &o->format, "--data");
        AddDefaultedOption(sub, "--segment", &o->segment,
                           "Samples per Welch segment of the estimate")
            ->check(WholeNumberIn(8, 1 << 20));
        AddDefaultedOption(sub, "--f-min", &o->f_min, "Lowest frequency [Hz]")
            ->check(PositiveNumber());
        AddDefaultedOption(sub, "--f-max", &o->f_max, "Highest frequency [Hz]")
            ->check(PositiveNumber());
        AddDefaultedOption(sub, "--points", &o->points,
                           "Frequencies, log-spaced")
            ->check(WholeNumberIn(2, 100000));
        sub->add_option(
            "--out", o->out,
            "Model responses (CSV): f_hz, then per set i "
            "x_p_mag_db_i, x_p_phase_deg_i, p1_..., p2_... [dB of SI "
            "per V], with --gains T_... and S_...");
        sub->add_option("--data-out", o->data_out,
                        "With --data: the estimate (CSV) f_hz, coherence, "
                        "data_mag_db, data_phase_deg, then each set's x_p_...");
        sub->add_option("--plot", o->plot,
                        "Picture (PNG) of --out and --data-out, drawn by "
                        "tools/plot.py bode with matplotlib (HSD_PYTHON, "
                        "HSD_PLOT_SCRIPT as for hsd calibrate)");
      });
}

}  // namespace hsd::app
