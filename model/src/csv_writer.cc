// CsvWriter: std::to_chars (shortest round-trip) into the buffer's room.
#include "hsd/model/internal/csv_writer.h"

#include <algorithm>
#include <charconv>
#include <cstring>
#include <utility>

#include "hsd/model/internal/huge_pages.h"

namespace hsd::internal {
namespace {

// A comma and the longest shortest form of a double,
// "-2.2250738585072014e-308" (24 characters).
constexpr std::size_t kMaxNumberField = 1 + 24;

}  // namespace

void CsvWriter::Reserve(std::size_t rows, std::size_t bytes_per_row) {
  const std::size_t need = size_ + rows * bytes_per_row;
  if (need > buffer_.size()) ResizeInHugePages(&buffer_, need);
}

void CsvWriter::Grow(std::size_t n) {
  // Doubling keeps the appends amortised O(1) when Reserve guessed short.
  ResizeInHugePages(
      &buffer_, std::max({size_ + n, 2 * buffer_.size(), std::size_t{4096}}));
}

void CsvWriter::Text(std::string_view text) {
  std::memcpy(Room(text.size()), text.data(), text.size());
  size_ += text.size();
}

void CsvWriter::Number(double v) {
  char* first = Room(kMaxNumberField);
  char* const start = first;
  if (row_started_) *first++ = ',';
  row_started_ = true;
  // Cannot fail: the room fits the longest form.
  const auto r = std::to_chars(first, start + kMaxNumberField, v);
  size_ += static_cast<std::size_t>(r.ptr - start);
}

void CsvWriter::Field(std::string_view text) {
  char* p = Room(text.size() + 1);
  const std::size_t comma = row_started_ ? 1 : 0;
  *p = ',';
  std::memcpy(p + comma, text.data(), text.size());
  size_ += comma + text.size();
  row_started_ = true;
}

std::string CsvWriter::Take() {
  buffer_.resize(size_);
  size_ = 0;
  row_started_ = false;
  return std::exchange(buffer_, std::string());
}

}  // namespace hsd::internal
