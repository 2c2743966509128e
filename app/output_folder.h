// The output folder of hsd calibrate, replaced as a whole: a run writes
// into a fresh staging folder next to --out (.NAME.incomplete.PID) and
// swaps it in at the end, the previous folder kept as NAME.prev (an older
// NAME.prev removed). A lock file beside it (NAME.lock, an flock held for
// the run, holding the PID and start time) makes a second run on the same
// folder fail at once. So --out is always one run's folder: a run killed
// with SIGKILL leaves the previous folder as it was and its staging folder
// marked incomplete by its name, which the next run removes.
#ifndef HSD_APP_OUTPUT_FOLDER_H_
#define HSD_APP_OUTPUT_FOLDER_H_

#include <filesystem>
#include <functional>
#include <mutex>
#include <string>

namespace hsd::app {

class StagedOutputFolder {
 public:
  // Takes the lock of out, removes the staging folders of dead runs and
  // creates this run's, warning through warn. Throws std::invalid_argument
  // (bad input) when out is not a folder, is a folder some other program
  // wrote, or another run holds the lock (naming its PID).
  StagedOutputFolder(const std::string& out,
                     const std::function<void(const std::string&)>& warn);
  // Removes the staging folder unless committed, and the lock file.
  ~StagedOutputFolder();
  StagedOutputFolder(const StagedOutputFolder&) = delete;
  StagedOutputFolder& operator=(const StagedOutputFolder&) = delete;

  // Where this run writes.
  const std::filesystem::path& staging() const { return staging_; }
  // The folder's final path and the previous run's after the swap.
  const std::filesystem::path& path() const { return out_; }
  const std::filesystem::path& previous() const { return prev_; }
  // Whether out or out.prev contains path (after symlinks and ..): an input
  // there would be moved or removed by the swap.
  bool Contains(const std::string& path) const;

  // Swaps the staging folder in. Throws std::runtime_error when a rename
  // fails (the previous folder is then put back).
  void Commit();
  // On an interrupt (from the handling thread): removes the staging folder
  // unless committed and the lock file, and says what out holds.
  std::string Abandon();

 private:
  void Lock(const std::function<void(const std::string&)>& warn);
  // Removes the lock file and releases the lock.
  void Release();
  void RemoveStaleStaging(const std::function<void(const std::string&)>& warn);

  std::string display_;  // out as the user gave it
  std::filesystem::path out_, prev_, lock_, staging_;
  bool had_previous_ = false;
  int lock_fd_ = -1;
  std::mutex mutex_;  // Commit against Abandon
  bool committed_ = false;
  bool abandoned_ = false;
};

}  // namespace hsd::app

#endif  // HSD_APP_OUTPUT_FOLDER_H_
