// Internal to the hsd libraries, not public API. The writer of the
// toolkit's numeric CSV tables (simulation, closed-loop and compare
// output): rows of numbers formatted with std::to_chars in its shortest
// round-trip form (the fewest digits that read back as the same double,
// so a table read again reproduces every value bit for bit) straight into
// one growing buffer, without a locale, a format string or a copy per
// field.
#ifndef HSD_MODEL_INTERNAL_CSV_WRITER_H_
#define HSD_MODEL_INTERNAL_CSV_WRITER_H_

#include <cstddef>
#include <string>
#include <string_view>

namespace hsd::internal {

class CsvWriter {
 public:
  // Reserves room for rows more rows of about bytes_per_row bytes each.
  void Reserve(std::size_t rows, std::size_t bytes_per_row);
  // Appends text as it is (a header line, with its '\n').
  void Text(std::string_view text);
  // Appends v as the row's next field (a ',' before all but the first).
  void Number(double v);
  // Appends text as the row's next field (a ',' before all but the first).
  void Field(std::string_view text);
  // Ends the row with '\n'.
  void EndRow() {
    *Room(1) = '\n';
    ++size_;
    row_started_ = false;
  }

  // The text written so far; the writer is empty afterwards.
  std::string Take();
  // The text written so far, valid until the next append.
  std::string_view text() const { return {buffer_.data(), size_}; }
  // Empties the text and keeps the room, for a writer that sends each
  // block of rows on before it formats the next.
  void Clear() {
    size_ = 0;
    row_started_ = false;
  }

 private:
  // A pointer to at least n writable bytes at the end of the text.
  char* Room(std::size_t n) {
    if (buffer_.size() - size_ < n) Grow(n);
    return buffer_.data() + size_;
  }
  void Grow(std::size_t n);

  // buffer_[0, size_) is the text; the rest is room for more.
  std::string buffer_;
  std::size_t size_ = 0;
  bool row_started_ = false;
};

}  // namespace hsd::internal

#endif  // HSD_MODEL_INTERNAL_CSV_WRITER_H_
