// The bond-once kernel layout against the per-atom one: distributed over all ranks of
// MPI_COMM_WORLD, it gives bitwise the trajectory (positions, velocities, broken bonds and when
// they broke, energies) of a serial per-atom run on MPI_COMM_SELF, which the other parallel tests
// tie to every rank count. Cases: a breaking strip in index order (constant-offset loads), the
// same renumbered (gathered loads), and a torus (image shifts along y).
#include <gtest/gtest.h>

#include <cstring>

#include "crnfrac/integrator.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/strip.hpp"
#include "engine_test_support.hpp"

namespace crnfrac {
namespace {

struct Case {
  const char* name;
  Network net;
  std::vector<std::uint8_t> seed;  // broken at the start
  std::vector<Vec2> velocity;
  bool damp_angles;
};

Case breaking_strip(bool renumbered) {
  Network net = testing::honeycomb(16, 136, false);
  apply_affine_strain(net, 0.22 * 46.0);
  testing::jiggle(net, 0.02, 21);
  if (renumbered) testing::renumber_atoms(net, 7);
  auto seed = seed_crack(net, 50.0);
  return {renumbered ? "renumbered strip" : "strip", net, seed, {}, !renumbered};
}

Case jiggled_torus() {
  Network net = testing::honeycomb(16, 48, true);
  testing::jiggle(net, 0.25, 5);
  const auto v = testing::random_velocities(net.atom_count(), 0.05, 9);
  return {"torus", net, std::vector<std::uint8_t>(net.bond_count(), 0), v, true};
}

struct Trajectory {
  Observables observed;
  GlobalState state;
};

Trajectory run(const Case& c, KernelLayout layout, MPI_Comm comm, std::int64_t steps) {
  const auto angles = derive_angles(c.net);
  const auto partition = partition_strips(c.net, mpi_size(comm), comm);
  DynamicsParams p;
  p.kernel.layout = layout;
  p.kernel.eta = 1.5;
  p.kernel.damp_angles = c.damp_angles;
  p.dt = 0.03;
  const bool strip = !c.net.box.periodic[1];
  Dynamics dyn(c.net, angles, partition, p, strip ? grip_mask(c.net) : std::vector<std::uint8_t>{}, c.velocity, c.seed, comm);
  for (std::int64_t s = 0; s < steps; ++s) dyn.step();
  dyn.verify_break_consistency();
  const Observables observed = dyn.observe();
  return {observed, dyn.gather_state()};
}

template <typename T>
bool bitwise_equal(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

TEST(ParallelBondOnce, GivesBitwiseThePerAtomTrajectoryOnAnyRankCount) {
  const std::int64_t steps = 800;
  for (const Case& c : {breaking_strip(false), breaking_strip(true), jiggled_torus()}) {
    const Trajectory bond_once = run(c, KernelLayout::bond_once, MPI_COMM_WORLD, steps);
    int ok = 1;
    if (is_root()) {
      const Trajectory per_atom = run(c, KernelLayout::per_atom, MPI_COMM_SELF, steps);
      std::int64_t broken = 0, seeded = 0;
      for (auto b : per_atom.state.broken) broken += b;
      for (auto b : c.seed) seeded += b;
      std::printf("%s, %d ranks: %lld bonds broken (%lld seeded)\n", c.name, mpi_size(), static_cast<long long>(broken),
                  static_cast<long long>(seeded));
      if (seeded > 0) {
        EXPECT_GT(broken, seeded + 5) << c.name;  // the break path runs
      }
      EXPECT_TRUE(bitwise_equal(per_atom.state.position, bond_once.state.position)) << c.name;
      EXPECT_TRUE(bitwise_equal(per_atom.state.velocity, bond_once.state.velocity)) << c.name;
      EXPECT_TRUE(bitwise_equal(per_atom.state.dashpot_work, bond_once.state.dashpot_work)) << c.name;
      EXPECT_TRUE(bitwise_equal(per_atom.state.removed_energy, bond_once.state.removed_energy)) << c.name;
      EXPECT_EQ(per_atom.state.broken, bond_once.state.broken) << c.name;
      EXPECT_EQ(per_atom.state.break_step, bond_once.state.break_step) << c.name;
      const auto fields = [](const Observables& o) {
        return std::vector<double>{o.kinetic, o.potential, o.dissipated, o.removed_at_breaks, o.momentum_x, o.momentum_y};
      };
      EXPECT_TRUE(bitwise_equal(fields(per_atom.observed), fields(bond_once.observed))) << c.name;
      ok = !::testing::Test::HasFailure();
    }
    MPI_Bcast(&ok, 1, MPI_INT, 0, MPI_COMM_WORLD);
    EXPECT_TRUE(ok) << c.name;
  }
}

}  // namespace
}  // namespace crnfrac
