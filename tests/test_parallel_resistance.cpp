// The distributed cluster labelling and solve at 1-4 ranks: many islands and open rooms, some
// spanning several ranks' blocks, and cuts that close only across a block boundary give the removed-edge and pinned
// counts and the resistance of the same grid solved on one rank.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "crnfrac/resistance.hpp"

namespace crnfrac {
namespace {

void expect_same_on_world_and_self(const ResistorGrid& grid, const std::vector<Segment>& cracks) {
  ResistanceSolver world(MPI_COMM_WORLD, grid), self(MPI_COMM_SELF, grid);
  const ResistanceResult w = world.solve(cracks), s = self.solve(cracks);
  EXPECT_EQ(w.removed_edges, s.removed_edges);
  EXPECT_EQ(w.pinned_nodes, s.pinned_nodes);
  EXPECT_EQ(w.connected, s.connected);
  if (s.connected) {
    EXPECT_NEAR(w.resistance / s.resistance, 1.0, 1e-10);
  } else {
    EXPECT_TRUE(std::isinf(w.resistance));
  }
}

// Overlapping rectangular loops of all sizes, from single nodes to ones wider than a rank's block;
// three in four have a wall left out (a door), so what lies inside reaches the bus bars only through
// the door, often in another rank's block.
std::vector<Segment> rooms(const ResistorGrid& g) {
  std::vector<Segment> s;
  int k = 0;
  for (int j0 = 2; j0 + 3 < g.ny; j0 += 5)
    for (int i0 = 1; i0 + 2 < g.nx; i0 += 4, ++k) {
      const double x0 = i0 - 0.5, y0 = j0 - 0.5, x1 = x0 + 1 + (k * 5) % 14, y1 = y0 + 1 + (k * 3) % 6;
      const std::array<Segment, 4> walls{{{{x0, y0}, {x1, y0}}, {{x1, y0}, {x1, y1}}, {{x1, y1}, {x0, y1}}, {{x0, y1}, {x0, y0}}}};
      for (int w = 0; w < 4; ++w)
        if (k % 4 == 0 || w != k % 4) s.push_back(walls[w]);
    }
  return s;
}

TEST(ParallelResistance, IslandsAcrossBlocksMatchOneRank) {
  ResistorGrid g;
  g.nx = 53, g.ny = 47;
  const auto cracks = rooms(g);
  expect_same_on_world_and_self(g, cracks);
  ResistanceSolver solver(MPI_COMM_WORLD, g);
  EXPECT_GT(solver.solve(cracks).pinned_nodes, 100);
}

TEST(ParallelResistance, ZigzagCutClosingAcrossBlocksMatchesOneRank) {
  ResistorGrid g;
  g.nx = 48, g.ny = 40;
  g.origin = {-3.0, 2.0};
  g.spacing = 0.75;
  std::vector<Segment> cut;  // a zigzag through grid nodes across the whole width
  for (int k = 0; k < 20; ++k) {
    const Vec2 a = g.node(3 * k - 3, 18 + (k % 2) * 3), b = g.node(3 * k, 18 + ((k + 1) % 2) * 3);
    cut.push_back({a, b});
  }
  expect_same_on_world_and_self(g, cut);
  ResistanceSolver solver(MPI_COMM_WORLD, g);
  EXPECT_FALSE(solver.solve(cut).connected);
  cut.resize(15);  // now ending at column 45 of 0..47: current passes beside it
  expect_same_on_world_and_self(g, cut);
  EXPECT_TRUE(solver.solve(cut).connected);
}

}  // namespace
}  // namespace crnfrac
