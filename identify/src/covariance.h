// The information of the shooting problem's segment blocks and the
// covariance of theta from it. Internal to hsd_identify.
#ifndef HSD_IDENTIFY_SRC_COVARIANCE_H_
#define HSD_IDENTIFY_SRC_COVARIANCE_H_

#include <Eigen/Dense>
#include <vector>

#include "hsd/identify/identify.h"

namespace ceres {
class Problem;
}  // namespace ceres

namespace hsd::internal {

// What one segment's residual block says over its parameter blocks theta
// and z_j: per measured channel the Gauss-Newton information J_c^T J_c
// and the residual sums of the covariance's scale, and (unless it is the
// last of its run) the continuity rows divided by the weight, whose
// z_{j+1} part is -I (segment_cost.cc), with the state defect they
// measure.
struct SegmentInformation {
  std::vector<Eigen::MatrixXd> h;  // per channel, (nt + 4) square
  Eigen::VectorXd g;               // J^T r of the measurements, nt + 4
  std::vector<double> ssr;         // per channel, sum r^2 [-]
  // Per channel, over the samples with data: sum psi(e)^2 and sum psi'(e)
  // of the loss' influence function psi at the residual e in sigma (e and
  // 1 without a loss), and the number of those samples.
  std::vector<double> psi2, dpsi;
  std::vector<long> samples;
  Eigen::MatrixXd continuity;  // 4 x (nt + 4); empty for the last
  Eigen::Vector4d defect = Eigen::Vector4d::Zero();  // [state scales]
  double cost = 0;  // 1/2 |r|^2, as Ceres sums it
  bool ok = false;
};

// Evaluates every residual block of *cp with its Jacobian, one segment at
// a time on `threads` threads, keeping only each block's information: the
// Jacobian of the whole log (its rows grow with the samples) is never
// held. Blocks are in segment order, so the sums over them do not depend
// on the thread count. Rows are sample-major with `channels` rows per
// sample, the 4 continuity rows last; loss and loss_scale are the fit's.
std::vector<SegmentInformation> SegmentInformations(const ceres::Problem& cp,
                                                    int channels, double weight,
                                                    RobustLoss loss,
                                                    double loss_scale,
                                                    int threads);

// The information about theta left after the segment states are
// eliminated (Schur complement of J^T J, the continuity rows at their
// weight), and the sandwich of the covariance info^-1 meat info^-1: meat
// is L B L^T for B the measurements' information with each channel's rows
// scaled by its variance factor (variance[j][c] for segment j) and L the
// states' elimination. The fit weighs the residuals by the noise levels
// it was given; meat carries the residuals' own scales, and only the
// measurements': the defects carry no noise, so that this is the
// covariance of the weighted fit's own estimate.
struct PenaltySystem {
  Eigen::MatrixXd info, meat;  // nt square
  Eigen::VectorXd norm;        // column norms of J_theta
  bool eliminated = false;     // the states' block could be factorised
};
PenaltySystem PenaltyInformation(
    const std::vector<SegmentInformation>& blocks, int nt, double weight,
    const std::vector<std::vector<double>>& variance);

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_COVARIANCE_H_
