// Rank-count independence of the fracture engine: a strained, seeded strip in which bonds break
// gives bitwise the same positions, velocities, broken bonds and energies distributed over all
// ranks of MPI_COMM_WORLD as in a serial run on MPI_COMM_SELF; and the decomposition gives balanced strips.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>

#include "crnfrac/balance.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/integrator.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/strip.hpp"
#include "engine_test_support.hpp"

namespace crnfrac {
namespace {

// Levels of 136 atoms: long enough that the kernel finds chunks of constant neighbour offset
// (contiguous loads), whose boundaries differ with the rank count.
Network strained_strip() {
  Network net = testing::honeycomb(16, 136, false);
  apply_affine_strain(net, 0.22 * 46.0);
  testing::jiggle(net, 0.02, 21);
  return net;
}

struct StripRun {
  Observables observed;  // at the last step
  GlobalState state;
};

StripRun run_strip(MPI_Comm comm, std::int64_t steps, const Network& net = strained_strip()) {
  const auto angles = derive_angles(net);
  const auto partition = partition_strips(net, mpi_size(comm), comm);
  DynamicsParams p;
  p.kernel.eta = 1.5;
  p.kernel.damp_angles = true;
  p.dt = 0.03;
  const auto frozen = grip_mask(net);
  const auto seed = seed_crack(net, 50.0);
  Dynamics dyn(net, angles, partition, p, frozen, {}, seed, comm);
  for (std::int64_t s = 0; s < steps; ++s) dyn.step();
  dyn.verify_break_consistency();
  const Observables observed = dyn.observe();
  return {observed, dyn.gather_state()};
}

bool bitwise_equal(const std::vector<Vec2>& a, const std::vector<Vec2>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec2)) == 0;
}

