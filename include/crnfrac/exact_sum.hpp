#pragma once
// Sums of doubles that do not depend on the order of the terms, so an observable summed over a
// rank's atoms and then over the ranks is bitwise the same for any partition and rank count.
// Each term is rounded once to a fixed point of 2^-96 (about 1e-29) and the fixed-point values
// are added exactly, as 32-bit digits held in 64-bit integers (an exact, associative MPI_SUM).
// Terms may reach 2^62 in magnitude; up to 2^31 terms can be added before a digit overflows.
#include <mpi.h>

#include <array>
#include <cstdint>
#include <span>

namespace crnfrac {

class ExactSum {
public:
  static constexpr int kDigits = 5;          // 160 bits: 2^-96 .. 2^63
  static constexpr int kFractionBits = 96;

  void add(double term);
  ExactSum& operator+=(double term) { add(term); return *this; }
  ExactSum& operator+=(const ExactSum& other);
  double value() const;  // the fixed-point sum, rounded to double
  // The sum as canonical digits (0 <= digit < 2^32 below a signed top digit), each exact as a
  // double: a sum stored in a file comes back bitwise.
  std::array<double, kDigits> digits() const;
  static ExactSum from_digits(std::span<const double> digits);

  // Collective: every rank's sums replaced by their totals over `comm`.
  static void allreduce(std::span<ExactSum> sums, MPI_Comm comm);

private:
  std::array<std::int64_t, kDigits> normalized() const;
  std::array<std::int64_t, kDigits> digit_{};  // digit k weighs 2^(32 k - kFractionBits)
};

ExactSum exact_sum(std::span<const double> terms);

}  // namespace crnfrac
