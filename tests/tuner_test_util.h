// The small tuning budget of the tests that tune the linearising design in
// full: enough to reach the basin of the default tune, far below its cost.
#ifndef HSD_TESTS_TUNER_TEST_UTIL_H_
#define HSD_TESTS_TUNER_TEST_UTIL_H_

#include "hsd/controller/tuner.h"

namespace hsd::testing {

// The three-gain DIRECT search reaches the basin of the default tune (cost
// 1.62e-3 at 1000 evaluations) within about 150 evaluations: 200 global
// ones (a fifth of the default) and 100 local ones leave a margin.
inline TunerOptions SmallTuneBudget(int num_threads) {
  TunerOptions o;
  o.global_max_evaluations = 200;
  o.local_max_evaluations = 100;
  o.num_threads = num_threads;
  return o;
}

}  // namespace hsd::testing

#endif  // HSD_TESTS_TUNER_TEST_UTIL_H_
