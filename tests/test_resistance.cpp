// Resistor-grid model of the conducting layer: exact values of the intact grid, Rayleigh bounds for a
// straight cut, open circuits, floating islands, the dual vs literal cut rule, the default solver
// against a tight reference, and the same numbers on the ranks of MPI_COMM_WORLD as on one rank.
#include <gtest/gtest.h>
#include <petscsys.h>

#include <cmath>

#include "crnfrac/error.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/resistance.hpp"

namespace crnfrac {
namespace {

ResistorGrid unit_grid(int nx, int ny) {
  ResistorGrid g;
  g.nx = nx, g.ny = ny;
  return g;
}

ResistanceResult solve(const ResistorGrid& grid, const std::vector<Segment>& cracks, MPI_Comm comm = MPI_COMM_WORLD) {
  ResistanceSolver solver(comm, grid);
  return solver.solve(cracks);
}

// Options of the reference solver, prefix tight_: CG + Jacobi at rtol 1e-14.
void set_tight_reference_options() {
  petsc_initialize();
  ASSERT_EQ(PetscOptionsSetValue(nullptr, "-tight_pc_type", "jacobi"), 0);
  ASSERT_EQ(PetscOptionsSetValue(nullptr, "-tight_ksp_rtol", "1e-14"), 0);
}

// The currents through the bus bars' edges equal 1 / R (from the dissipated power) to the solver
// tolerance: they are linear in the potential's error, R quadratic.
void expect_kirchhoff(const ResistanceResult& r) {
  EXPECT_NEAR(r.current_top * r.resistance, 1.0, 1e-5);
  EXPECT_NEAR(r.current_bottom * r.resistance, 1.0, 1e-5);
}

// A straight cut along the grid's middle row whose bonds break in order of x, at time = midpoint x.
std::vector<double> midline_break_times(const Network& net, const ResistorGrid& grid) {
  const double y_cut = grid.origin.y + 0.5 * (grid.ny - 1) * grid.spacing;
  std::vector<double> break_time(net.bond_count(), INFINITY);
  for (std::int32_t b : straight_cut_bonds(net, y_cut, 1e9))
    break_time[b] = 0.5 * (net.position[net.bonds[b][0]].x + net.position[net.bonds[b][1]].x);
  return break_time;
}

// Segments cutting every edge incident to nodes (i, j), i0 <= i < i1, j0 <= j < j1 (unit grid).
std::vector<Segment> remove_nodes(int i0, int i1, int j0, int j1) {
  std::vector<Segment> s;
  for (int j = j0; j <= j1; ++j) s.push_back({{i0 - 0.5, j - 0.5}, {i1 - 0.5, j - 0.5}});
  for (int i = i0; i <= i1; ++i) s.push_back({{i - 0.5, j0 - 0.5}, {i - 0.5, j1 - 0.5}});
  return s;
}

TEST(Resistance, IntactGridIsColumnsInSeriesAndParallel) {
  for (auto [nx, ny] : {std::pair{1, 2}, {3, 2}, {7, 5}, {40, 31}, {13, 60}}) {
    const ResistanceResult r = solve(unit_grid(nx, ny), {});
    const double r0 = static_cast<double>(ny - 1) / nx;
    EXPECT_TRUE(r.connected);
    EXPECT_NEAR(r.resistance / r0, 1.0, 1e-12) << nx << " x " << ny;
    EXPECT_NEAR(r.intact_resistance, r0, 1e-15);
    expect_kirchhoff(r);
    EXPECT_EQ(r.removed_edges, 0);
    EXPECT_EQ(r.pinned_nodes, 0);
  }
}

TEST(Resistance, GridCoversTheBoundingBoxCentred) {
  const std::vector<Vec2> points{{1.0, 2.0}, {10.2, 7.0}, {4.0, 3.0}};
  const ResistorGrid g = grid_covering(points, 0.5);
  EXPECT_EQ(g.nx, 20);  // 9.2 / 0.5 = 18.4 cells -> 19 cells
  EXPECT_EQ(g.ny, 11);  // exactly 10 cells
  EXPECT_NEAR(g.origin.x + 0.5 * (g.nx - 1) * g.spacing, 5.6, 1e-12);
  EXPECT_NEAR(g.origin.y, 2.0, 1e-12);
  EXPECT_LE(g.origin.x, 1.0);
  EXPECT_GE(g.node(g.nx - 1, 0).x, 10.2);
}

TEST(Resistance, CompleteHorizontalCutIsAnOpenCircuit) {
  const ResistorGrid g = unit_grid(30, 21);
  const ResistanceResult r = solve(g, {{{-1.0, 10.5}, {30.0, 10.5}}});
  EXPECT_FALSE(r.connected);
  EXPECT_TRUE(std::isinf(r.resistance) && r.resistance > 0);
  EXPECT_EQ(r.current_top, 0.0);
  EXPECT_EQ(r.removed_edges, 30);
  // Leaving one column open gives a finite resistance again, above the fully cut-off bounds.
  const ResistanceResult open = solve(g, {{{-1.0, 10.5}, {28.5, 10.5}}});
  EXPECT_TRUE(open.connected);
  EXPECT_GT(open.resistance, 19.0 / 30 + 1.0);
  EXPECT_LE(open.resistance, 20.0 / 1 + 1e-9);
}

// Rayleigh monotonicity: shorting every row gives (ny - 2) / nx + 1 / (nx - n) from below;
// removing the n cut columns entirely gives (ny - 1) / (nx - n) from above, i.e. R0 Lx / (Lx - l).
TEST(Resistance, CutFromTheLeftGrowsBetweenRayleighBoundsAndDiverges) {
  const int nx = 41, ny = 31;
  const ResistorGrid g = unit_grid(nx, ny);
  ResistanceSolver solver(MPI_COMM_WORLD, g);
  double previous = g.intact_resistance();
  for (int n : {0, 5, 10, 20, 30, 36, 40}) {
    const std::vector<Segment> cut{{{-1.0, 15.5}, {n - 0.5, 15.5}}};
    const ResistanceResult r = solver.solve(n > 0 ? cut : std::vector<Segment>{});
    const double lower = (ny - 2.0) / nx + 1.0 / (nx - n), upper = (ny - 1.0) / (nx - n);
    EXPECT_EQ(r.removed_edges, n);
    EXPECT_GE(r.resistance, lower * (1 - 1e-10)) << n;
    EXPECT_LE(r.resistance, upper * (1 + 1e-10)) << n;
    if (n > 0) {
      EXPECT_GT(r.resistance, previous) << n;
    }
    previous = r.resistance;
  }
  EXPECT_GT(previous, 1.0 + 29.0 / 41);  // one edge left: at least that resistor in series
}

TEST(Resistance, HistoryOfABreakSequenceIsTheSolveOfEachBrokenSet) {
  // A straight midline cut whose bonds break in order of x, at time = midpoint x: at every sampled
  // time the history gives the resistance of exactly the bonds broken by then, solves only when
  // that set changed, and never decreases (cutting conductors cannot lower R).
  const Network net = make_honeycomb({.width = 22, .length = 24});
  const ResistorGrid grid = grid_covering(net.position, default_grid_spacing(net));
  const std::vector<double> break_time = midline_break_times(net, grid);
  const std::vector<double> times{-1.0, 10.0, 10.0, 30.0, 45.0, 60.0, 1e9};
  const ResistanceHistory h = resistance_history(MPI_COMM_WORLD, net, break_time, times, CutRule::dual);
  ASSERT_EQ(h.time, times);
  EXPECT_EQ(h.intact_resistance, grid.intact_resistance());
  EXPECT_NEAR(h.resistance.front(), h.intact_resistance, 1e-10 * h.intact_resistance);
  EXPECT_EQ(h.resistance[1], h.resistance[2]);
  EXPECT_EQ(h.solves, 6);
  for (std::size_t k = 0; k < times.size(); ++k) {
    std::vector<std::int32_t> broken;
    for (std::size_t b = 0; b < break_time.size(); ++b)
      if (break_time[b] <= times[k]) broken.push_back(static_cast<std::int32_t>(b));
    const double direct = solve(grid, crack_segments(net, broken, CutRule::dual)).resistance;
    if (std::isinf(direct)) {
      EXPECT_TRUE(std::isinf(h.resistance[k])) << k;
    } else {
      EXPECT_NEAR(h.resistance[k], direct, 1e-9 * direct) << k;
    }
    if (k > 0) {
      EXPECT_GE(h.resistance[k], h.resistance[k - 1] * (1 - 1e-10)) << k;
    }
  }
  EXPECT_TRUE(std::isinf(h.resistance.back()));  // cut through
}

TEST(Resistance, FloatingIslandEqualsRemovingItsNodes) {
  const ResistorGrid g = unit_grid(25, 25);
  // A closed square loop around nodes 8..15 x 8..15.
  const std::vector<Segment> loop{{{7.5, 7.5}, {15.5, 7.5}}, {{15.5, 7.5}, {15.5, 15.5}},
                                  {{15.5, 15.5}, {7.5, 15.5}}, {{7.5, 15.5}, {7.5, 7.5}}};
  const ResistanceResult island = solve(g, loop);
  const ResistanceResult removed = solve(g, remove_nodes(8, 16, 8, 16));
  EXPECT_EQ(island.removed_edges, 4 * 8);
  EXPECT_EQ(island.pinned_nodes, 64);
  EXPECT_EQ(removed.pinned_nodes, 64);
  EXPECT_NEAR(island.resistance / removed.resistance, 1.0, 1e-10);
  EXPECT_GT(island.resistance, g.intact_resistance() * 1.01);
  expect_kirchhoff(island);
}

// A pocket cut off except towards the top bus bar hangs on the bar: it is solved for (V = 1 there,
// not pinned) and carries no current, so R is that of the grid without the pocket's nodes.
TEST(Resistance, PocketOnOneBusBarCarriesNoCurrent) {
  const ResistorGrid g = unit_grid(20, 20);
  const std::vector<Segment> pocket{{{4.5, 19.5}, {4.5, 10.5}}, {{4.5, 10.5}, {9.5, 10.5}}, {{9.5, 10.5}, {9.5, 19.5}}};
  const ResistanceResult r = solve(g, pocket);
  const ResistanceResult removed = solve(g, remove_nodes(5, 10, 11, 19));
  EXPECT_TRUE(r.connected);
  EXPECT_EQ(r.pinned_nodes, 0);
  EXPECT_EQ(removed.pinned_nodes, 5 * 8);
  expect_kirchhoff(r);
  EXPECT_NEAR(r.resistance / removed.resistance, 1.0, 1e-10);
}

// Touching cases are decided as if the grid were shifted by (e, e^2): a cut lying on a grid row
// removes the vertical edges below that row, never both sides of it nor the row's own edges.
TEST(Resistance, SegmentAlongAGridLineCutsOneSide) {
  const ResistorGrid g = unit_grid(10, 10);
  const ResistanceResult r = solve(g, {{{2.0, 5.0}, {6.0, 5.0}}});  // through nodes (2..6, 5)
  EXPECT_EQ(r.removed_edges, 4);  // below nodes 2..5: the shifted node 6 lies past the end
  const ResistanceResult shifted = solve(g, {{{2.0, 4.999}, {6.0, 4.999}}});
  EXPECT_NEAR(r.resistance / shifted.resistance, 1.0, 1e-10);
  // Two segments meeting at a grid node leave no gap there.
  const ResistanceResult joined = solve(g, {{{-1.0, 4.0}, {5.0, 5.0}}, {{5.0, 5.0}, {10.0, 4.0}}});
  EXPECT_FALSE(joined.connected);
}

// The default solver (CG preconditioned by the updated factor, R from the dissipated power) gives R
// of a grid with a long slit, islands and slanted cuts to 1e-10 of CG + Jacobi at rtol 1e-14, solve
// after solve of a growing slit with warm starts, on the ranks of MPI_COMM_WORLD; R read off the
// factor (no KSP solve) agrees with it to 1e-12.
TEST(Resistance, DefaultSolverMatchesATightJacobiReference) {
  set_tight_reference_options();
  const ResistorGrid g = unit_grid(96, 61);
  ResistanceSolver fast(MPI_COMM_WORLD, g), tight(MPI_COMM_WORLD, g, "tight_");
  std::vector<Segment> cracks = remove_nodes(70, 74, 40, 44);  // a floating island
  for (int k = 0; k < 8; ++k) cracks.push_back({{10.3 + 9 * k, 8.2 + 3 * (k % 4)}, {14.1 + 9 * k, 11.7}});
  for (double tip : {20.0, 45.0, 70.0, 88.0}) {
    cracks.push_back({{-1.0, 30.5}, {tip, 30.5}});
    const ResistanceResult r = fast.solve(cracks), reference = tight.solve(cracks);
    EXPECT_GT(reference.iterations, 5 * r.iterations) << tip;
    EXPECT_NEAR(r.resistance / reference.resistance, 1.0, 1e-10) << tip;
    EXPECT_GT(r.relative(), 1.0 + tip / 200.0) << tip;
    const ResistanceResult schur = fast.solve(cracks, ResistanceSolver::Output::resistance);
    EXPECT_EQ(schur.iterations, 0) << tip;
    EXPECT_NEAR(schur.resistance / r.resistance, 1.0, 1e-12) << tip;
  }
}

// The factor updated edge by edge (no new factorisation) through cuts that grow, islands that form
// and vanish and edges that come back, against a tight CG + Jacobi reference of each state: its
// last pivot gives R to 1e-11, and CG with it as preconditioner converges in one iteration.
TEST(Resistance, UpdatedFactorFollowsCutsIslandsAndRepairs) {
  set_tight_reference_options();
  const ResistorGrid g = unit_grid(120, 90);
  ResistanceSolver factor(MPI_COMM_WORLD, g), tight(MPI_COMM_WORLD, g, "tight_");
  const std::vector<Segment> slit{{{-1.0, 44.5}, {70.3, 47.2}}}, island = remove_nodes(80, 86, 30, 37);
  std::vector<Segment> both = slit;
  both.insert(both.end(), island.begin(), island.end());
  std::vector<Segment> near_through = both;
  near_through.push_back({{70.3, 47.2}, {118.5, 45.1}});  // leaves one column of edges
  const std::vector<std::vector<Segment>> states{{}, slit, both, island, near_through, slit};
  std::int64_t updates = 0;
  for (std::size_t k = 0; k < states.size(); ++k) {
    const ResistanceResult r = factor.solve(states[k], ResistanceSolver::Output::resistance);
    const ResistanceResult reference = tight.solve(states[k]);
    ASSERT_TRUE(reference.connected) << k;
    EXPECT_NEAR(r.resistance / reference.resistance, 1.0, 1e-11) << k;
    EXPECT_EQ(r.factorisations, k == 0 ? 1 : 0) << k;
    updates += r.factor_updates;
    EXPECT_EQ(factor.solve(states[k]).iterations, 1) << k;
  }
  EXPECT_GT(updates, 200);
}

// The multigrid whose interpolation comes from the cut operator (-res_pc_type mg), on cuts that
// a geometric (bilinear) interpolation gets wrong: a straight cut between two rows, an island inside
// a cut, a strip severed but for one edge. Each solve starts cold and gives R to 1e-10 of CG + Jacobi
// at rtol 1e-14 within a few V-cycles, as on the intact grid (bilinear weights across the cut would
// need several times as many: docs/dev/2026-12-20-resistance-multigrid.md).
TEST(Resistance, CutMultigridMatchesATightReferenceInFewIterations) {
  set_tight_reference_options();
  ASSERT_EQ(PetscOptionsSetValue(nullptr, "-mg_pc_type", "mg"), 0);
  const ResistorGrid g = unit_grid(101, 64);
  const Segment straight{{-1.0, 31.5}, {62.3, 31.5}};
  std::vector<Segment> island = remove_nodes(40, 47, 12, 17);
  island.push_back(straight);
  const std::vector<std::vector<Segment>> cases{
      {},
      {straight},
      island,
      {{{-1.0, 20.5}, {99.5, 20.5}}},                            // one edge left, at the right end
      {{{-1.0, 40.5}, {49.5, 40.5}}, {{50.5, 40.5}, {102.0, 40.5}}},  // one edge left, in the middle
  };
  for (std::size_t k = 0; k < cases.size(); ++k) {
    ResistanceSolver fast(MPI_COMM_WORLD, g, "mg_"), tight(MPI_COMM_WORLD, g, "tight_");
    const ResistanceResult r = fast.solve(cases[k]), reference = tight.solve(cases[k]);
    EXPECT_NEAR(r.resistance / reference.resistance, 1.0, 1e-10) << k;
    EXPECT_GT(r.iterations, 1) << k;  // not the factor
    EXPECT_LE(r.iterations, 8) << k;
    EXPECT_GT(reference.iterations, 10 * r.iterations) << k;
  }
}

// R(t) of a history solved on all ranks equals the one solved on one rank, bit for bit: the factor
// sees the same natural-order matrix on any number of ranks.
TEST(Resistance, HistoryIsIndependentOfTheRankCount) {
  const Network net = make_honeycomb({.width = 22, .length = 40});
  const std::vector<double> break_time =
      midline_break_times(net, grid_covering(net.position, default_grid_spacing(net)));
  std::vector<double> times;
  for (double t = 0.0; t < 210.0; t += 10.0) times.push_back(t);  // the strip is 240 long
  const ResistanceHistory world = resistance_history(MPI_COMM_WORLD, net, break_time, times);
  const ResistanceHistory self = resistance_history(MPI_COMM_SELF, net, break_time, times);
  ASSERT_EQ(world.resistance.size(), self.resistance.size());
  EXPECT_GT(world.resistance.back(), 2.0 * world.intact_resistance);
  for (std::size_t k = 0; k < times.size(); ++k) EXPECT_EQ(world.resistance[k], self.resistance[k]) << k;
  EXPECT_EQ(world.solves, self.solves);
  EXPECT_EQ(world.iterations, 0);
  EXPECT_EQ(world.factorisations, 1);
  EXPECT_GT(world.factor_updates, world.solves);
  EXPECT_EQ(world.factor_updates, self.factor_updates);
  EXPECT_GT(world.cpu_seconds, 0.0);
}

TEST(Resistance, SameResultOnAllRanksAsOnOne) {
  const ResistorGrid g = unit_grid(37, 29);
  std::vector<Segment> cracks;
  for (int k = 0; k < 12; ++k) {  // scattered slanted cuts and one long one
    const double x = 3.1 * k, y = 4.0 + 1.7 * (k % 9);
    cracks.push_back({{x, y}, {x + 2.3, y + 1.1 * ((k % 3) - 1)}});
  }
  cracks.push_back({{-1.0, 14.2}, {20.3, 13.7}});
  const ResistanceResult world = solve(g, cracks, MPI_COMM_WORLD);
  const ResistanceResult self = solve(g, cracks, MPI_COMM_SELF);
  EXPECT_EQ(world.removed_edges, self.removed_edges);
  EXPECT_EQ(world.pinned_nodes, self.pinned_nodes);
  EXPECT_NEAR(world.resistance / self.resistance, 1.0, 1e-10);
  EXPECT_GT(world.resistance, g.intact_resistance());
}

TEST(Resistance, BisectorSegmentsAndTheirPeriodicImages) {
  Network net;
  net.box.length = {10.0, 10.0};
  net.box.periodic = {true, false};
  net.position = {{1.0, 1.0}, {1.0, 3.0}, {9.0, 5.0}, {1.0, 5.0}};
  net.bonds = {{0, 1}, {2, 3}};  // bond 1 crosses the periodic x boundary
  const std::vector<std::int32_t> broken{0, 1};
  const auto dual = crack_segments(net, broken, CutRule::bisector);
  ASSERT_EQ(dual.size(), 6u);  // each with its images at -Lx and +Lx
  EXPECT_NEAR(dual[0].a.x, 1.0 + std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(dual[0].b.x, 1.0 - std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(dual[0].a.y, 2.0, 1e-12);
  EXPECT_NEAR(dual[2].a.x, 11.0 + std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(dual[3].a.x, 10.0, 1e-12);  // beside atom 2 ...
  EXPECT_NEAR(dual[4].a.x, 0.0, 1e-12);   // ... and its image beside atom 3
  EXPECT_NEAR(dual[3].a.y, 5.0 - std::sqrt(3.0), 1e-12);
  const auto literal = crack_segments(net, broken, CutRule::literal);
  ASSERT_EQ(literal.size(), 6u);
  EXPECT_EQ(literal[0].a, (Vec2{1.0, 1.0}));
  EXPECT_EQ(literal[0].b, (Vec2{1.0, 3.0}));
  EXPECT_EQ(literal[3].b, (Vec2{11.0, 5.0}));
  EXPECT_THROW(crack_segments(net, std::vector<std::int32_t>{2}, CutRule::bisector), InputError);
}

// A zigzag honeycomb cut along its midline breaks bonds parallel to the current: their dual edges
// separate the bus bars, the bonds themselves cut no current line.
TEST(Resistance, DualRuleCutsCurrentParallelToBrokenBonds) {
  HoneycombSpec spec;
  spec.width = 10;  // an odd number of rows below the midline: it crosses the vertical bonds
  spec.length = 10;
  const Network net = make_honeycomb(spec);
  const ResistorGrid g = grid_covering(net.position, 0.5 * spec.a);
  const double y_mid = g.origin.y + 0.5 * (g.ny - 1) * g.spacing;
  const auto through = straight_cut_bonds(net, y_mid, 1e9);
  ASSERT_EQ(through.size(), 10u);
  for (std::int32_t b : through) EXPECT_NEAR(std::abs(net.bond_vector(b).x), 0.0, 1e-12);
  const ResistanceResult dual = solve(g, crack_segments(net, through, CutRule::dual));
  const ResistanceResult literal = solve(g, crack_segments(net, through, CutRule::literal));
  EXPECT_FALSE(dual.connected);
  EXPECT_TRUE(literal.connected);
  EXPECT_LT(literal.relative(), 1.05);

  const double lx = g.node(g.nx - 1, 0).x - g.origin.x;
  const auto half = straight_cut_bonds(net, y_mid, g.origin.x + 0.5 * lx);
  const ResistanceResult dual_half = solve(g, crack_segments(net, half, CutRule::dual));
  const ResistanceResult literal_half = solve(g, crack_segments(net, half, CutRule::literal));
  // Rayleigh bounds for the n grid columns under the cut (x < l): rows shorted, columns removed.
  int n = 0;
  while (g.node(n, 0).x < 4.5 * std::sqrt(3.0) * spec.a) ++n;
  const double lower = ((g.ny - 2.0) / g.nx + 1.0 / (g.nx - n)) / g.intact_resistance();
  EXPECT_GT(dual_half.relative(), lower);
  EXPECT_LT(dual_half.relative(), static_cast<double>(g.nx) / (g.nx - n));
  EXPECT_LT(literal_half.relative(), 1.0 + 0.5 * (dual_half.relative() - 1.0));
}

// In a perfect honeycomb the segment between the centroids of the two rings sharing a bond is its
// perpendicular bisector of length sqrt(3) a; bonds on the strip's edges mirror their one ring.
TEST(Resistance, RingDualEdgesOfAHoneycombAreTheBisectors) {
  HoneycombSpec spec;
  spec.width = 8;
  spec.length = 6;
  const Network net = make_honeycomb(spec);
  const auto dual = bond_segments(net, CutRule::dual), bisector = bond_segments(net, CutRule::bisector);
  ASSERT_EQ(dual.size(), net.bond_count());
  for (std::size_t b = 0; b < net.bond_count(); ++b) {
    const Segment d = dual[b], s = bisector[b];
    const double same = std::max(norm(d.a - s.a), norm(d.b - s.b)), swapped = std::max(norm(d.a - s.b), norm(d.b - s.a));
    EXPECT_LT(std::min(same, swapped), 1e-9) << "bond " << b;
  }
}

// Randomly displaced atoms: the bisectors of consecutive broken bonds no longer meet, but their
// ring dual edges share the ring centroids, so a cut through the sample is still an open circuit.
TEST(Resistance, RingDualEdgesCloseTheBarrierInADisorderedNetwork) {
  HoneycombSpec spec;
  spec.width = 14;
  spec.length = 16;
  Network net = make_honeycomb(spec);
  for (std::size_t i = 0; i < net.atom_count(); ++i) {  // deterministic pseudo-random offsets, |d| < 0.2 a
    const double u = std::sin(12.9898 * i + 1.0) * 43758.5453, v = std::sin(78.233 * i + 2.0) * 12345.6789;
    net.position[i] += 0.2 * spec.a * Vec2{u - std::floor(u) - 0.5, v - std::floor(v) - 0.5};
  }
  const ResistorGrid g = grid_covering(net.position, 0.25 * spec.a);
  const double y_mid = g.origin.y + 0.5 * (g.ny - 1) * g.spacing;
  const auto through = straight_cut_bonds(net, y_mid, 1e9);
  const ResistanceResult dual = solve(g, crack_segments(net, through, CutRule::dual));
  EXPECT_FALSE(dual.connected);
  EXPECT_TRUE(solve(g, crack_segments(net, through, CutRule::bisector)).connected);  // leaks
  const auto half = straight_cut_bonds(net, y_mid, g.origin.x + 0.5 * (g.nx - 1) * g.spacing);
  const ResistanceResult partial = solve(g, crack_segments(net, half, CutRule::dual));
  EXPECT_TRUE(partial.connected);
  EXPECT_GT(partial.relative(), 1.1);
}

}  // namespace
}  // namespace crnfrac
