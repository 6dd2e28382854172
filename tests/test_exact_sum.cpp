// Order-independent sums: the same terms in any order, split over any number of ranks, give
// bitwise the same total, and that total is the exact sum to the fixed point's resolution.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "crnfrac/exact_sum.hpp"
#include "crnfrac/parallel.hpp"

namespace crnfrac {
namespace {

// Mixed signs over 18 decades, as the per-atom energies of a strip with a crack.
std::vector<double> mixed_terms(std::size_t n) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> decade(-12.0, 6.0), unit(-1.0, 1.0);
  std::vector<double> t(n);
  for (auto& x : t) x = unit(rng) * std::pow(10.0, decade(rng));
  return t;
}

TEST(ExactSum, OrderDoesNotChangeTheSum) {
  auto terms = mixed_terms(20000);
  const double forward = exact_sum(terms).value();
  std::reverse(terms.begin(), terms.end());
  EXPECT_EQ(exact_sum(terms).value(), forward);
  std::shuffle(terms.begin(), terms.end(), std::mt19937_64(7));
  EXPECT_EQ(exact_sum(terms).value(), forward);
  double naive_forward = 0.0, naive_shuffled = 0.0;  // (plain summation does depend on the order)
  for (double x : mixed_terms(20000)) naive_forward += x;
  for (double x : terms) naive_shuffled += x;
  EXPECT_NE(naive_forward, naive_shuffled);
}

TEST(ExactSum, CancellationLosesNothing) {
  ExactSum s;
  for (double x : {1e16, 1.0, -1e16, 0.5, 3e-20, -3e-20}) s += x;
  EXPECT_EQ(s.value(), 1.5);  // plain summation gives 0 or 2
  ExactSum tiny;
  for (int k = 0; k < 1000; ++k) tiny += 0x1p-96;  // the resolution itself adds up exactly
  EXPECT_EQ(tiny.value(), 1000 * 0x1p-96);
  ExactSum negative;
  negative += -2.75;
  negative += 0.25;
  EXPECT_EQ(negative.value(), -2.5);
}

TEST(ExactSum, AgreesWithACompensatedSum) {
  const auto terms = mixed_terms(20000);
  long double sum = 0.0L, compensation = 0.0L;  // Kahan in extended precision
  for (double x : terms) {
    const long double y = x - compensation, t = sum + y;
    compensation = (t - sum) - y;
    sum = t;
  }
  EXPECT_NEAR(exact_sum(terms).value(), static_cast<double>(sum), 1e-15 * std::fabs(static_cast<double>(sum)));
}

TEST(ExactSum, TermsOutOfRangeAreRefused) {
  ExactSum s;
  EXPECT_THROW(s.add(0x1p62), std::domain_error);
  EXPECT_THROW(s.add(std::nan("")), std::domain_error);
  EXPECT_NO_THROW(s.add(-0x1p61));
}

TEST(ExactSum, RanksShareTheTermsAndAgreeBitwise) {
  const auto terms = mixed_terms(5000);
  const int rank = mpi_rank(), size = mpi_size();
  ExactSum mine[2];
  for (std::size_t i = 0; i < terms.size(); ++i)
    if (static_cast<int>(i % static_cast<std::size_t>(size)) == rank) {
      mine[0] += terms[i];
      mine[1] += -2.0 * terms[i];
    }
  ExactSum::allreduce(mine, MPI_COMM_WORLD);
  ExactSum doubled;
  for (double x : terms) doubled += -2.0 * x;
  EXPECT_EQ(mine[0].value(), exact_sum(terms).value());
  EXPECT_EQ(mine[1].value(), doubled.value());
}

}  // namespace
}  // namespace crnfrac
