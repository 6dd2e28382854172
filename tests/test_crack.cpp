// Crack measurements on prescribed break histories, where v, L(t) and the branches are known.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "crnfrac/crack.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/lattice.hpp"

using namespace crnfrac;

namespace {

struct StraightCrack {
  Network net = make_honeycomb({.width = 22, .length = 80});
  std::vector<double> when = std::vector<double>(net.bond_count(), kIntact);
  std::vector<std::uint8_t> seed = std::vector<std::uint8_t>(net.bond_count(), 0);
  double y_mid = 0.5 * net.box.length.y;

  Vec2 midpoint(std::size_t b) const { return net.position[net.bonds[b][0]] + 0.5 * net.bond_vector(b); }

  // Seed the midline bonds with x < x_seed; the rest of the midline breaks at speed v.
  StraightCrack(double x_seed, double v) {
    for (std::size_t b = 0; b < net.bond_count(); ++b) {
      const Vec2 m = midpoint(b);
      if (std::abs(m.y - y_mid) > 1e-9) continue;
      if (m.x < x_seed) seed[b] = 1;
      else when[b] = (m.x - x_seed) / v;
    }
  }

  // Free left and right ends, as fracture runs cut them: the bonds closing the periodic x
  // boundary removed (otherwise the crack's far end is linked to the seed across it).
  void open_ends() {
    std::vector<Bond> kept;
    std::vector<double> kept_when;
    std::vector<std::uint8_t> kept_seed;
    for (std::size_t b = 0; b < net.bond_count(); ++b) {
      const Vec2 d = net.position[net.bonds[b][1]] - net.position[net.bonds[b][0]];
      if (std::abs(d.x) > 0.5 * net.box.length.x) continue;
      kept.push_back(net.bonds[b]), kept_when.push_back(when[b]), kept_seed.push_back(seed[b]);
    }
    net.bonds = std::move(kept), when = std::move(kept_when), seed = std::move(kept_seed);
    net.box.periodic[0] = false;
  }
};

}  // namespace

TEST(Crack, StraightZigzagCrackHasExactVelocityAndSurfaceRate) {
  const double v = 1.1;
  StraightCrack c(60.0, v);
  const CrackReport r = measure_crack(c.net, c.when, c.seed, 400.0, {});
  EXPECT_NEAR(r.v, v, 1e-9);
  EXPECT_LT(r.v_err, 1e-9);
  EXPECT_NEAR(r.W, c.net.box.length.y, 1e-9);
  EXPECT_GT(r.window_x0, r.x_seed_tip + r.W - 1e-9);
  EXPECT_EQ(r.broken_off_midline, 0);
  EXPECT_TRUE(r.branches.empty());
  EXPECT_EQ(r.outcome, CrackOutcome::through);
  // One vertical bond per sqrt(3) a along a zigzag midline: dL/dt = eps v / (sqrt(3) a).
  EXPECT_NEAR(r.length_rate_mean / v, 5.0 / (std::sqrt(3.0) * 4.0), 0.02);
}

// A crack that stops for a while and runs on: the fitted v drops, and the pause is reported with
// where and when it began (the gap between two advances of the tip: the pause plus one bond spacing).
TEST(Crack, TemporaryArrestIsTheLongestPauseOfTheTip) {
  const double v = 1.1, x_pause = 190.0, pause = 50.0;
  StraightCrack c(60.0, v);
  double x_before = -INFINITY;
  for (std::size_t b = 0; b < c.when.size(); ++b) {
    if (c.when[b] == kIntact) continue;
    if (c.midpoint(b).x > x_pause) c.when[b] += pause;
    else x_before = std::max(x_before, c.midpoint(b).x);
  }
  const CrackReport r = measure_crack(c.net, c.when, c.seed, 500.0, {});
  const double spacing = std::sqrt(3.0) * 4.0;
  EXPECT_EQ(r.outcome, CrackOutcome::through);
  EXPECT_NEAR(r.pause_duration, pause + spacing / v, 1e-9);
  EXPECT_NEAR(r.pause_x, x_before, 1e-9);
  EXPECT_NEAR(r.pause_t0, (x_before - 60.0) / v, 1e-9);
  EXPECT_LT(r.v, 0.9 * v);
  const StraightCrack steady(60.0, v);
  EXPECT_NEAR(measure_crack(steady.net, steady.when, steady.seed, 400.0, {}).pause_duration, spacing / v, 1e-9);
}

