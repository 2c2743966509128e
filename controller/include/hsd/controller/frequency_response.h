// Frequency responses of the drive (hsd bode, the Python module's bode):
// the model linearised at an operating point through its state Jacobian
// (u to x_p, p1, p2, with the hydraulic pole pair's natural frequency and
// damping), the closed loop of the linearising or the PID controller
// linearised about the same point (x_ref to x_p, the sensitivity, the
// -3 dB bandwidth), and a Welch estimate of a log's u to x_p response with
// its coherence.
#ifndef HSD_CONTROLLER_FREQUENCY_RESPONSE_H_
#define HSD_CONTROLLER_FREQUENCY_RESPONSE_H_

#include <complex>
#include <limits>
#include <vector>

#include "hsd/controller/controller.h"
#include "hsd/model/drive_model.h"
#include "hsd/model/parameters.h"

namespace hsd {

struct OperatingPoint {
  // Piston position x_p [m]; NaN: initial.position.
  double position = std::numeric_limits<double>::quiet_NaN();
  // Moving mass load.mass [kg]; NaN: the parameter set's.
  double mass = std::numeric_limits<double>::quiet_NaN();
};

// The drive at rest at x_p with the initial.* pressures (p2 derived
// A1 p1 / A2 when not given) and the spool centred, the supply stiff at
// p_s0, without the dry friction (Coulomb, stiction, seal: a threshold,
// not a linear element; the viscous part is kept).
struct LinearizedDrive {
  // With the operating point's mass and the dry friction at zero.
  Parameters params;
  State x{};     // the operating point
  Jacobian a{};  // d(dx/dt)/dx [SI]
  State b{};     // d(dx/dt)/du [SI per V]
  // |lambda| and -Re(lambda)/|lambda| of the oscillatory eigenvalue pair
  // of the piston and chamber states [rad/s, -]; NaN when they are real.
  double natural_frequency = std::numeric_limits<double>::quiet_NaN();
  double damping = std::numeric_limits<double>::quiet_NaN();
  // docs/model.md section 3.2: sqrt(E_ol (A1^2/V1 + A2^2/V2) / m_p).
  double formula_natural_frequency = 0;
};

// Throws std::invalid_argument for a position outside [0, stroke] or a
// mass outside load.mass's range.
LinearizedDrive LinearizeDrive(const Parameters& params,
                               const OperatingPoint& point);

// The response of state (kXp, kP1, ...) to u at f [Hz]: (j w I - A)^-1 b.
std::complex<double> OpenLoopResponse(const LinearizedDrive& drive, int state,
                                      double f);

// The linearising or the PID controller (gains, on the drive's own
// parameters) linearised about the operating point: u = K x + k_r x_ref +
// k_I I, its partials by central differences of the controller's law
// (k_I from the family's integral gain), held for half a sample time (the
// zero-order hold's delay, exp(-j w T_s / 2)). At rest the linearising
// law's commanded opening sits at the valve's branch point, so its
// partials average the two metering edges' g: without integral action the
// low-frequency gain of T is within a few % of 1, not exactly 1; with it
// (k_I != 0) T(0) is 1.
struct LinearizedLoop {
  LinearizedDrive drive;
  State k{};               // du/dx [V per SI unit]
  double k_ref = 0;        // du/dx_ref [V/m]
  double k_integral = 0;   // du/dI [V/(m s)]
  double sample_time = 0;  // [s]
};
// Throws std::invalid_argument for gains of a family other than those
// two, or invalid gains.
LinearizedLoop LinearizeLoop(const LinearizedDrive& drive,
                             const GainSet& gains);

struct ClosedLoopPoint {
  std::complex<double> t;  // x_ref to x_p
  std::complex<double> s;  // x_ref to the error x_ref - x_p (1 - t)
};
ClosedLoopPoint ClosedLoopResponse(const LinearizedLoop& loop, double f);
// The lowest frequency of the grid where |t| falls below 1/sqrt(2) [Hz],
// interpolated on log scales; NaN when it never does.
double Bandwidth(const LinearizedLoop& loop, double f_min, double f_max);

// Welch's H1 estimate of y over u: Hann windows of segment samples, half
// overlapping, each detrended; at f_k = k / (segment dt), k = 1..segment/2.
struct SpectralEstimate {
  std::vector<double> f;                // [Hz]
  std::vector<std::complex<double>> h;  // [unit of y per unit of u]
  std::vector<double> coherence;        // [-]
};
// Throws std::invalid_argument for fewer samples than one segment or a
// time base that is not uniform within 1 %.
SpectralEstimate EstimateResponse(const std::vector<double>& t,
                                  const std::vector<double>& u,
                                  const std::vector<double>& y, int segment);

// n frequencies spaced evenly on a log scale from f_min to f_max [Hz].
std::vector<double> LogFrequencies(double f_min, double f_max, int n);

}  // namespace hsd

#endif  // HSD_CONTROLLER_FREQUENCY_RESPONSE_H_
