// One start of identification's fit, internal to hsd_identify: Ceres'
// Levenberg-Marquardt on the shooting problem from one start point, run
// again from where it stopped until a Gauss-Newton step predicts less than
// IdentifyOptions::decrease_tolerance, and then that step taken
// (docs/model.md section 5.5).
#ifndef HSD_IDENTIFY_SRC_SOLVE_START_H_
#define HSD_IDENTIFY_SRC_SOLVE_START_H_

#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "compressed_cost.h"
#include "hsd/identify/identify.h"
#include "shooting_problem.h"

namespace ceres {
class Problem;
}  // namespace ceres

namespace hsd::internal {

using Clock = std::chrono::steady_clock;

struct StartRun {
  StartResult result;
  std::vector<double> theta;
  std::vector<double> states;
  std::string ceres_termination;
  long jacobian_evaluations = 0;
  long residual_evaluations = 0;
};

// Fits from theta0 and the segment states states0 with threads Ceres
// threads; index names the start in the progress lines (to
// options.progress, serialised by progress_mutex, with the time since t0).
StartRun SolveStart(const ShootingProblem& problem,
                    const std::vector<double>& theta0,
                    const std::vector<double>& states0,
                    const IdentifyOptions& options, int index, int threads,
                    ShootingCounters* counters, std::mutex* progress_mutex,
                    Clock::time_point t0);

// The stride k of the warm-up's segments for a problem of `segments`
// segments: the largest of 1 .. options.staged_segment_stride that keeps
// options.staged_min_segments (IdentifyOptions); 1 for a numeric
// Jacobian, whose blocks carry their continuity rows.
int WarmUpStride(int segments, const IdentifyOptions& options);

// The warm-up's problem on the arrays theta and states: the measurement
// blocks of every stride-th segment on theta and that segment's states,
// without continuity rows (their neighbours are not in it), the other
// segments' states left out. Built by removing blocks from the fit's own
// layout, so that the blocks are those of the fit (multi-log layouts
// included). pass, when not nullptr, takes the compressed blocks and is
// the problem's evaluation callback (it must outlive the problem).
std::unique_ptr<ceres::Problem> WarmUpProblem(const ShootingProblem& problem,
                                              double* theta, double* states,
                                              const IdentifyOptions& options,
                                              ShootingCounters* counters,
                                              int stride, ParallelPass* pass);

// The lines Ceres logged (through glog) since the last call, each
// "Ceres (file:line): message"; the first call sets the collection up, so
// that Ceres never writes to stderr.
std::vector<std::string> TakeCeresLog();

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_SOLVE_START_H_
