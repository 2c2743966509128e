// The data side of the multiple-shooting problem: the segment layout of a
// log (runs between gaps cut into segments), its noise levels and the
// data-based estimates of the segment start states. Internal to
// hsd_identify.
#ifndef HSD_IDENTIFY_SRC_SHOOTING_LAYOUT_H_
#define HSD_IDENTIFY_SRC_SHOOTING_LAYOUT_H_

#include <memory>
#include <utility>
#include <vector>

#include "hsd/model/parameters.h"
#include "hsd/model/signal.h"

namespace hsd::internal {

// A sample interval longer than this many median intervals is a gap (rows
// lost by the logger).
inline constexpr double kGapFactor = 1.5;

// The median of v (the upper one of an even count); 0 when empty.
double Median(std::vector<double> v);

// The time in which a spool state error decays by 1e-4: 9.2 time constants
// of the slowest mode of m_s x'' + f_s x' + c_s x = F (docs/model.md
// section 2); infinite for an undamped spool, which never forgets.
double SpoolSettlingTime(const Parameters& p);

// The logged input with the rows lost in each gap (an interval over gap
// [s]) put back by linear interpolation at the regular sample times dt [s].
std::unique_ptr<SampledSignal> GapFilledInput(const std::vector<double>& t,
                                              const std::vector<double>& u,
                                              double dt, double gap);

struct SegmentLayout {
  std::vector<std::pair<int, int>> segments;  // first and last sample
  // Per segment: does it end where the next one starts (a continuity
  // residual joins them)? Not at a gap in the log, nor for the last one.
  std::vector<bool> joined;
  // Per sample: does a segment cover it?
  std::vector<bool> covered;
};

// The segments of per_segment intervals of the log sampled at t (median
// interval dt [s]): each run between gaps is cut on its own, and after a
// long gap the run starts once the spool has settled (settle [s]).
// single_segment: one segment over the whole log, across its gaps.
// contact: when given, the samples (per sample of the log) that no segment
// may hold, cut out like a gap (end-stop contact, end_stops.h).
SegmentLayout CutSegments(const std::vector<double>& t, double dt,
                          int per_segment, bool single_segment, double settle,
                          const std::vector<bool>* contact = nullptr);

// The piston velocity at sample k0 [m/s]: v_p when logged (non-empty and
// finite there), else the slope of a local quadratic least-squares fit of
// x_p over a window of that many samples around k0.
double EstimateVelocity(const std::vector<double>& t,
                        const std::vector<double>& x_p,
                        const std::vector<double>& v_p, int k0, int window);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_SHOOTING_LAYOUT_H_