namespace {

// The broken midline bond nearest x.
std::size_t midline_bond_near(const StraightCrack& c, double x) {
  std::size_t best = 0;
  double best_d = INFINITY;
  for (std::size_t b = 0; b < c.when.size(); ++b)
    if (c.when[b] != kIntact && std::abs(c.midpoint(b).x - x) < best_d) best = b, best_d = std::abs(c.midpoint(b).x - x);
  return best;
}

}  // namespace

// A crack whose link-up bond breaks only after the crack ahead of it has run (damage that ran
// ahead of the tip and became the crack): the main tip follows that crack from when it broke.
TEST(Crack, DamageAheadThatBecomesTheCrackIsTheTipFromWhenItBroke) {
  const double v = 1.1;
  StraightCrack c(60.0, v);
  c.open_ends();
  const CrackReport straight = measure_crack(c.net, c.when, c.seed, 400.0, {});
  double last = 0.0;
  for (double t : c.when)
    if (t != kIntact) last = std::max(last, t);
  c.when[midline_bond_near(c, straight.window_x0 - 5.0)] = last + 50.0;
  const CrackReport r = measure_crack(c.net, c.when, c.seed, 400.0, {});
  EXPECT_FALSE(r.v_from_damage_front);
  EXPECT_NEAR(r.v, v, 1e-9);
  EXPECT_EQ(r.window_points, straight.window_points);
  EXPECT_EQ(r.main_path_bonds, straight.main_path_bonds);
  EXPECT_EQ(r.outcome, CrackOutcome::through);
}

// The demo's pattern (default CRN W 84, 3 Delta_G): the crack forks, a side branch leaves it, and
// the crack runs on beyond one bond that never breaks. The main crack is the one that runs the
// length of the strip; the side branch is its only branch.
TEST(Crack, MainCrackCrossesAnIntactBondWhereASideBranchLeaves) {
  const double v = 1.0;
  StraightCrack c(60.0, v);
  c.open_ends();
  const std::size_t ligament = midline_bond_near(c, 200.0);
  const double x_fork = c.midpoint(ligament).x;
  c.when[ligament] = kIntact;
  int side = 0;
  for (std::size_t b = 0; b < c.net.bond_count(); ++b) {
    const Vec2 m = c.midpoint(b);
    const double dy = m.y - c.y_mid;
    if (dy > 4.5 && dy < 25 && std::abs(m.x - (x_fork - 4 + dy)) < 3.5) c.when[b] = (x_fork - 60.0) / v + dy, ++side;
  }
  ASSERT_GT(side, 3);
  const CrackReport r = measure_crack(c.net, c.when, c.seed, 400.0, {});
  EXPECT_EQ(r.outcome, CrackOutcome::through);
  EXPECT_FALSE(r.v_from_damage_front);
  EXPECT_NEAR(r.v, v, 1e-9);
  EXPECT_GT(r.tip_x_final, r.x_end - r.W / 4);
  // All but the side branch and the last bond, which lies on the open rings of the right end only.
  EXPECT_EQ(r.main_path_bonds, r.broken_total - side - 1);
  ASSERT_GE(r.branches.size(), 1u);
  EXPECT_EQ(r.branches[0].bonds, side);
  EXPECT_FALSE(r.branches[0].reaches_end);
}

// Where the crack ahead is separated from the seed's by more than one intact bond, it is not the
// main crack: the main tip stops at the gap, the crack ahead is a macro-branch, and v, which the
// main tip cannot give, comes from the damage front.
TEST(Crack, CrackBeyondAWiderGapIsABranchAndVComesFromTheDamageFront) {
  const double v = 1.1;
  StraightCrack c(60.0, v);
  c.open_ends();
  const CrackReport straight = measure_crack(c.net, c.when, c.seed, 400.0, {});
  const std::size_t first = midline_bond_near(c, straight.window_x0 - 5.0);
  c.when[first] = kIntact;
  c.when[midline_bond_near(c, c.midpoint(first).x + 7.0)] = kIntact;
  const CrackReport r = measure_crack(c.net, c.when, c.seed, 400.0, {});
  EXPECT_TRUE(r.v_from_damage_front);
  EXPECT_NEAR(r.v, v, 1e-9);
  EXPECT_GE(r.window_points, 5);
  EXPECT_LT(r.tip_x_final, straight.window_x0);
  EXPECT_EQ(r.outcome, CrackOutcome::branched);
}

