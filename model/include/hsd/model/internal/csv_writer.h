// Internal to the hsd libraries, not public API. The writer of the
// toolkit's numeric CSV tables (simulation, closed-loop and compare
// output): rows of numbers appended to one growing text buffer with
// std::to_chars, which formats a double without a locale or a format
// string to parse, byte for byte as printf's %.<precision>g does (the C++
// standard specifies to_chars with a precision as printf in the "C"
// locale), several times faster than snprintf.
#ifndef HSD_MODEL_INTERNAL_CSV_WRITER_H_
#define HSD_MODEL_INTERNAL_CSV_WRITER_H_

#include <cstddef>
#include <string>
#include <string_view>

namespace hsd::internal {

class CsvWriter {
 public:
  // precision: significant digits of every number [-], as in %.<p>g.
  explicit CsvWriter(int precision = 12) : precision_(precision) {}

  // Reserves room for rows more rows of about bytes_per_row bytes each.
  void Reserve(std::size_t rows, std::size_t bytes_per_row);
  // Appends text as it is (a header line, with its '\n').
  void Text(std::string_view text) { out_.append(text); }
  // Appends v as the row's next field (a ',' before all but the first).
  void Number(double v);
  // Appends text as the row's next field (a ',' before all but the first).
  void Field(std::string_view text) {
    if (row_started_) out_.push_back(',');
    row_started_ = true;
    out_.append(text);
  }
  // Ends the row with '\n'.
  void EndRow() {
    out_.push_back('\n');
    row_started_ = false;
  }

  // The text written so far; the writer is empty afterwards.
  std::string Take();

 private:
  std::string out_;
  int precision_;
  bool row_started_ = false;
};

}  // namespace hsd::internal

#endif  // HSD_MODEL_INTERNAL_CSV_WRITER_H_
