// The parts of the log reader that its files share (private to hsd_model):
// the reading is in log.cc, the channels and the column mapping in
// log_columns.cc, the checks of the file and the options and their messages
// in log_checks.cc.
#ifndef HSD_MODEL_LOG_INTERNAL_H_
#define HSD_MODEL_LOG_INTERNAL_H_

#include <array>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hsd/model/log.h"

namespace hsd::internal::logs {

// A piece of file text in quotes, shortened when long: a 1 MB field must
// give a readable message, not a 1 MB one.
std::string Quoted(std::string_view text);

// The candidate closest to name, or "" when none is close enough to be a
// plausible typo (log_columns.cc).
std::string Closest(std::string_view name,
                    std::span<const std::string_view> candidates);

// What a field holds.
enum class Field { kNumber, kEmpty, kNonFinite, kNotNumber, kOutOfRange };

// Parses a trimmed field (log.cc).
Field ParseNumber(std::string_view text, bool decimal_comma, double* value);

// Fails for a path that cannot be read, an empty file and a file that is not
// text, before the CSV parser sees it.
void CheckTextFile(const std::string& path);

// "'x_p'".
std::string ChannelLabel(Channel c);

// The message for a required channel whose column is not in the header.
[[noreturn]] void ThrowMissingColumn(
    const std::string& path, int header_line, char sep, bool sep_detected,
    const ColumnMap& columns, const std::vector<std::string>& found,
    const std::array<bool, kNumChannels>& present,
    const std::vector<Channel>& missing);

}  // namespace hsd::internal::logs

#endif  // HSD_MODEL_LOG_INTERNAL_H_
