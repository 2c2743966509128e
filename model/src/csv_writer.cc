// CsvWriter: std::to_chars into the buffer's own storage.
#include "hsd/model/internal/csv_writer.h"

#include <charconv>
#include <utility>

namespace hsd::internal {

void CsvWriter::Reserve(std::size_t rows, std::size_t bytes_per_row) {
  out_.reserve(out_.size() + rows * bytes_per_row);
}

void CsvWriter::Number(double v) {
  // A comma, a sign, the digits, a point and an exponent up to "e-308".
  const std::size_t max_field = static_cast<std::size_t>(precision_) + 16;
  const std::size_t at = out_.size();
  // Growing by doubling keeps appends amortised O(1); the bytes past the
  // field are cut off again below.
  if (out_.capacity() < at + max_field) out_.reserve(2 * (at + max_field));
  out_.resize(at + max_field);
  char* first = out_.data() + at;
  if (row_started_) *first++ = ',';
  row_started_ = true;
  const auto r = std::to_chars(first, out_.data() + out_.size(), v,
                               std::chars_format::general, precision_);
  out_.resize(static_cast<std::size_t>(r.ptr - out_.data()));
}

std::string CsvWriter::Take() {
  row_started_ = false;
  return std::exchange(out_, std::string());
}

}  // namespace hsd::internal
