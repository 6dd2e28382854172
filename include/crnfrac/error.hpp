#pragma once
// Errors that the user caused (bad files, keys, values). The CLI turns them into one line on
// stderr and exit status 2; anything else escaping main is a bug and exits 1.
#include <stdexcept>
#include <string>

namespace crnfrac {

class InputError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

inline constexpr int kInputErrorExit = 2;

}  // namespace crnfrac
