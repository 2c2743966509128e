// The input-output feedback-linearising position controller of docs/model.md
// section 4 (eq. 17-19). It evaluates f(x), g(x) and the modelled
// acceleration a with its own parameter set, which may differ from the
// plant's, by calling DriveModel::Derivatives and DriveModel::StateJacobian:
// the physics is not written a second time here.
#ifndef HSD_CONTROLLER_LINEARIZING_CONTROLLER_H_
#define HSD_CONTROLLER_LINEARIZING_CONTROLLER_H_

#include <cstddef>
#include <string>

#include "hsd/controller/closed_loop.h"
#include "hsd/controller/controller.h"
#include "hsd/model/drive_model.h"
#include "hsd/model/parameters.h"

namespace hsd {

// The rows of the linearising family's gains (ControllerSectionTable) in
// their order.
enum LinearizingGainRow : std::size_t {
  kRowA0,
  kRowA1,
  kRowA2,
  kRowKs,
  kRowKi,
  kRowSampleTime,
  kRowGMin,
  kNumLinearizingGains
};

// The gains of the law, the [controller] table of parameter files and
// gains files. The defaults are the table's (a triple pole at -25 rad/s).
struct LinearizingGains {
  // Position feedback gain [1/s^3].
  double a0 = ControllerSectionTable()[kRowA0].nominal;
  // Velocity feedback gain [1/s^2].
  double a1 = ControllerSectionTable()[kRowA1].nominal;
  // Acceleration feedback gain [1/s].
  double a2 = ControllerSectionTable()[kRowA2].nominal;
  // Outer position-error gain [1/s^3].
  double k_s = ControllerSectionTable()[kRowKs].nominal;
  // Integral gain on the position error, 0 = the paper's law [1/s^4].
  double k_i = ControllerSectionTable()[kRowKi].nominal;
  // Sample time of the zero-order hold [s].
  double sample_time = ControllerSectionTable()[kRowSampleTime].nominal;
  // Lower guard on the input gain g(x) [1/s^3].
  double g_min = ControllerSectionTable()[kRowGMin].nominal;

  // The [controller] values of a parameter set.
  static LinearizingGains FromParameters(const Parameters& p);
  // Writes the gains into the [controller] values of *p (throws
  // std::invalid_argument for a value outside a key's range).
  void ToParameters(Parameters* p) const;
  // The gains of a GainSet of LinearizingFamily(); throws
  // std::invalid_argument for a set of another family.
  static LinearizingGains FromGainSet(const GainSet& gains);
  GainSet ToGainSet() const;

  // Every field inside its range; false names the first bad one as
  // "'controller.a1' = -1 is outside its allowed range ...".
  bool IsValid(std::string* error) const;
};

// The gains of a triple pole at -lambda [rad/s] of the linear closed loop
// s^3 + a2 s^2 + a1 s + (a0 + k_s): a0 = 0, a1 = 3 lambda^2, a2 = 3 lambda,
// k_s = lambda^3. k_i, sample_time and g_min are taken from base.
LinearizingGains TriplePoleGains(double lambda,
                                 const LinearizingGains& base = {});

// Routh-Hurwitz test of the linear closed loop the gains give with an exact
// model and an ideal spool. With k_i = 0 that is the cubic
//   s^3 + a2 s^2 + a1 s + (a0 + k_s)
// (stable iff a2 > 0, a1 > 0, a0 + k_s > 0 and a2 a1 > a0 + k_s); with
// k_i > 0 the integrator adds a pole and the polynomial is the quartic
//   s^4 + a2 s^3 + a1 s^2 + (a0 + k_s) s + k_i
// (stable iff every coefficient is positive, a2 a1 > a0 + k_s and
// a2 a1 (a0 + k_s) > (a0 + k_s)^2 + a2^2 k_i). Returns false and names the
// violated condition in *why (may be nullptr).
bool IsHurwitz(const LinearizingGains& gains, std::string* why);

// f, g and a of docs/model.md section 4 at one state.
struct Linearization {
  double f = 0;      // y''' at x_s = 0 [m/s^3]
  double g_pos = 0;  // dy'''/dx_s for an opening x_s >= 0 [1/s^3]
  double g_neg = 0;  // dy'''/dx_s for an opening x_s < 0 [1/s^3]
  double accel = 0;  // modelled acceleration a [m/s^2]
};

class LinearizingController final : public Controller {
 public:
  // model: the controller's own parameter set (its [controller] values
  // are not read; the gains come from gains). Throws std::invalid_argument for
  // invalid gains or an invalid model. Gains that are not Hurwitz are
  // accepted: deciding about them is the caller's (verify, tune).
  LinearizingController(const Parameters& model, const LinearizingGains& gains);

  void Reset() override;
  // u = clamp(x_s* c_s / (0.3 K_e), -u_max, u_max) with
  // x_e* = (w - f) / max(g, g_min), the branch of g picked by the sign of
  // w - f, and x_s* = x_e* + sign(x_e*) overlap, the inverse of the valve's
  // dead zone (docs/model.md section 8; x_s* = x_e* without overlap). The
  // integral of x_ref - x_p advances by (x_ref - x_p) T_s after each update
  // whose output was not clamped (anti-windup).
  double Update(double t, const State& x, double x_ref) override;
  bool Saturated() const override { return saturated_; }
  double SampleTime() const override { return gains_.sample_time; }

  // f, g+, g- and a at x with the model's dry friction (Coulomb, Stribeck,
  // seal) set to zero, the viscous term kept: the paper treats dry friction
  // as a disturbance. g is per unit of the effective opening x_e (with the
  // direction gains and E_eff of docs/model.md section 8); the supply is
  // at p_s0. x_s and v_s of x are not used.
  Linearization Linearize(const State& x) const;

  const LinearizingGains& gains() const { return gains_; }
  // The integral of x_ref - x_p so far [m s].
  double integral() const { return integral_; }

 private:
  // y''' = sum_j J[v_p][j] dx_j/dt at x with the spool at xs.
  double Jerk(const State& x, double xs) const;

  ParamVector<double> model_;  // the controller's parameters, dry friction 0
  LinearizingGains gains_;
  double u_per_xs_;  // inverse static spool gain c_s / (0.3 K_e) [V/m]
  double u_max_;     // [V]
  double overlap_;   // the model's valve overlap, inverted in Update [m]
  double integral_ = 0;
  bool saturated_ = false;
};

}  // namespace hsd

#endif  // HSD_CONTROLLER_LINEARIZING_CONTROLLER_H_
