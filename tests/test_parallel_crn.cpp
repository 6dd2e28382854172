// Parallel CRN generation over the fixed tiling: the same-coloured tiles' zones never share a
// point; a network generated on every rank of MPI_COMM_WORLD is bitwise the one generated serially
// on MPI_COMM_SELF and a valid CRN (3-coordinated, <n> = 6, Weaire's sum rule, planar); and the
// elastic constants measured across the ranks are bitwise the serial ones; the same with the
// Newton-Krylov closing and elastic relaxations.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "crnfrac/crn.hpp"
#include "crnfrac/crn_tiling.hpp"
#include "crnfrac/elastic.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/resistance.hpp"
#include "crnfrac/rings.hpp"

using namespace crnfrac;

namespace {

// 2,112 atoms: 4 x 2 tiles, so every colour has 2 tiles to share out (and at 3 or 4 ranks
// some ranks have none).
CrnOptions tiled_options() {
  CrnOptions o;
  o.width = 48;
  o.length = 44;
  o.schedule = {.kT_randomise = 0.8, .randomise_switches = 0.4, .randomise_attempt_limit = 10, .kT_final = 0.3,
                .cooling_stages = 1, .stage_attempts = 0.1, .quench_attempts = 0.1, .long_bond_rounds = 2,
                .long_bond_length = 1.06};
  o.final_force_tolerance = 1e-6;
  return o;
}

bool same_network(const Network& a, const Network& b) {
  return a.bonds == b.bonds && a.position.size() == b.position.size() &&
         std::memcmp(a.position.data(), b.position.data(), a.position.size() * sizeof(Vec2)) == 0 &&
         a.box.length.x == b.box.length.x && a.box.length.y == b.box.length.y;
}

// Rank 0's verdict on every rank, so all ranks pass or fail together.
void expect_on_root(bool ok) {
  int flag = ok;
  MPI_Bcast(&flag, 1, MPI_INT, 0, MPI_COMM_WORLD);
  EXPECT_TRUE(flag);
}

}  // namespace

TEST(TileGrid, SameColourZonesAreDisjointAndTilesCoverTheBox) {
  const Network torus = make_honeycomb({.width = 48, .length = 64, .periodic_y = true});
  const double a = Model{}.a, margin = 8 * a;
  const TileGrid grid(torus.box, margin, a, 1, 7);
  ASSERT_EQ(grid.nx(), 6);  // 443 long, 144 high: tiles at least 2 x 8 a + a = 68 across
  ASSERT_EQ(grid.ny(), 2);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ux(0.0, torus.box.length.x), uy(0.0, torus.box.length.y);
  for (int n = 0; n < 20000; ++n) {
    const Vec2 p{ux(rng), uy(rng)};
    const int home = grid.tile_of(p);
    ASSERT_TRUE(grid.in_zone(home, p));
    std::array<int, 4> zones{};
    for (int t = 0; t < grid.count(); ++t) zones[grid.colour(t)] += grid.in_zone(t, p);
    for (int c = 0; c < 4; ++c) ASSERT_LE(zones[c], 1) << "point in two zones of colour " << c;
  }
  // Another sweep moves the tile edges; the seed, not the rank count, decides where.
  const TileGrid next(torus.box, margin, a, 1, 8);
  int moved = 0;
  for (std::size_t i = 0; i < torus.atom_count(); i += 7) moved += grid.tile_of(torus.position[i]) != next.tile_of(torus.position[i]);
  EXPECT_GT(moved, 0);
}

TEST(ParallelGenerate, BitwiseTheSerialNetworkAndAValidCrn) {
  const CrnOptions o = tiled_options();
  CrnRun world;
  world.comm = MPI_COMM_WORLD;
  const CrnResult distributed = generate_crn(o, Model{}, world);
  bool ok = true;
  if (is_root()) {
    const CrnResult serial = generate_crn(o, Model{});
    EXPECT_TRUE(same_network(serial.torus, distributed.torus)) << "the network depends on the rank count";
    EXPECT_EQ(serial.figures, distributed.figures);
    EXPECT_GT(std::get<std::int64_t>(serial.figures.at("accepted")), 500);
    EXPECT_EQ(std::get<std::int64_t>(serial.figures.at("tiles_x")) * std::get<std::int64_t>(serial.figures.at("tiles_y")), 8);
    EXPECT_GT(std::get<std::int64_t>(serial.figures.at("long_bond_pass_accepted")), 0);
    const RingStatistics s = ring_statistics(serial.torus, Model{});
    EXPECT_EQ(s.coordination[3], static_cast<std::int64_t>(serial.torus.atom_count()));
    EXPECT_DOUBLE_EQ(s.mean, 6.0);
    EXPECT_NEAR(s.weaire_sum, 36.0 + s.mu2, 1e-9);
    EXPECT_EQ(s.crossing_bonds, 0);
    EXPECT_GT(s.fraction(5), 0.1);
    EXPECT_LT(s.fraction(6), 0.8);
    ok = !::testing::Test::HasFailure();
  }
  expect_on_root(ok);
}

TEST(ParallelElastic, RankSharedRelaxationsGiveTheSerialConstants) {
  const Network torus = make_honeycomb({.width = 16, .length = 12, .periodic_y = true});
  const ElasticConstants shared = measure_elastic(torus, Model{}, 1e-4, MPI_COMM_WORLD);
  bool ok = true;
  if (is_root()) {
    const ElasticConstants serial = measure_elastic(torus, Model{});
    EXPECT_EQ(std::memcmp(&serial, &shared, sizeof(ElasticConstants)), 0) << "B " << serial.B << " vs " << shared.B;
    EXPECT_NEAR(serial.B, honeycomb_elastic(Model{}).B, 1e-6);
    ok = !::testing::Test::HasFailure();
  }
  expect_on_root(ok);
}

TEST(ParallelNewton, ClosingAndElasticRelaxationsGiveTheSerialBits) {
  petsc_initialize();
  CrnOptions o = tiled_options();
  o.final_force_tolerance = 1e-8;
  o.closing_minimiser = Minimiser::newton;
  CrnRun world;
  world.comm = MPI_COMM_WORLD;
  const CrnResult distributed = generate_crn(o, Model{}, world);
  const ElasticConstants shared = measure_elastic(distributed.torus, Model{}, 1e-4, MPI_COMM_WORLD, {}, Minimiser::newton);
  bool ok = true;
  if (is_root()) {
    const CrnResult serial = generate_crn(o, Model{});
    EXPECT_TRUE(same_network(serial.torus, distributed.torus)) << "the Newton closing depends on the rank count";
    EXPECT_EQ(serial.figures, distributed.figures);
    EXPECT_GT(std::get<std::int64_t>(serial.figures.at("final_relax_newton_steps")), 0);
    EXPECT_EQ(serial.final_relax.steps, 0) << "FIRE had to finish what Newton left";
    const ElasticConstants alone = measure_elastic(serial.torus, Model{}, 1e-4, MPI_COMM_SELF, {}, Minimiser::newton);
    EXPECT_EQ(std::memcmp(&alone, &shared, sizeof(ElasticConstants)), 0) << "B " << alone.B << " vs " << shared.B;
    ok = !::testing::Test::HasFailure();
  }
  expect_on_root(ok);
}
