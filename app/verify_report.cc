// hsd verify's reports: the printed figure tables, requirement and margin
// lines and the uncertainty summary, and the --report JSON.
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <span>
#include <sstream>

#include "cli_common.h"
#include "figures_json.h"
#include "hsd/controller/margins.h"
#include "hsd/model/atomic_file.h"
#include "hsd/model/param_file.h"
#include "verify_internal.h"

namespace hsd::app::verify {
namespace {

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

// "[1] gains FILE, model FILE: a0 0, a1 ..., T_s 0.001 s".
std::string GainsLine(const Column& c) {
  const GainSet& g = c.gains;
  const std::string start =
      "(" + std::string(g.family().start_description) + ")";
  return c.label + " gains " + (c.gains_file.empty() ? start : c.gains_file) +
         ", model " +
         (c.model_file.empty() ? "(the plant file)" : c.model_file) + ": " +
         SearchableGainsText(g, &Figure) + ", " +
         std::string(g.specs()[g.family().sample_time_gain].symbol) + " " +
         Figure(g.sample_time()) + " s\n";
}

// One table row: a figure of each column's run, "n/a" where it has none.
template <typename Cell>
std::string FigureRow(const std::string& label, std::size_t nc, Cell cell) {
  std::vector<std::string> cells;
  for (std::size_t c = 0; c < nc; ++c) cells.push_back(cell(c));
  return Row(label, cells);
}

// The rows of one reference step: label and cell.
struct StepRow {
  const char* label;
  std::string (*cell)(const StepMetrics&);
};

std::string LimitCycleCell(const StepMetrics& x) {
  return x.hold.limit_cycle ? Figure(x.hold.frequency) : "none";
}

// The step and whole-run rows of one (mass, reference), one cell per
// column.
std::string FigureTable(const VerifySetup& s, RunGrid& grid, std::size_t m,
                        std::size_t r) {
  static const StepRow kStepRows[] = {
      {"  rise time 10-90 % [s]",
       [](const StepMetrics& x) { return Figure(x.rise_time); }},
      {"  settling time 2 % [s]",
       [](const StepMetrics& x) { return Figure(x.settling_time); }},
      {"  overshoot [%]",
       [](const StepMetrics& x) { return Figure(x.overshoot); }},
      {"  steady-state error [m]",
       [](const StepMetrics& x) { return Figure(x.steady_state_error); }},
  };
  static const StepRow kHoldRows[] = {
      {"  peak-to-peak x_p [m]",
       [](const StepMetrics& x) { return Figure(x.hold.peak_to_peak); }},
      {"  sign changes of u",
       [](const StepMetrics& x) {
         return std::to_string(x.hold.sign_changes);
       }},
      {"  limit cycle [Hz]", &LimitCycleCell},
  };
  struct RunRow {
    const char* label;
    double RunMetrics::*field;
  };
  static const RunRow kRunRows[] = {
      {"  ITAE [m s^2]", &RunMetrics::itae},
      {"  RMS tracking error [m]", &RunMetrics::rms_error},
      {"  peak |u| [V]", &RunMetrics::peak_u},
      {"  saturated fraction [-]", &RunMetrics::saturated_fraction},
  };
  std::ostringstream os;
  std::vector<std::string> header;
  for (const Column& c : s.columns) header.push_back(c.label);
  os << "\nmass " << FormatNumber(s.masses[m]) << " kg, reference "
     << s.references[r] << " over " << FormatNumber(s.duration) << " s\n";
  os << Row("", header);
  const auto& steps0 = grid.at(0, m, r).figures.steps;
  for (std::size_t k = 0; k < steps0.size(); ++k) {
    const ReferenceStep& st = steps0[k].step;
    const HoldMetrics& h = steps0[k].hold;
    os << "  step " << k + 1 << " at " << FormatNumber(st.time)
       << " s: " << FormatNumber(st.from) << " -> " << FormatNumber(st.to)
       << " m\n";
    auto rows = [&](const auto& table) {
      for (const StepRow& row : table) {
        os << FigureRow(row.label, grid.nc, [&](std::size_t c) -> std::string {
          const auto& steps = grid.at(c, m, r).figures.steps;
          return k < steps.size() ? row.cell(steps[k]) : "n/a";
        });
      }
    };
    rows(kStepRows);
    os << "    end of the hold, " << Figure(h.start) << "-" << Figure(h.end)
       << " s\n";
    rows(kHoldRows);
  }
  os << "  whole run\n";
  for (const RunRow& row : kRunRows) {
    os << FigureRow(row.label, grid.nc, [&](std::size_t c) {
      return Figure(grid.at(c, m, r).figures.run.*row.field);
    });
  }
  return os.str();
}

// "  [1] met" or "  [1] MISSED: ..." per column at mass m; *missed is set
// when one is missed.
std::string RequirementLines(const VerifyOptions& o, const VerifySetup& s,
                             RunGrid& grid, std::size_t m, bool* missed) {
  std::ostringstream os;
  os << "\nmass " << FormatNumber(s.masses[m]) << " kg: requirements of "
     << o.requirements << "\n";
  for (std::size_t c = 0; c < grid.nc; ++c) {
    const std::span<const VerificationRun> mine(&grid.at(c, m, 0), grid.nr);
    DesignFigures f = SummarizeRuns(s.masses[m], mine);
    if (s.requirements.BoundsMargins()) {
      Parameters p = s.plant;
      p.Set(Param::kLoadMass, s.masses[m]);
      AddMargins(p, s.columns[c].model, s.columns[c].gains, &f);
    }
    const auto v = Violations(s.requirements, f);
    os << "  " << s.columns[c].label << " ";
    if (v.empty()) {
      os << "met\n";
    } else {
      *missed = true;
      os << "MISSED:";
      for (std::size_t i = 0; i < v.size(); ++i) {
        os << (i > 0 ? ";" : "") << " " << v[i];
      }
      os << "\n";
    }
  }
  return os.str();
}

}  // namespace

// The fraction of draws each column meets the requirements on, its bound
// and the costliest draw.
std::string DrawLines(const VerifyOptions& o, const VerifySetup& s,
                      const std::vector<DrawResult>& results) {
  if (results.empty()) return "";
  std::ostringstream os;
  os << "\nuncertainty: " << s.draws.size() << " draws of " << o.plant
     << " (seed " << o.draws.seed << ", confidence "
     << FormatNumber(o.draws.confidence) << "), requirements of "
     << (o.requirements.empty() ? std::string("(defaults)") : o.requirements)
     << "\n";
  for (std::size_t c = 0; c < results.size(); ++c) {
    const DesignEvaluation& e = results[c].evaluation;
    os << "  " << s.columns[c].label << " " << e.plants_meeting << " of "
       << e.plants << " draws meet every requirement ("
       << Figure(100.0 * e.plants_meeting / e.plants) << " %); "
       << FormatNumber(100 * kBoundConfidence) << " % lower confidence bound "
       << Figure(100.0 * results[c].lower_bound)
       << " % (Wilson score, one-sided)\n";
    os << "      costliest draw " << e.worst_plant + 1 << ": "
       << UncertainValuesText(s.uncertainty, s.draws[e.worst_plant]);
    const std::vector<DesignFigures>& w = e.worst_figures;
    std::vector<std::string> v;
    for (const DesignFigures& f : w) {
      for (const std::string& x : Violations(s.requirements, f)) {
        v.push_back(FormatNumber(f.mass) + " kg: " + x);
      }
    }
    os << (v.empty() ? "; meets the requirements" : "; MISSES");
    for (std::size_t i = 0; i < v.size(); ++i) {
      os << (i > 0 ? ";" : "") << " " << v[i];
    }
    os << "\n";
  }
  return os.str();
}

// --margins: per mass, each column's loop linearised at rest at the
// plant's initial.position.
std::string MarginLines(const VerifySetup& s) {
  std::ostringstream os;
  os << "\nmargins, the loop linearised at rest at "
     << FormatNumber(s.plant[Param::kInitialPosition])
     << " m (delay margin at the valve input, gain margin of the outer "
        "loop):\n";
  for (const double m : s.masses) {
    Parameters p = s.plant;
    p.Set(Param::kLoadMass, m);
    for (const Column& c : s.columns) {
      const LoopMargins g = ComputeMargins(p, c.model, c.gains);
      os << "  mass " << FormatNumber(m) << " kg " << c.label << ": ";
      if (!g.ok) {
        os << g.message << "\n";
        continue;
      }
      os << "delay margin " << Figure(g.delay_margin) << " s";
      if (std::isfinite(g.crossover)) {
        os << " (crossover " << Figure(g.crossover) << " rad/s, phase margin "
           << Figure(g.phase_margin) << " deg)";
      }
      os << ", gain margin " << Figure(g.gain_margin) << "\n";
    }
  }
  return os.str();
}

// The whole printed report; *missed tells whether a requirement was missed.
std::string FormatReport(const VerifyOptions& o, const VerifySetup& s,
                         RunGrid& grid, bool* missed) {
  std::string out = "plant: " + (o.plant.empty() ? "nominal" : o.plant) + "\n";
  for (const Column& c : s.columns) out += GainsLine(c);
  *missed = false;
  for (std::size_t m = 0; m < grid.nm; ++m) {
    for (std::size_t r = 0; r < grid.nr; ++r) out += FigureTable(s, grid, m, r);
    if (s.have_requirements) out += RequirementLines(o, s, grid, m, missed);
  }
  return out;
}

void WriteJsonReport(const VerifyOptions& o, const VerifySetup& s,
                     RunGrid& grid, const std::vector<DrawResult>& draws) {
  nlohmann::json j;
  j["plant"] = o.plant;
  j["duration"] = s.duration;
  j["references"] = s.references;
  j["masses"] = s.masses;
  j["columns"] = nlohmann::json::array();
  for (std::size_t c = 0; c < grid.nc; ++c) {
    nlohmann::json col;
    col["gains_file"] = s.columns[c].gains_file;
    col["model_file"] = s.columns[c].model_file;
    col["gains"] = GainsJson(s.columns[c].gains);
    col["runs"] = nlohmann::json::array();
    for (std::size_t m = 0; m < grid.nm; ++m) {
      for (std::size_t r = 0; r < grid.nr; ++r) {
        nlohmann::json run = ClosedLoopFiguresJson(grid.at(c, m, r).figures);
        run["mass"] = s.masses[m];
        run["reference"] = s.references[r];
        run["simulated"] = grid.at(c, m, r).simulation.ok();
        col["runs"].push_back(run);
      }
    }
    if (c < draws.size()) {
      const DesignEvaluation& e = draws[c].evaluation;
      col["uncertainty"] = {
          {"draws", e.plants},
          {"meeting", e.plants_meeting},
          {"fraction", static_cast<double>(e.plants_meeting) / e.plants},
          {"lower_bound", draws[c].lower_bound},
          {"bound", "Wilson score, one-sided"},
          {"bound_confidence", kBoundConfidence},
          {"worst_draw", e.worst_plant + 1},
          {"worst_draw_parameters",
           UncertainValuesText(s.uncertainty, s.draws[e.worst_plant])}};
    }
    j["columns"].push_back(col);
  }
  if (!draws.empty()) {
    j["uncertainty"] = {{"seed", o.draws.seed},
                        {"confidence", o.draws.confidence}};
  }
  WriteFileAtomically(o.report, j.dump(2) + "\n");
}

}  // namespace hsd::app::verify
