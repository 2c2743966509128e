// The checks of a rig log before any long run (hsd check, and the first step
// of identify, compare and calibrate): the column mapping in use, the sample
// rate against the controller's, gaps, position against the stroke and
// end-stop contact, pressures against the supply, saturation of u, the
// optional channels, a load force the pressures show but the log lacks, and
// whether the log excites each parameter to be fitted. Each finding carries
// a verdict; an error means a fit on this log would be meaningless, a
// warning that it would be biased or poorly determined.
#ifndef HSD_IDENTIFY_LOG_CHECK_H_
#define HSD_IDENTIFY_LOG_CHECK_H_

#include <string>
#include <string_view>
#include <vector>

#include "hsd/model/log.h"
#include "hsd/model/parameters.h"

namespace hsd {

enum class Verdict { kOk, kWarning, kError };

// "ok", "warning", "error".
std::string_view VerdictName(Verdict v);

struct LogCheckOptions {
  // Parameters whose excitation is summarised; empty: DefaultFreeParameters().
  std::vector<Param> free;
  // A sample interval longer than this many median intervals is a gap [-]
  // (the segmentation of identification uses the same factor).
  double gap_factor = 1.5;
  // A median interval more than this many controller sample times names the
  // log as slower than the controller [-].
  double rate_ratio_tolerance = 1.05;
  // Relative standard deviation of the regular intervals above which the
  // sampling is reported as jittery [-].
  double jitter_tolerance = 0.05;
  // How far x_p may leave [0, stroke] (noise, quantisation) before it is an
  // error [m].
  double stroke_margin = 2e-4;
  // Within this distance of an end of the stroke the piston is taken to
  // touch the stop [m].
  double contact_distance = 5e-4;
  // How far p1, p2 may leave [0, supply.pressure] before a warning [Pa].
  double pressure_margin = 5e5;
  // Fraction of samples at the saturation |u| = spool.max_voltage above
  // which a warning is given [-].
  double saturation_fraction = 0.01;
  // Half-width of the local line fit that estimates v_p when it is not
  // logged, and of the one that gives the acceleration from v_p [s].
  double velocity_window = 0.01;
  // Below this speed the piston is at rest [m/s].
  double rest_velocity = 1e-3;
  // The pressure force minus m a and the known load must stay within this
  // many times the friction bound of the parameter file [-].
  double friction_slack = 2.0;

  bool IsValid(std::string* error) const;
};

struct LogCheckItem {
  std::string topic;  // "sample rate", "position", "friction.coulomb", ...
  Verdict verdict = Verdict::kOk;
  std::string message;
};

struct LogCheckSummary {
  std::vector<LogCheckItem> items;

  bool has_errors() const;
  int num_warnings() const;
  // One line per item, "VERDICT  TOPIC: MESSAGE", the verdict padded to 8.
  std::string Report() const;
  // "TOPIC: MESSAGE" of every error, in order.
  std::vector<std::string> Errors() const;
};

// Per sample of log: is the piston at an end stop, x_p within distance [m]
// of 0 or of stroke [m] (docs/model.md section 2.7)? A missing x_p value is
// not; all false when the log has no x_p. The check's end-stop intervals
// and the samples identification leaves out (IdentifyOptions::
// fit_end_stops) are these.
std::vector<bool> EndStopContact(const Log& log, double stroke,
                                 double distance);

// Checks log against the drive and controller of params. Throws
// std::invalid_argument for invalid options or a log without t.
LogCheckSummary CheckLog(const Log& log, const Parameters& params,
                         const LogCheckOptions& options = {});

}  // namespace hsd

#endif  // HSD_IDENTIFY_LOG_CHECK_H_
