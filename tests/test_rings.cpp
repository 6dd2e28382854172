// Ring statistics on known networks: the honeycomb, a strip, a Stone-Wales defect, and the
// Euler and Weaire sum rules on a bond-switched torus.
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "crnfrac/crn.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/rings.hpp"

using namespace crnfrac;

TEST(Rings, HoneycombTorusIsAllHexagons) {
  for (Orientation o : {Orientation::zigzag, Orientation::armchair}) {
    const Network net = make_honeycomb({.width = 16, .length = 12, .orientation = o, .periodic_y = true});
    const RingStatistics s = ring_statistics(net, Model{});
    EXPECT_EQ(s.closed, static_cast<std::int64_t>(net.atom_count() / 2));
    EXPECT_EQ(s.open, 0);
    EXPECT_DOUBLE_EQ(s.fraction(6), 1.0);
    EXPECT_DOUBLE_EQ(s.mean, 6.0);
    EXPECT_DOUBLE_EQ(s.mu2, 0.0);
    EXPECT_DOUBLE_EQ(s.neighbour_mean.at(6), 6.0);
    EXPECT_EQ(s.largest_hexagon_patch, s.closed);
    EXPECT_EQ(s.crystalline_hexagons, s.closed);
    EXPECT_EQ(s.largest_crystallite, s.closed);
    EXPECT_NEAR(s.rms_angle_deviation_deg, 0.0, 1e-5);
    EXPECT_NEAR(s.rms_bond_deviation, 0.0, 1e-12);
    EXPECT_EQ(s.coordination[3], static_cast<std::int64_t>(net.atom_count()));
    EXPECT_EQ(s.crossing_bonds, 0);
  }
}

TEST(Rings, StripExcludesTheOpenBoundaryFaces) {
  const Network net = make_honeycomb({.width = 20, .length = 12});
  const RingStatistics s = ring_statistics(net, Model{});
  EXPECT_GT(s.open, 0);
  EXPECT_DOUBLE_EQ(s.fraction(6), 1.0);
  // 20 levels = 10 zigzag rows; a hexagon spans 3 rows (2a high), so 8 rows of 12 hexagons.
  EXPECT_EQ(s.closed, 8 * 12);
  EXPECT_EQ(s.coordination[1], 2 * 12);  // the grip levels hang on their vertical bonds
  // The top and bottom hexagon rows border open faces: only the 6 rows between are crystalline.
  EXPECT_EQ(s.crystalline_hexagons, 6 * 12);
  EXPECT_EQ(s.largest_crystallite, s.closed);
}

TEST(Rings, StoneWalesDefectAndSumRules) {
  SwitchNetwork sw(make_honeycomb({.width = 24, .length = 16, .periodic_y = true}));
  Switch s;
  ASSERT_EQ(sw.check(100, 0, true, {}, s), SwitchVerdict::ok);
  CrnOptions o;
  SwitchMonteCarlo mc(sw, Model{}, o);
  ASSERT_TRUE(mc.attempt(100, 0, true, 1e9, 0.5).accepted);
  mc.relax_globally();
  const RingStatistics r = ring_statistics(sw.network(), Model{});
  EXPECT_EQ(r.count.at(5), 2);
  EXPECT_EQ(r.count.at(7), 2);
  EXPECT_EQ(r.count.at(6), 24 * 16 / 2 - 4);
  EXPECT_DOUBLE_EQ(r.mean, 6.0);
  EXPECT_NEAR(r.mu2, 4.0 / (24 * 16 / 2), 1e-12);
  EXPECT_NEAR(r.weaire_sum, 36.0 + r.mu2, 1e-12);
  EXPECT_EQ(r.largest_hexagon_patch, 24 * 16 / 2 - 4);
  // Only the hexagons bordering the 5-7-7-5 quartet lose crystallinity; they still border the rest.
  const Rings rings = find_rings(sw.network());
  std::set<std::int32_t> bordering;
  for (std::size_t q = 0; q < rings.atoms.size(); ++q)
    if (rings.atoms[q].size() != 6)
      for (std::int32_t n : rings.neighbours[q])
        if (rings.atoms[n].size() == 6) bordering.insert(n);
  EXPECT_EQ(bordering.size(), 10u);  // 24 edges of the quartet, 5 shared inside, 4 hexagons touching two defect rings
  EXPECT_EQ(r.crystalline_hexagons, 24 * 16 / 2 - 4 - 10);
  EXPECT_EQ(r.largest_crystallite, 24 * 16 / 2 - 4);
  EXPECT_EQ(r.crossing_bonds, 0);
  // The fitted line reproduces the weighted means: sum_n P(n) (slope n + intercept) = sum P(n) n m(n).
  EXPECT_NEAR(r.aboav_slope * r.mean + r.aboav_intercept, r.weaire_sum, 1e-9);
  EXPECT_NEAR(r.aboav_A, 6.0 - r.aboav_slope, 1e-15);
}

TEST(Rings, WeaireSumRuleOnARandomisedTorus) {
  SwitchNetwork sw(make_honeycomb({.width = 32, .length = 20, .periodic_y = true}));
  CrnOptions o;
  o.local_radius = 3;
  SwitchMonteCarlo mc(sw, Model{}, o);
  std::mt19937_64 rng(5);
  for (int t = 0; t < 400; ++t)
    mc.attempt(static_cast<std::int32_t>(rng() % sw.atom_count()), static_cast<int>(rng() % 3), rng() % 2 == 0, 3.0, 0.5);
  const RingStatistics r = ring_statistics(sw.network(), Model{});
  EXPECT_GT(r.mu2, 0.1);
  EXPECT_DOUBLE_EQ(r.mean, 6.0);
  EXPECT_NEAR(r.weaire_sum, 36.0 + r.mu2, 1e-10);
  EXPECT_LT(r.fraction(6), 0.9);
}

TEST(Crossings, SegmentTestAndDetection) {
  EXPECT_TRUE(segments_cross({0, 0}, {2, 2}, {0, 2}, {2, 0}));
  EXPECT_FALSE(segments_cross({0, 0}, {1, 1}, {2, 0}, {3, 1}));
  EXPECT_FALSE(segments_cross({0, 0}, {2, 0}, {1, 0.5}, {1, 3}));
  Network net = make_honeycomb({.width = 16, .length = 12, .periodic_y = true});
  // Push one atom through the opposite side of its hexagon.
  const Adjacency adj = build_adjacency(net);
  const std::int32_t atom = 50, nb = adj.neighbour[adj.offset[atom]];
  net.position[atom] += 2.2 * net.box.minimum_image(net.position[nb] - net.position[atom]);
  EXPECT_GT(count_crossing_bonds(net), 0);
}