bool bitwise_equal(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

// The energies and momenta are exact sums over the atoms: bitwise the same on any partition.
void expect_bitwise_equal(const Observables& a, const Observables& b) {
  const auto fields = [](const Observables& o) {
    return std::vector<double>{o.kinetic, o.potential, o.dissipated, o.removed_at_breaks, o.momentum_x, o.momentum_y, o.tip_x};
  };
  EXPECT_TRUE(bitwise_equal(fields(a), fields(b)))
      << "kinetic " << a.kinetic - b.kinetic << " potential " << a.potential - b.potential << " dissipated "
      << a.dissipated - b.dissipated << " removed " << a.removed_at_breaks - b.removed_at_breaks;
  EXPECT_EQ(a.broken_bonds, b.broken_bonds);
}

void expect_bitwise_equal(const GlobalState& a, const GlobalState& b) {
  EXPECT_TRUE(bitwise_equal(a.position, b.position));
  EXPECT_TRUE(bitwise_equal(a.velocity, b.velocity));
  EXPECT_TRUE(bitwise_equal(a.dashpot_work, b.dashpot_work));
  EXPECT_TRUE(bitwise_equal(a.removed_energy, b.removed_energy));
  EXPECT_EQ(a.broken, b.broken);
  EXPECT_EQ(a.break_step, b.break_step);  // every bond broke in the same step
}

TEST(ParallelEngine, BitwiseIndependentOfRankCount) {
  const std::int64_t steps = 800;
  const StripRun distributed = run_strip(MPI_COMM_WORLD, steps);
  int ok = 1;
  if (is_root()) {
    const StripRun serial = run_strip(MPI_COMM_SELF, steps);
    std::int64_t broken = 0, seeded = 0;
    for (auto b : serial.state.broken) broken += b;
    for (auto b : seed_crack(strained_strip(), 50.0)) seeded += b;
    std::printf("%d ranks: %lld bonds broken (%lld seeded) after %lld steps\n", mpi_size(),
                static_cast<long long>(broken), static_cast<long long>(seeded), static_cast<long long>(steps));
    EXPECT_GT(broken, seeded + 5);
    EXPECT_GT(serial.observed.removed_at_breaks, 0.0);
    expect_bitwise_equal(serial.state, distributed.state);
    expect_bitwise_equal(serial.observed, distributed.observed);
    ok = !::testing::Test::HasFailure();
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, MPI_COMM_WORLD);
  EXPECT_TRUE(ok);
}

// The memory order of the local atoms (index order or, for a disordered numbering, bands:
// halo.cpp) does not change the trajectory.
TEST(ParallelEngine, RenumberedAtomsGiveBitwiseTheSameTrajectory) {
  const std::int64_t steps = 800;
  Network renumbered = strained_strip();
  const auto label = testing::renumber_atoms(renumbered, 7);
  const StripRun relabelled = run_strip(MPI_COMM_WORLD, steps, renumbered);
  int ok = 1;
  if (is_root()) {
    const StripRun serial = run_strip(MPI_COMM_SELF, steps);
    std::vector<Vec2> position(serial.state.position.size()), velocity(serial.state.velocity.size());
    for (std::size_t i = 0; i < position.size(); ++i) {
      position[i] = relabelled.state.position[label[i]];
      velocity[i] = relabelled.state.velocity[label[i]];
    }
    EXPECT_TRUE(bitwise_equal(serial.state.position, position));
    EXPECT_TRUE(bitwise_equal(serial.state.velocity, velocity));
    EXPECT_EQ(serial.state.break_step, relabelled.state.break_step);  // the same bonds broke in the same steps
    expect_bitwise_equal(serial.observed, relabelled.observed);
    ok = !::testing::Test::HasFailure();
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, MPI_COMM_WORLD);
  EXPECT_TRUE(ok);
}

// Moving the cuts mid-run (the load balancer's repartitioning, here to fixed uneven shares, twice,
// while bonds break) does not change the trajectory.
TEST(ParallelEngine, MovedCutsGiveBitwiseTheSameTrajectory) {
  const std::int64_t steps = 800;
  const Network net = strained_strip();
  const auto angles = derive_angles(net);
  const auto frozen = grip_mask(net);
  DynamicsParams p;
  p.kernel.eta = 1.5;
  p.kernel.damp_angles = true;
  p.dt = 0.03;
  const int ranks = mpi_size();
  StripPartition partition = partition_strips(net, ranks, MPI_COMM_WORLD);
  auto dyn = std::make_unique<Dynamics>(net, angles, partition, p, frozen, std::span<const Vec2>{},
                                        seed_crack(net, 50.0), MPI_COMM_WORLD);
  for (std::int64_t s = 0; s < steps; ++s) {
    if (s == 250 || s == 500) {
      std::vector<double> share(ranks);  // rising along x, then falling
      for (int r = 0; r < ranks; ++r) share[r] = (s == 250 ? r + 1.0 : ranks - r) / (ranks * (ranks + 1) / 2.0);
      const StripPartition moved = shift_strips(net, partition, share);
      if (ranks > 1) {
        EXPECT_NE(moved.owner, partition.owner);
      }
      partition = moved;
      dyn = dyn->repartitioned(net, angles, partition, frozen);
    }
    dyn->step();
  }
  dyn->verify_break_consistency();
  const Observables observed = dyn->observe();
  const GlobalState moved = dyn->gather_state();
  int ok = 1;
  if (is_root()) {
    const StripRun serial = run_strip(MPI_COMM_SELF, steps);
    expect_bitwise_equal(serial.state, moved);
    expect_bitwise_equal(serial.observed, observed);
    ok = !::testing::Test::HasFailure();
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, MPI_COMM_WORLD);
  EXPECT_TRUE(ok);
}

// The shifted strips hold their shares to within a column, keep their order along x and stay
// two-neighboured.
TEST(ParallelEngine, ShiftedStripsHoldTheirShares) {
  const Network net = testing::honeycomb(20, 96, false);
  const int p = mpi_size();
  const auto even = partition_strips(net, p, MPI_COMM_WORLD);
  std::vector<double> share(p);
  for (int r = 0; r < p; ++r) share[r] = (r + 1.0) / (p * (p + 1) / 2.0);
  const auto shifted = shift_strips(net, even, share);
  // A column of the METIS ring (200 per strip) is narrower than the spacing of the honeycomb's atom
  // columns along x, so it holds at most one of them: 20 atoms.
  const double column_atoms = 20.0;
  for (int r = 0; r < p; ++r)
    EXPECT_NEAR(static_cast<double>(shifted.atoms[r]), share[r] * net.atom_count(), column_atoms) << "strip " << r;
  for (const Bond& b : net.bonds) {
    const int d = (shifted.owner[b[1]] - shifted.owner[b[0]] + p) % p;
    EXPECT_TRUE(d == 0 || d == 1 || d == p - 1);
  }
  // Strip 0 keeps its first column: shrunk (its share is below the even one), it holds only its own atoms.
  for (std::size_t i = 0; i < net.atom_count(); ++i)
    if (shifted.owner[i] == 0) {
      EXPECT_EQ(even.owner[i], 0) << "atom " << i;
    }
  const auto back = shift_strips(net, shifted, std::vector<double>(p, 1.0 / p));
  EXPECT_LE(back.imbalance, 2.0 * column_atoms * p / net.atom_count());
}

// The balancer's measure: shares proportional to atoms per compute second, and nothing while the
// slowest rank is within the threshold or its excess would not pay for a move.
TEST(ParallelEngine, ImbalanceGivesSharesProportionalToSpeed) {
  const int p = mpi_size(), r = mpi_rank();
  const std::int64_t owned = 1000;
  const double seconds = r == p - 1 ? 2.0 : 1.0;  // the last rank runs at half speed
  const auto even = measure_imbalance(owned, 1.0, 0.05, 0.0, MPI_COMM_WORLD);
  EXPECT_FALSE(even.has_value());
  const auto slow = measure_imbalance(owned, seconds, 0.05, 0.0, MPI_COMM_WORLD);
  if (p == 1) {
    EXPECT_FALSE(slow.has_value());
    return;
  }
  ASSERT_TRUE(slow.has_value());
  EXPECT_EQ(slow->slowest, p - 1);
  const double total = (p - 1) * 1.0 + 0.5;  // speeds in atoms per second, over 1000
  for (int q = 0; q < p; ++q) EXPECT_NEAR(slow->share[q], (q == p - 1 ? 0.5 : 1.0) / total, 1e-12) << "rank " << q;
  // The slowest rank's excess over the mean is (1 - 1/p) s: a move costing more does not pay.
  const double excess = 1.0 - 1.0 / p;
  EXPECT_FALSE(measure_imbalance(owned, seconds, 0.05, excess + 1e-9, MPI_COMM_WORLD).has_value());
  EXPECT_TRUE(measure_imbalance(owned, seconds, 0.05, excess - 1e-9, MPI_COMM_WORLD).has_value());
  EXPECT_FALSE(measure_imbalance(owned, seconds, 1.1, 0.0, MPI_COMM_WORLD).has_value());  // within the threshold
}

// A strip shifted too thin for its two-bond ghosts is refused on every rank, and the Dynamics
// it was to replace runs on.
TEST(ParallelEngine, TooThinShiftedStripIsRefusedAndTheRunGoesOn) {
  if (mpi_size() < 4) GTEST_SKIP() << "needs 4 or more ranks (with 3 every strip neighbours both others)";
  const Network net = strained_strip();
  const auto angles = derive_angles(net);
  const auto frozen = grip_mask(net);
  const int p = mpi_size();
  const auto even = partition_strips(net, p, MPI_COMM_WORLD);
  Dynamics dyn(net, angles, even, DynamicsParams{}, frozen, {}, seed_crack(net, 50.0), MPI_COMM_WORLD);
  std::vector<double> share(p, (1.0 - 0.002) / (p - 1));
  share[1] = 0.002;  // a few atoms: thinner than two bonds
  const auto thin = shift_strips(net, even, share);
  EXPECT_THROW(dyn.repartitioned(net, angles, thin, frozen), InputError);
  dyn.step();
  dyn.verify_break_consistency();
  EXPECT_EQ(dyn.step_count(), 1);
}

TEST(ParallelEngine, StripsAreBalancedOrderedAndTwoNeighboured) {
  const Network net = testing::honeycomb(20, 48, false);
  const int p = mpi_size();
  const auto part = partition_strips(net, p, MPI_COMM_WORLD);
  EXPECT_LE(part.imbalance, 0.02);
  // Every strip spans the full height: it has atoms on both grip rows.
  std::vector<int> bottom(p, 0), top(p, 0);
  for (std::size_t i = 0; i < net.atom_count(); ++i) {
    if (net.grip[i] == Grip::bottom) ++bottom[part.owner[i]];
    if (net.grip[i] == Grip::top) ++top[part.owner[i]];
  }
  for (int r = 0; r < p; ++r) {
    EXPECT_GT(bottom[r], 0) << "strip " << r;
    EXPECT_GT(top[r], 0) << "strip " << r;
  }
  // Bonds join only equal or cyclically adjacent strips.
  for (const Bond& b : net.bonds) {
    const int d = (part.owner[b[1]] - part.owner[b[0]] + p) % p;
    EXPECT_TRUE(d == 0 || d == 1 || d == p - 1);
  }
  const LocalDomain dom = build_local_domain(net, derive_angles(net), part, MPI_COMM_WORLD);
  EXPECT_EQ(dom.neighbours.size(), static_cast<std::size_t>(p == 1 ? 0 : p == 2 ? 1 : 2));
  if (p > 1) {
    EXPECT_GT(part.edge_cut, 0);
  }
}

TEST(ParallelEngine, EveryRankBuildsTheDomainOfItsStripAlone) {
  // build_strip_domain is a pure function (bench --strip times one strip on one core): it gives
  // every rank's domain exactly, and the strips' owned atoms cover the network once.
  const Network net = testing::honeycomb(24, 96, false);
  const auto angles = derive_angles(net);
  const auto part = partition_strips(net, mpi_size(), MPI_COMM_WORLD);
  const LocalDomain mine = build_local_domain(net, angles, part, MPI_COMM_WORLD);
  std::vector<int> owners(net.atom_count(), 0);
  for (int r = 0; r < mpi_size(); ++r) {
    const LocalDomain strip = build_strip_domain(net, angles, part, r);
    for (std::int32_t k = 0; k < strip.owned; ++k) ++owners[strip.global_atom[k]];
    if (r != mpi_rank()) continue;
    EXPECT_EQ(strip.owned, mine.owned);
    EXPECT_EQ(strip.near_ghosts, mine.near_ghosts);
    EXPECT_EQ(strip.global_atom, mine.global_atom);
    EXPECT_EQ(strip.global_bond, mine.global_bond);
    ASSERT_EQ(strip.neighbours.size(), mine.neighbours.size());
    for (std::size_t q = 0; q < strip.neighbours.size(); ++q) {
      EXPECT_EQ(strip.neighbours[q].rank, mine.neighbours[q].rank);
      EXPECT_EQ(strip.neighbours[q].send, mine.neighbours[q].send);
      EXPECT_EQ(strip.neighbours[q].recv, mine.neighbours[q].recv);
    }
  }
  EXPECT_EQ(std::count(owners.begin(), owners.end(), 1), static_cast<std::ptrdiff_t>(net.atom_count()));
}

TEST(ParallelEngine, FreeEndAtomLeftOfZeroDoesNotPutTheTipAtTheRightEnd) {
  // A relaxed seeded strip with free ends can have its left-end atoms at x slightly below 0 (the
  // crack flanks bulge out); the tip is the seed's, not a wrapped image near L_x.
  Network net = open_ends(testing::honeycomb(16, 24, false));
  const auto seed = seed_crack(net, 30.0);
  for (Vec2& p : net.position)
    if (p.x < 4.0) p.x -= 4.0;  // the first two atom columns, so a seed bond's midpoint is below 0
  const auto partition = partition_strips(net, mpi_size(), MPI_COMM_WORLD);
  Dynamics dyn(net, derive_angles(net), partition, DynamicsParams{}, grip_mask(net), {}, seed, MPI_COMM_WORLD);
  const double tip = dyn.observe().tip_x;
  EXPECT_GT(tip, 20.0);
  EXPECT_LT(tip, 30.0);
}

TEST(ParallelEngine, TooManyRanksForTheStripsIsAnInputErrorEverywhere) {
  // With 3 ranks every strip neighbours both others, so thin strips only fail from 4 on.
  if (mpi_size() < 4) GTEST_SKIP() << "needs 4 or more ranks";
  const Network net = testing::honeycomb(200, 3, false);  // 6 atom columns for 4 strips
  const auto angles = derive_angles(net);
  EXPECT_THROW(
      {
        const auto part = partition_strips(net, mpi_size(), MPI_COMM_WORLD);
        build_local_domain(net, angles, part, MPI_COMM_WORLD);
      },
      InputError);
}

}  // namespace
}  // namespace crnfrac
