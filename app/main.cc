// The hsd command line: parses arguments and files into option structs and
// calls the libraries. No physics or numerics live here.
#include <iostream>

int main() {
  std::cerr << "hsd: under construction\n";
  return 1;
}
