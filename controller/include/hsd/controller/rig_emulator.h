// An emulated test rig: the "true" drive in a proportional position loop,
// logged through a sensor model, so that identification has logs with a
// known answer. Rig logs are taken in closed loop because the open-loop
// cylinder integrates flow into its stops; the loop is a PidController
// (ki = kd = 0 by default) run by RunClosedLoop with zero-order hold, its
// output rounded to the resolution of the rig's analog output and clamped to
// spool.max_voltage. The logged u is that applied voltage.
//
// The default gain, 150 V/m, comes from the drive linearised about steady
// motion (the friction slope at standstill is no linearisation) at x_p in
// {0.02, 0.1, 0.18} m and v_p in {+-0.05, +-0.2} m/s, discretised with the
// 1 kHz hold. The valve flow gain is K_v = v / u = 0.105 (m/s)/V extending
// and 0.082 retracting, so the loop is an integrator kp K_v / s behind the
// spool (11.6 Hz, damping 0.7) and the hydraulic mode (25 Hz at 100 kg,
// damping about 0.05). With kp = 150 the position pole and the spool pair
// merge into a slowest pair of damping at least 0.66, 0.64 and 0.63 at 20,
// 100 and 125 kg (-38 +- 46i rad/s at 100 kg, mid-stroke), and the loop
// goes unstable only at 874, 665 and 615 V/m there: a gain margin of at
// least 4.1 (12 dB). kp = 200 would leave damping 0.55 and kp = 300 0.35
// at 100 kg. The worn rig of datasets/rig_a keeps damping 0.63 and a limit
// of 609 V/m at 100 kg.
#ifndef HSD_CONTROLLER_RIG_EMULATOR_H_
#define HSD_CONTROLLER_RIG_EMULATOR_H_

#include <array>
#include <string>
#include <vector>

#include "hsd/controller/closed_loop.h"
#include "hsd/controller/sensor_model.h"
#include "hsd/model/log.h"
#include "hsd/model/parameters.h"
#include "hsd/model/signal.h"
#include "hsd/model/signal_spec.h"

namespace hsd {

// What the position controller of the rig is fed back.
enum class RigFeedback {
  kTrue,      // the true piston position (an ideal position sensor)
  kMeasured,  // the logged, noisy and quantised position reading
};

struct RigEmulatorOptions {
  // Run length [s] from t = 0.
  double duration = 20.0;
  // Controller sample rate [Hz]; a whole multiple of sensor.sample_rate.
  double controller_rate = 1000.0;
  // Proportional gain [V/m] (see the analysis at the top of this file).
  double kp = 150.0;
  // Integral gain [V/(m s)].
  double ki = 0.0;
  // Derivative gain on the piston velocity [V s/m].
  double kd = 0.0;
  // Resolution of the rig's analog output [V]: the controller output is
  // rounded to a multiple of it before it is applied (and logged); 0: none.
  double u_resolution = 1e-4;
  // The reference must stay within [margin, stroke - margin] [m].
  double margin = 0.01;
  // What the controller sees of the position.
  RigFeedback feedback = RigFeedback::kTrue;
  // False: touching an end stop ends the run with status kEndStop (a log
  // that hits the stops is of no use to identification). True: the stops
  // are the stiff contact of the model and the run goes on.
  bool allow_end_stops = false;
  // The sensors and the logger.
  SensorOptions sensor;
  // The plant integration (its end_stop policy is set from
  // allow_end_stops): PlantSimulatorOptions(), far tighter than the
  // simulator's defaults. The log stands for a real rig, so its integration
  // error must sit far below the sensor noise: at the defaults (atol 1e-5
  // m/s on v_p) it biased identification by 3 standard deviations on
  // datasets/rig_a (Coulomb friction and seal coefficient).
  SimulatorOptions simulator = PlantSimulatorOptions();

  // rtol 1e-9 and every absolute tolerance of SimulatorOptions at 1e-3 of
  // its default (about 2.5x the steps, well under a second per log).
  static SimulatorOptions PlantSimulatorOptions();

