// The run summary's correlation of rates (corr(dR/dt, dL/dt), corr(dR/dt, v_tip)): the Pearson
// coefficient of known series.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "crnfrac/run_summary.hpp"

namespace crnfrac {
namespace {

TEST(RunSummary, CorrelationOfKnownSeries) {
  const std::vector<double> x{1, 2, 3, 4}, y{1, 3, 2, 4};
  // sum dx dy = 4, sum dx^2 = sum dy^2 = 5: r = 0.8
  EXPECT_NEAR(correlation(x, y), 0.8, 1e-14);
  const std::vector<double> line{3, 5, 7, 9}, falling{4, 3, 2, 1};
  EXPECT_NEAR(correlation(x, line), 1.0, 1e-14);
  EXPECT_NEAR(correlation(x, falling), -1.0, 1e-14);
  // a rate in quadrature with another (sin against cos over whole periods) is uncorrelated
  std::vector<double> s, c;
  for (int k = 0; k < 400; ++k) s.push_back(std::sin(2 * M_PI * k / 100.0)), c.push_back(std::cos(2 * M_PI * k / 100.0));
  EXPECT_NEAR(correlation(s, c), 0.0, 1e-12);
}

TEST(RunSummary, CorrelationIsUnknownForConstantOrShortSeries) {
  const std::vector<double> x{1, 2, 3}, flat{2, 2, 2}, two{1, 2};
  EXPECT_TRUE(std::isnan(correlation(x, flat)));
  EXPECT_TRUE(std::isnan(correlation(two, two)));
}

}  // namespace
}  // namespace crnfrac
