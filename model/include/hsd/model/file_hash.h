// SHA-256 digests, so that every output can name the exact input it came
// from (parameter files, logs).
#ifndef HSD_MODEL_FILE_HASH_H_
#define HSD_MODEL_FILE_HASH_H_

#include <string>
#include <string_view>

namespace hsd {

// Lower-case hex SHA-256 of bytes.
std::string Sha256Hex(std::string_view bytes);
// Lower-case hex SHA-256 of a file's bytes; throws std::runtime_error naming
// the file when it cannot be read.
std::string Sha256File(const std::string& path);

}  // namespace hsd

#endif  // HSD_MODEL_FILE_HASH_H_
