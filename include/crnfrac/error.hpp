#pragma once
// Errors that the user caused (bad files, keys, values) or met (a full disk, too little memory).
// The CLI turns them into one line on stderr and exit status 2; anything else escaping main is a
// bug and exits 1.
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

namespace crnfrac {

class InputError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

inline constexpr int kInputErrorExit = 2;

// Why a system call failed, for the end of a message; a full disk says so in plain words.
inline std::string system_reason(int errnum) {
  if (errnum == ENOSPC || errnum == EDQUOT) return "disk full (no space left on device)";
  return std::strerror(errnum);
}

}  // namespace crnfrac
