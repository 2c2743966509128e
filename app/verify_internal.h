// hsd verify's internal shapes: its options, the checked setup, the grid of
// runs; shared by verify_command.cc (loading and running) and
// verify_report.cc (the printed and JSON reports).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "hsd/controller/controller.h"
#include "hsd/controller/gains_file.h"
#include "hsd/controller/linearizing_controller.h"
#include "hsd/controller/requirements.h"
#include "hsd/controller/verification.h"
#include "hsd/model/signal_spec.h"
#include "tune_cli.h"

namespace hsd::app::verify {

struct VerifyOptions {
  std::string controller = std::string(LinearizingFamily().name);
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
  bool margins = false;
  bool quiet = false;
  // Verification with a probability: fresh draws of the plant file's
  // identified uncertainty (tune_cli.h; its seed differs from hsd tune's).
  TunerCliOptions draws = [] {
    TunerCliOptions c;
    c.seed = 2;
    return c;
  }();
};

// One column's design on the draws.
struct DrawResult {
  DesignEvaluation evaluation;
  double lower_bound = 0;  // Wilson, one-sided
};

// One controller: a gains file (or the family's start gains, for the
// linearising family the model's own [controller] values) and the model it
// is built on.
struct Column {
  std::string label;       // "[1]"
  std::string gains_file;  // "" for the start gains
  std::string model_file;  // "" for the plant file
  Parameters model;
  GainSet gains;
};

// Everything the runs need, checked.
struct VerifySetup {
  Parameters plant;
  const ControllerFamily* family = nullptr;
  std::vector<Column> columns;
  Requirements requirements;
  bool have_requirements = false;
  std::vector<std::string> references;
  std::vector<std::unique_ptr<SpecSignal>> signals;
  std::vector<double> masses;
  double duration = 1.0;
  SimulatorOptions sim;
  PlantUncertainty uncertainty;
  std::vector<Parameters> draws;
};

// The confidence of the bound on the fraction of draws that meet the
// requirements [-].
constexpr double kBoundConfidence = 0.95;

// Every (column, mass, reference) run, in that order.
struct RunGrid {
  std::size_t nc = 0, nm = 0, nr = 0;
  std::vector<VerificationRun> runs;
  VerificationRun& at(std::size_t c, std::size_t m, std::size_t r) {
    return runs[(c * nm + m) * nr + r];
  }
};

// The whole printed report; *missed tells whether a requirement was missed.
std::string FormatReport(const VerifyOptions& o, const VerifySetup& s,
                         RunGrid& grid, bool* missed);

// The fraction of draws each column meets the requirements on, its bound
// and the costliest draw.
std::string DrawLines(const VerifyOptions& o, const VerifySetup& s,
                      const std::vector<DrawResult>& results);

// --margins: per mass, each column's loop linearised at rest at the
// plant's initial.position.
std::string MarginLines(const VerifySetup& s);

// --report: the figures of every run as JSON.
void WriteJsonReport(const VerifyOptions& o, const VerifySetup& s,
                     RunGrid& grid, const std::vector<DrawResult>& draws);

}  // namespace hsd::app::verify
