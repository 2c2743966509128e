// JSON of closed-loop figures, gains and the calibration verdict, shared
// by hsd verify, hsd calibrate and the fleet's calibrate_log.
// JSON has no inf or NaN: they are written as null.
#ifndef HSD_APP_FIGURES_JSON_H_
#define HSD_APP_FIGURES_JSON_H_

#include <nlohmann/json.hpp>

#include "hsd/controller/controller.h"
#include "hsd/controller/step_metrics.h"
#include "hsd/controller/verification.h"
#include "hsd/identify/verdict.h"

namespace hsd::app {

nlohmann::json JsonFigure(double v);

// Every gain of the set by its row name.
nlohmann::json GainsJson(const GainSet& gains);

// ITAE, RMS error, peak |u|, saturated fraction and every step's figures.
nlohmann::json ClosedLoopFiguresJson(const ClosedLoopFigures& f);

// The worst case of a design at one mass over its runs.
nlohmann::json DesignFiguresJson(const DesignFigures& f);

// The verdict: level, reasons, reservations, its line, the chi-square with
// its spread and band, the validation mode options judged with, and each
// channel's validation.
nlohmann::json VerdictJson(const CalibrationVerdict& v,
                           const VerdictOptions& options);

}  // namespace hsd::app

#endif  // HSD_APP_FIGURES_JSON_H_