TEST(Crack, FreeEndedStripFollowsTheCrackFromItsFreeEnd) {
  // As fracture runs cut it: the rings at the ends are open and the first seed bond belongs to no
  // closed ring.
  StraightCrack c(60.0, 1.0);
  c.open_ends();
  const CrackReport r = measure_crack(c.net, c.when, c.seed, 400.0, {});
  EXPECT_NEAR(r.v, 1.0, 1e-9);
  // All but the last bond, which lies on the open rings of the right end only.
  EXPECT_GE(r.main_path_bonds, r.broken_total - 1);
  EXPECT_LE(r.branches.size(), 1u);
  EXPECT_EQ(r.outcome, CrackOutcome::through);
}

TEST(Crack, SideBranchIsFoundAndMeasured) {
  StraightCrack c(60.0, 1.0);
  // A branch of bonds climbing away from the midline around x = 200, broken at t = 150.
  int added = 0;
  for (std::size_t b = 0; b < c.net.bond_count(); ++b) {
    const Vec2 m = c.midpoint(b);
    const double dy = m.y - c.y_mid;
    if (dy > 4.5 && dy < 25 && std::abs(m.x - (200 + dy)) < 3.5) c.when[b] = 150.0, ++added;
  }
  ASSERT_GT(added, 3);
  const CrackReport r = measure_crack(c.net, c.when, c.seed, 400.0, {});
  ASSERT_EQ(r.branches.size(), 1u);
  EXPECT_EQ(r.branches[0].bonds, added);
  EXPECT_FALSE(r.branches[0].reaches_end);
  EXPECT_EQ(r.broken_off_midline, added);
  EXPECT_EQ(r.outcome, CrackOutcome::through);
}

TEST(Crack, StoppedCrackIsArrestedAndARunningOneCutShortIsAnError) {
  StraightCrack c(60.0, 1.0);
  for (std::size_t b = 0; b < c.net.bond_count(); ++b)
    if (c.when[b] > 30.0) c.when[b] = kIntact;
  // Stopped at t = 30 of a run of 400: arrested, v = 0.
  const CrackReport r = measure_crack(c.net, c.when, c.seed, 400.0, {});
  EXPECT_EQ(r.outcome, CrackOutcome::arrested);
  EXPECT_EQ(r.v, 0.0);
  EXPECT_NEAR(r.tip_x_final, 60.0 + 30.0, 8.0);
  EXPECT_LE(r.t_last_advance, 30.0);
  // The same history in a run that ended at t = 32: the tip was still moving, no verdict.
  EXPECT_THROW(measure_crack(c.net, c.when, c.seed, 32.0, {}), InputError);
  // Still moving when the run ended well into the steady window: no verdict either (not an
  // "arrested" crack with a fitted v).
  StraightCrack running(60.0, 1.0);
  for (std::size_t b = 0; b < running.net.bond_count(); ++b)
    if (running.when[b] > 300.0) running.when[b] = kIntact;
  EXPECT_THROW(measure_crack(running.net, running.when, running.seed, 301.0, {}), InputError);
  // ... unless damage ahead of the main tip reached the end zone (the run's stop rule): a bond
  // far ahead, not connected to the crack, breaks just before the end. The crack ran through.
  std::size_t ahead = 0;
  for (std::size_t b = 0; b < running.net.bond_count(); ++b)
    if (running.midpoint(b).x > running.midpoint(ahead).x && std::abs(running.midpoint(b).y - running.y_mid) > 10.0) ahead = b;
  running.when[ahead] = 300.5;
  const CrackReport through = measure_crack(running.net, running.when, running.seed, 301.0, {});
  EXPECT_EQ(through.outcome, CrackOutcome::through);
  EXPECT_NEAR(through.v, 1.0, 0.05);
  EXPECT_LT(through.tip_x_final, 370.0);
  std::vector<std::uint8_t> no_seed(c.net.bond_count(), 0);
  EXPECT_THROW(measure_crack(c.net, c.when, no_seed, 400.0, {}), InputError);
}

TEST(Crack, SampleShorterThanTheTransientIsAnError) {
  StraightCrack c(60.0, 1.0);
  CrackOptions o;
  o.transient_length = 1000.0;
  EXPECT_THROW(measure_crack(c.net, c.when, c.seed, 400.0, o), InputError);
}

TEST(Crack, LineFitRecoversSlopeAndError) {
  const std::vector<double> x{0, 1, 2, 3, 4}, y{1, 3, 5, 7, 9};
  const LineFit f = fit_line(x, y);
  EXPECT_DOUBLE_EQ(f.slope, 2.0);
  EXPECT_DOUBLE_EQ(f.intercept, 1.0);
  EXPECT_NEAR(f.slope_err, 0.0, 1e-12);
}
