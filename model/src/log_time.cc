// Time columns as acquisition software writes them: timestamps
// ("2026-12-01 10:00:00.001", ISO 8601 with 'T', 'Z' or an offset) and
// epoch values (1765000000.123456 s). Both are split into a whole and a
// fractional part, parsed apart, so that re-basing to the first row loses
// nothing: a double holds an epoch in seconds only to about 0.2 us, and its
// difference to the first row would carry that rounding into every interval.
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>

#include "log_internal.h"

namespace hsd::internal::logs {
namespace {

bool Digits(std::string_view text, std::size_t pos, std::size_t n, int* value) {
  if (pos + n > text.size()) return false;
  int v = 0;
  for (std::size_t i = pos; i < pos + n; ++i) {
    const char c = text[i];
    if (c < '0' || c > '9') return false;
    v = 10 * v + (c - '0');
  }
  *value = v;
  return true;
}

// Days from 1970-01-01 to y-m-d of the proleptic Gregorian calendar
// (H. Hinnant's days_from_civil).
long long DaysFromCivil(int y, int m, int d) {
  y -= m <= 2;
  const long long era = (y >= 0 ? y : y - 399) / 400;
  const long long yoe = y - era * 400;
  const long long doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const long long doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

// "0.DIGITS" parsed exactly; false when digits holds anything but digits.
bool Fraction(std::string_view digits, double* value) {
  if (digits.empty()) {
    *value = 0;
    return true;
  }
  for (const char c : digits) {
    if (c < '0' || c > '9') return false;
  }
  const std::string text = "0." + std::string(digits);
  const auto r =
      std::from_chars(text.data(), text.data() + text.size(), *value);
  return r.ec == std::errc() && r.ptr == text.data() + text.size();
}

}  // namespace

bool ParseTimestamp(std::string_view text, bool decimal_comma, TimeParts* out) {
  int y, mo, d, h, mi, sec;
  if (!Digits(text, 0, 4, &y) || text.size() < 19 || text[4] != '-' ||
      !Digits(text, 5, 2, &mo) || text[7] != '-' || !Digits(text, 8, 2, &d) ||
      (text[10] != ' ' && text[10] != 'T') || !Digits(text, 11, 2, &h) ||
      text[13] != ':' || !Digits(text, 14, 2, &mi) || text[16] != ':' ||
      !Digits(text, 17, 2, &sec)) {
    return false;
  }
  if (mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 || sec > 60) {
    return false;
  }
  std::string_view rest = text.substr(19);
  double fraction = 0;
  if (!rest.empty() && (rest[0] == '.' || (decimal_comma && rest[0] == ','))) {
    std::size_t n = 1;
    while (n < rest.size() && rest[n] >= '0' && rest[n] <= '9') ++n;
    if (n == 1 || !Fraction(rest.substr(1, n - 1), &fraction)) return false;
    rest.remove_prefix(n);
  }
  long long zone = 0;  // seconds east of UTC
  if (rest == "Z") {
    rest = {};
  } else if (!rest.empty() && (rest[0] == '+' || rest[0] == '-')) {
    int zh, zm;
    if (rest.size() != 6 || !Digits(rest, 1, 2, &zh) || rest[3] != ':' ||
        !Digits(rest, 4, 2, &zm)) {
      return false;
    }
    zone = (rest[0] == '+' ? 1 : -1) * (zh * 3600LL + zm * 60LL);
    rest = {};
  }
  if (!rest.empty()) return false;
  out->whole =
      DaysFromCivil(y, mo, d) * 86400 + h * 3600LL + mi * 60LL + sec - zone;
  out->fraction = fraction;
  return true;
}

bool SplitDecimal(std::string_view text, bool decimal_comma, TimeParts* out) {
  bool negative = false;
  if (!text.empty() && (text[0] == '+' || text[0] == '-')) {
    negative = text[0] == '-';
    text.remove_prefix(1);
  }
  std::size_t point = text.find('.');
  if (point == std::string_view::npos && decimal_comma) point = text.find(',');
  const std::string_view whole = text.substr(0, point);
  const std::string_view digits = point == std::string_view::npos
                                      ? std::string_view()
                                      : text.substr(point + 1);
  if (whole.empty() || whole.size() > 18) return false;
  long long w = 0;
  const auto r = std::from_chars(whole.data(), whole.data() + whole.size(), w);
  if (r.ec != std::errc() || r.ptr != whole.data() + whole.size()) {
    return false;
  }
  double f = 0;
  if (!Fraction(digits, &f)) return false;
  out->whole = negative ? -w : w;
  out->fraction = negative ? -f : f;
  return true;
}

}  // namespace hsd::internal::logs
