// Holding limits of gripped strips: the exact affine limit of the honeycomb, the relaxed check
// catching a planted flaw that the affine check cannot see, and the relaxed limit estimate
// against direct checks on either side of it.
#include <gtest/gtest.h>

#include <cmath>

#include "crnfrac/holding.hpp"
#include "crnfrac/strip.hpp"
#include "crnfrac/lattice.hpp"

using namespace crnfrac;

namespace {

constexpr double kTolerance = 1e-7;
constexpr int kSteps = 200000;

double grip_width(const Network& strip) {
  const auto [bottom, top] = grip_levels(strip, "strip");
  return top - bottom;
}

// Cuts the `count` vertical bonds crossing the midline nearest to the middle of the strip: a
// short interior crack, whose tips stretch their bonds beyond the uniform strain once relaxed.
Network with_interior_crack(Network strip, int count) {
  const auto [bottom, top] = grip_levels(strip, "strip");
  const double mid = 0.5 * (bottom + top), centre = 0.5 * strip.box.length.x;
  std::vector<std::pair<double, std::size_t>> midline;
  for (std::size_t b = 0; b < strip.bond_count(); ++b) {
    const Vec2 p = strip.position[strip.bonds[b][0]], d = strip.bond_vector(b);
    if (std::min(p.y, p.y + d.y) < mid && std::max(p.y, p.y + d.y) > mid)
      midline.push_back({std::abs(wrap(p.x + 0.5 * d.x, strip.box.length.x) - centre), b});
  }
  std::sort(midline.begin(), midline.end());
  std::vector<std::uint8_t> cut(strip.bond_count(), 0);
  for (int k = 0; k < count; ++k) cut[midline[k].second] = 1;
  std::vector<Bond> kept;
  for (std::size_t b = 0; b < strip.bond_count(); ++b)
    if (!cut[b]) kept.push_back(strip.bonds[b]);
  strip.bonds = kept;
  return strip;
}

}  // namespace

// Vertical bonds of length a reach eps = 1.25 a at y strain 0.25: Delta = W / 4 exactly.
TEST(Holding, HoneycombAffineLimitIsAQuarterOfTheWidth) {
  const Model model;
  const Network strip = make_honeycomb({.width = 42, .length = 16});
  EXPECT_NEAR(affine_holding_limit(strip, model), 0.25 * grip_width(strip), 1e-9);
  const double delta = 0.5 * affine_holding_limit(strip, model);
  const HoldingCheck check = check_holding(strip, derive_angles(strip), model, delta, kTolerance, kSteps);
  EXPECT_TRUE(check.relax_converged);
  EXPECT_TRUE(check.holds());
  EXPECT_NEAR(check.affine_stretch, 1.125 / 1.25, 1e-9);
}

// A 5-bond interior crack leaves every bond's reference vector (so the affine limit) alone, but
// the relaxed strip concentrates the strain at its tips: the relaxed check refuses a driving
// the affine check lets through, and its limit estimate is within 3% of where it refuses.
TEST(Holding, RelaxedCheckRefusesAPlantedFlaw) {
  const Model model;
  const Network intact = make_honeycomb({.width = 42, .length = 32});
  const Network flawed = with_interior_crack(intact, 5);
  const auto angles = derive_angles(flawed);
  const double affine = affine_holding_limit(flawed, model);
  EXPECT_NEAR(affine, affine_holding_limit(intact, model), 1e-9);
  const double delta = 0.7 * affine;
  EXPECT_TRUE(check_holding(intact, derive_angles(intact), model, delta, kTolerance, kSteps).holds());
  const HoldingCheck check = check_holding(flawed, angles, model, delta, kTolerance, kSteps);
  EXPECT_LT(check.affine_stretch, 1.0);
  EXPECT_GT(check.relaxed_stretch, 1.0);
  EXPECT_FALSE(check.holds());
  EXPECT_LT(check.relaxed_limit, delta);
  EXPECT_NEAR(check.limit(), check.relaxed_limit, 0.0);
  EXPECT_TRUE(check_holding(flawed, angles, model, 0.97 * check.relaxed_limit, kTolerance, kSteps).holds());
  EXPECT_FALSE(check_holding(flawed, angles, model, 1.03 * check.relaxed_limit, kTolerance, kSteps).holds());
}
