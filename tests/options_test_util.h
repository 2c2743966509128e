// The test of an Options struct's IsValid one bad field at a time.
#ifndef HSD_TESTS_OPTIONS_TEST_UTIL_H_
#define HSD_TESTS_OPTIONS_TEST_UTIL_H_

#include <string>
#include <type_traits>

namespace hsd::testing {

// What IsValid says of the default Options with one field set to value:
// its error message, or "(valid)".
template <typename Options, typename Field>
std::string InvalidBecause(Field Options::*field,
                           std::type_identity_t<Field> value) {
  Options o;
  o.*field = value;
  std::string error;
  return o.IsValid(&error) ? "(valid)" : error;
}

}  // namespace hsd::testing

#endif  // HSD_TESTS_OPTIONS_TEST_UTIL_H_
