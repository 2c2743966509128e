// Outputs are written to a temporary file in the target's folder and renamed
// over the target only when complete, so a failed or killed run leaves either
// the previous file or the complete new one, never a partial file. The
// temporary files of writes in progress are known, so that an interrupted
// process (SIGINT, SIGTERM) can remove them before it ends.
#ifndef HSD_MODEL_ATOMIC_FILE_H_
#define HSD_MODEL_ATOMIC_FILE_H_

#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace hsd {

// Writes content to path atomically (write, fsync, rename). Throws
// std::runtime_error naming the path and the system error on failure; the
// target is untouched then.
void WriteFileAtomically(const std::string& path, std::string_view content);
// The same with the content written in pieces, in order, as produce makes
// them (produce calls write for each). When produce throws, the temporary
// file is removed and the exception propagates; the target is untouched.
using WritePiece = std::function<void(std::string_view piece)>;
void WriteFileAtomically(const std::string& path,
                         const std::function<void(const WritePiece&)>& produce);

// Removes the temporary files of every atomic write in progress and returns
// their target paths. From then on WriteFileAtomically, in this and every
// other thread, neither renames nor throws: it waits for the process to end.
// Call it only when the process is about to end (the interrupt handling of
// the hsd command line does).
std::vector<std::string> AbandonAtomicWrites();

}  // namespace hsd

#endif  // HSD_MODEL_ATOMIC_FILE_H_
