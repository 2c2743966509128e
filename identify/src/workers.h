// Runs one work function on a number of threads (each pulls its own items
// from a shared counter): the pool of identification's starts and of the
// per-segment information of the analysis.
#ifndef HSD_IDENTIFY_SRC_WORKERS_H_
#define HSD_IDENTIFY_SRC_WORKERS_H_

#include <functional>
#include <thread>
#include <vector>

namespace hsd::internal {

// work() on the calling thread when workers <= 1, else on that many threads.
inline void RunOnWorkers(int workers, const std::function<void()>& work) {
  if (workers <= 1) {
    work();
    return;
  }
  std::vector<std::thread> pool;
  for (int w = 0; w < workers; ++w) pool.emplace_back(work);
  for (std::thread& t : pool) t.join();
}

}  // namespace hsd::internal

#endif  // HSD_IDENTIFY_SRC_WORKERS_H_
