// CsvWriter: std::to_chars into a field buffer on the stack, appended.
#include "hsd/model/internal/csv_writer.h"

#include <array>
#include <charconv>
#include <utility>

namespace hsd::internal {

void CsvWriter::Reserve(std::size_t rows, std::size_t bytes_per_row) {
  out_.reserve(out_.size() + rows * bytes_per_row);
}

void CsvWriter::Number(double v) {
  // A comma, a sign, the digits, a point and an exponent up to "e-308" fit
  // for the precisions the writers use; a larger one takes the heap path.
  std::array<char, 48> field;
  char* first = field.data();
  if (row_started_) *first++ = ',';
  row_started_ = true;
  const auto r = std::to_chars(first, field.data() + field.size(), v,
                               std::chars_format::general, precision_);
  if (r.ec == std::errc()) {
    out_.append(field.data(), r.ptr);
    return;
  }
  const std::size_t prefix = static_cast<std::size_t>(first - field.data());
  std::string wide(prefix + static_cast<std::size_t>(precision_) + 16, ',');
  const auto w = std::to_chars(wide.data() + prefix, wide.data() + wide.size(),
                               v, std::chars_format::general, precision_);
  out_.append(wide.data(), w.ptr);
}

std::string CsvWriter::Take() {
  row_started_ = false;
  return std::exchange(out_, std::string());
}

}  // namespace hsd::internal
