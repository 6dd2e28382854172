#include "crnfrac/exact_sum.hpp"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace crnfrac {

void ExactSum::add(double term) {
  if (term == 0.0) return;
  if (!std::isfinite(term) || std::fabs(term) >= 0x1p62)
    throw std::domain_error(fmt::format("ExactSum: term {} outside the fixed-point range (|x| < 2^62)", term));
  int exponent = 0;
  const double fraction = std::frexp(std::fabs(term), &exponent);  // |term| = fraction 2^exponent
  // |term| = mantissa 2^(shift - kFractionBits): the fixed-point value is mantissa 2^shift
  std::uint64_t mantissa = static_cast<std::uint64_t>(std::ldexp(fraction, 53));
  int shift = exponent - 53 + kFractionBits;
  if (shift < 0) {  // below the resolution: round to nearest, halves away from zero
    if (shift < -54) return;
    mantissa = (mantissa + (std::uint64_t{1} << (-shift - 1))) >> -shift;
    shift = 0;
  }
  const std::int64_t sign = term < 0 ? -1 : 1;
  for (int k = 0; k < kDigits; ++k) {
    const int right = 32 * k - shift;  // digit k holds bits [32k, 32k + 32) of mantissa 2^shift
    std::uint64_t bits = 0;
    if (right >= 0 && right < 64) bits = mantissa >> right;
    else if (right < 0 && right > -64) bits = mantissa << -right;
    digit_[k] += sign * static_cast<std::int64_t>(bits & 0xffffffffu);
  }
}

ExactSum& ExactSum::operator+=(const ExactSum& other) {
  for (int k = 0; k < kDigits; ++k) digit_[k] += other.digit_[k];
  return *this;
}

// Carries into canonical digits 0..2^32-1 below a signed top digit: one representation per
// value, so the rounding to double in value() is a function of the value alone.
std::array<std::int64_t, ExactSum::kDigits> ExactSum::normalized() const {
  std::array<std::int64_t, kDigits> d = digit_;
  for (int k = 0; k + 1 < kDigits; ++k) {
    const std::int64_t carry = d[k] >> 32;  // arithmetic shift: floor division by 2^32
    d[k] -= carry * (std::int64_t{1} << 32);
    d[k + 1] += carry;
  }
  return d;
}

std::array<double, ExactSum::kDigits> ExactSum::digits() const {
  const auto d = normalized();
  std::array<double, kDigits> out;
  for (int k = 0; k < kDigits; ++k) out[k] = static_cast<double>(d[k]);
  return out;
}

ExactSum ExactSum::from_digits(std::span<const double> digits) {
  if (digits.size() != kDigits) throw std::invalid_argument(fmt::format("ExactSum: {} digits, not {}", digits.size(), kDigits));
  ExactSum s;
  for (int k = 0; k < kDigits; ++k) s.digit_[k] = static_cast<std::int64_t>(digits[k]);
  return s;
}

double ExactSum::value() const {
  const auto d = normalized();
  double v = static_cast<double>(d[kDigits - 1]);
  for (int k = kDigits - 2; k >= 0; --k) v = v * 0x1p32 + static_cast<double>(d[k]);
  return std::ldexp(v, -kFractionBits);
}

ExactSum exact_sum(std::span<const double> terms) {
  ExactSum sum;
  for (const double t : terms) sum += t;
  return sum;
}

void ExactSum::allreduce(std::span<ExactSum> sums, MPI_Comm comm) {
  static_assert(sizeof(ExactSum) == kDigits * sizeof(std::int64_t));
  MPI_Allreduce(MPI_IN_PLACE, sums.data(), static_cast<int>(sums.size()) * kDigits, MPI_INT64_T, MPI_SUM, comm);
}

}  // namespace crnfrac
