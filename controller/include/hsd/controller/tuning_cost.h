// The cost the tuner minimises for one design at one plant and mass
// (docs/model.md, the tuning section): each reference step's ITAE with
// time from that step, normalised by the ITAE of not moving at all, summed
// over the steps, weighted up by the relative requirement violations, plus
// hard penalties for a limit cycle in a hold, for missed requirements and,
// above every design that moves, for a step that never reaches 90 %.
//
//   J = S (1 + W sum_i v_i) + H ([limit cycle] + [missed])
//
// when every step reaches 90 %, otherwise
//
//   J = U(steps) (1 + shortfall) + S + H ([limit cycle] + [missed])
//
// with shortfall = DesignFigures::unreached_shortfall, the sum over the
// unreached steps of how far short of 90 % each ends (1 for a step the
// piston never moves on): how far short is what ranks such designs, so
// that one that stands still ranks below every one that moves towards its
// targets. Here
//  - S = min(sum over the steps of ITAE_k / ITAE_still_k, kMaxViolation
//    * steps) (DesignFigures::normalized_itae; a run without steps is one
//    window from t = 0): 1 per step is no better than standing still;
//  - v_i = min(max(0, value_i - limit_i) / max(limit_i, floor_i),
//    kMaxViolation) for overshoot, settling time, steady-state error,
//    saturated fraction, hold peak-to-peak and hold reversals of u (floors
//    1 %, 0.01 s, 1e-5 m, 0.01, 1e-5 m, 1), and when the requirements
//    bound them the margins' shortfalls min(max(0, limit - value) / limit,
//    kMaxViolation) (DesignFigures::delay_margin, gain_margin; NaN, not
//    computable, counts kMaxViolation), W = penalty_weight;
//  - H = kHardPenalty;
//  - U(steps) = ReachedCostBound(requirements, steps) + 1: one unreached
//    step costs more than any design whose every step reaches 90 %.
#ifndef HSD_CONTROLLER_TUNING_COST_H_
#define HSD_CONTROLLER_TUNING_COST_H_

#include "hsd/controller/requirements.h"
#include "hsd/controller/verification.h"

namespace hsd {

// Cost of a candidate rejected by the family's stability check [-]: above
// any simulated cost.
inline constexpr double kUnstableCost = 1e9;
// Cost of a candidate whose closed loop failed to simulate [-].
inline constexpr double kFailedCost = 1e8;
// Cap of one relative requirement violation, and of one step's normalised
// ITAE, in the cost [-].
inline constexpr double kMaxViolation = 10.0;
// Hard penalty of a limit cycle in a hold and of missed requirements [-]:
// above the normalised ITAE of any design that tracks at all.
inline constexpr double kHardPenalty = 10.0;

// The largest cost a design whose every one of steps steps reaches 90 %
// can have under requirements [-].
double ReachedCostBound(const Requirements& requirements, int steps);

// J above for the figures of one mass; kFailedCost when they were not
// simulated.
double DesignCost(const Requirements& requirements,
                  const DesignFigures& figures);

}  // namespace hsd

#endif  // HSD_CONTROLLER_TUNING_COST_H_