  // False with the first bad field in *error.
  bool IsValid(std::string* error) const;
};

enum class RigStatus {
  kSuccess,
  kSolverFailure,  // CVODES failed; the log holds the rows before
  kEndStop,        // the piston reached a stop (allow_end_stops false)
};

std::string ToString(RigStatus status);

struct RigSummary {
  RigStatus status = RigStatus::kSuccess;
  std::string message;            // empty on success
  long controller_samples = 0;    // samples the controller ran
  long rows = 0;                  // logged rows (after dropping)
  long dropped_rows = 0;          // rows dropped by the sensor model
  double saturated_fraction = 0;  // samples with the output clamped [-]
  double hold_fraction = 0;       // samples in a hold (valve closed) [-]
  // Samples with p1 or p2 outside [0, supply.pressure] [-].
  double pressure_outside_fraction = 0;
  bool end_stop_contact = false;  // touched a stop (allow_end_stops true)
  SimulationSummary simulation;   // the plant integration

  bool ok() const { return status == RigStatus::kSuccess; }
  // One line for humans.
  std::string BriefReport() const;
};

// The emulated log in SI units, one entry per logged row in every vector;
// channels without a sensor (t, u, x_ref) are exact.
struct RigLog {
  std::vector<double> t;      // [s]
  std::vector<double> u;      // applied coil voltage [V]
  std::vector<double> x_p;    // [m]
  std::vector<double> p1;     // [Pa]
  std::vector<double> p2;     // [Pa]
  std::vector<double> x_s;    // [m]
  std::vector<double> v_p;    // [m/s]
  std::vector<double> x_ref;  // [m]
  std::vector<double> force;  // [N]
  std::vector<double> p_s;    // supply pressure at the valve [Pa]

  // The values of a channel.
  const std::vector<double>& get(Channel c) const;
  std::vector<double>& get(Channel c);
  std::size_t size() const { return t.size(); }
  void Clear();
};

// Throws std::invalid_argument unless margin <= x_ref.Min() and x_ref.Max()
// <= stroke - margin: "x_ref spans [A, B] m, outside [margin, stroke -
// margin] = [C, D] m (cylinder.stroke E m, margin F m)".
void CheckReference(const SpecSignal& x_ref, const Parameters& truth,
                    double margin);

// Runs the rig: the truth parameters as the plant (its initial.* state),
// the P loop following x_ref (its holds close the valve), the load force
// (nullptr: the constant load.force) and the sensors. Throws
// std::invalid_argument for invalid options or a reference outside the
// stroke; a failed run is a status. *log gets the measured rows (those up
// to a failure), *truth, when not null, the true closed-loop run at the
// controller rate.
RigSummary EmulateRig(const Parameters& truth, const SpecSignal& x_ref,
                      const Signal* force, const RigEmulatorOptions& options,
                      RigLog* log, ClosedLoopTrajectory* truth_run = nullptr);

// How a log file is written.
struct RigLogFormat {
  // The channels to write, in order; t first.
  std::vector<Channel> channels = {Channel::kT, Channel::kU, Channel::kXp,
                                   Channel::kP1, Channel::kP2};
  // Column name and unit of each channel, as the reader's --column takes
  // them, so the same mapping reads the file back.
  ColumnMap columns;
  // ',', ';' or '\t'.
  char separator = ',';
  // Write "1,5" for 1.5 (only with ';' or '\t').
  bool decimal_comma = false;
  // Lines written first, each as "# " + line.
  std::vector<std::string> comments;
  // The printing resolution of each channel in SI [unit], by Channel
  // index; 0 prints the shortest text that reads back exactly. See
  // LogResolutions.
  std::array<double, kNumChannels> resolution{};

  bool IsValid(std::string* error) const;
};

// The resolution of every channel for RigLogFormat: the sensor's quantum
// (t: the logger's sample period, u: u_resolution, x_ref: the position
// quantum). Values print with the fewest decimals that write every
// multiple of the resolution exactly in the file's unit when it has a short
// decimal form (1e-6 m: 6 decimals, 1e-3 mm: 3, 0.002 s: 3), else with
// enough for a hundredth of it (25e6 / 4095 Pa: none, in bar: 4).
std::array<double, kNumChannels> LogResolutions(
    const RigEmulatorOptions& options);

// The CSV text: comments, the header of column names, one line per row.
// Throws std::invalid_argument for an invalid format.
std::string FormatRigLog(const RigLog& log, const RigLogFormat& format);

}  // namespace hsd

#endif  // HSD_CONTROLLER_RIG_EMULATOR_H_
