// Outputs are written to a temporary file in the target's folder and renamed
// over the target only when complete, so a failed or killed run leaves either
// the previous file or the complete new one, never a partial file.
#ifndef HSD_MODEL_ATOMIC_FILE_H_
#define HSD_MODEL_ATOMIC_FILE_H_

#include <string>
#include <string_view>

namespace hsd {

// Writes content to path atomically (write, fsync, rename). Throws
// std::runtime_error naming the path and the system error on failure; the
// target is untouched then.
void WriteFileAtomically(const std::string& path, std::string_view content);

}  // namespace hsd

#endif  // HSD_MODEL_ATOMIC_FILE_H_
