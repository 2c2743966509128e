// Open segment joints after a fit, internal to hsd_identify: a segment's
// start state can settle in a minimum of its own (near a velocity reversal,
// where the friction's sign turns within the noise of v_p, the model's
// trajectory from a wrong state still fits part of the segment), leaving
// the joint to the segment before it open by tens of noise levels and the
// reduced chi-square far above its spread with every parameter near its
// value. The fit is run again with each such segment started from the end
// of the one before it (docs/model.md section 5.5).
#ifndef HSD_IDENTIFY_SRC_JOINT_REPAIR_H_
#define HSD_IDENTIFY_SRC_JOINT_REPAIR_H_

#include <mutex>
#include <vector>

#include "hsd/identify/identify.h"
#include "shooting_problem.h"
#include "solve_start.h"

namespace hsd::internal {

// A joint whose state defect exceeds this many state scales is open (as
// the analysis warns of it): a model that fits leaves about one.
inline constexpr double kOpenJointDefect = 10;

// Sets, in joint order, the states of each segment whose joint to the
// segment before it is open at theta to that segment's end state (so a
// chain of open joints is closed from its first); returns how many were
// set. The defects are evaluated on threads threads.
int ReseedOpenJoints(const ShootingProblem& problem, const double* theta,
                     double continuity_weight, int threads,
                     std::vector<double>* states);

// When run (a start that did not fail) has open joints, fits again from
// its estimate with those segments re-seeded (ReseedOpenJoints) and keeps
// the fit of the lower cost, unless only the first converged; the counts
// of both are kept. The arguments after options are SolveStart's.
void RepairOpenJoints(const ShootingProblem& problem,
                      const IdentifyOptions& options, int index, int threads,
                      ShootingCounters* counters, std::mutex* progress_mutex,
                      Clock::time_point t0, StartRun* run);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_JOINT_REPAIR_H_
