// The fast kernel (both layouts) against the reference evaluate() and finite differences of the
// energy, the break rule, and the integrator's conservation laws (energy at eta = 0 with O(dt^2)
// error, the eta > 0 energy balance, momentum).
#include <gtest/gtest.h>

#include <cmath>

#include "crnfrac/forces.hpp"
#include "crnfrac/integrator.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/strip.hpp"
#include "engine_test_support.hpp"

namespace crnfrac {
namespace {

using testing::honeycomb;
using testing::jiggle;

// Forces of the kernel on every owned atom, gathered into global order.
std::vector<Vec2> kernel_forces(const Network& net, const KernelParams& params, std::span<const std::uint8_t> broken,
                                std::vector<std::uint8_t>* broken_after = nullptr) {
  const auto angles = derive_angles(net);
  const auto partition = partition_strips(net, mpi_size(), MPI_COMM_WORLD);
  const LocalDomain domain = build_local_domain(net, angles, partition, MPI_COMM_WORLD);
  BondKernel kernel(net, angles, domain, params, broken);
  AtomState s;
  s.resize(domain.global_atom.size());
  for (std::size_t k = 0; k < domain.global_atom.size(); ++k) {
    s.x[k] = net.position[domain.global_atom[k]].x;
    s.y[k] = net.position[domain.global_atom[k]].y;
  }
  std::vector<double> fx(domain.owned), fy(domain.owned);
  kernel.compute(s, fx, fy);
  std::vector<double> global(2 * net.atom_count(), 0.0);
  for (std::int32_t i = 0; i < domain.owned; ++i) {
    global[2 * domain.global_atom[i]] = fx[i];
    global[2 * domain.global_atom[i] + 1] = fy[i];
  }
  MPI_Allreduce(MPI_IN_PLACE, global.data(), static_cast<int>(global.size()), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  if (broken_after) {
    std::vector<std::uint8_t> flags(net.bond_count(), 0);
    for (std::size_t b = 0; b < kernel.bond_count(); ++b)
      if (kernel.broken(b)) flags[domain.global_bond[b]] = 1;
    MPI_Allreduce(MPI_IN_PLACE, flags.data(), static_cast<int>(flags.size()), MPI_UINT8_T, MPI_MAX, MPI_COMM_WORLD);
    *broken_after = flags;
  }
  std::vector<Vec2> f(net.atom_count());
  for (std::size_t i = 0; i < f.size(); ++i) f[i] = {global[2 * i], global[2 * i + 1]};
  return f;
}

double max_difference(const std::vector<Vec2>& a, const std::vector<Vec2>& b) {
  double worst = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, norm(a[i] - b[i]));
  return worst;
}

// In index order the neighbours load contiguously (constant-offset pieces); renumbered at random,
// every neighbour is gathered. A strip and a torus (image shifts along y too) take different
// kernel variants. All must give the reference forces, in both layouts.
TEST(MdKernel, ForcesMatchReferenceEvaluate) {
  for (const KernelLayout layout : {KernelLayout::per_atom, KernelLayout::bond_once})
  for (const bool torus : {false, true})
  for (const bool renumbered : {false, true}) {
    Network net = honeycomb(16, 24, torus);  // (a torus needs a multiple of 4 levels)
    if (renumbered) testing::renumber_atoms(net, 5);
    if (!torus) apply_affine_strain(net, 3.0);  // (grip rows; the torus is only jiggled)
    jiggle(net, 0.3, 11);
    std::vector<std::uint8_t> broken(net.bond_count(), 0);
    for (std::size_t b = 0; b < broken.size(); b += 17) broken[b] = 1;  // some bonds already gone
    KernelParams params;
    params.layout = layout;
    params.model.k_theta = 0.7;
    params.breaking = false;
    const auto fast = kernel_forces(net, params, broken);
    std::vector<Vec2> reference(net.atom_count());
    evaluate(net, derive_angles(net), params.model, reference, broken);
    double scale = 0.0;
    for (auto f : reference) scale = std::max(scale, norm(f));
    ASSERT_GT(scale, 0.01);
    EXPECT_LT(max_difference(fast, reference), 1e-13 * scale + 1e-15)
        << layout_name(layout) << ", " << (torus ? "torus, " : "strip, ") << (renumbered ? "renumbered" : "index order");
  }
}

// The bond-once forces are minus the gradient of eq. (1)'s energy: central differences of the
// reference energy at every 7th atom of a jiggled torus with some bonds broken.
TEST(MdKernel, BondOnceForcesAreMinusTheEnergyGradient) {
  Network net = honeycomb(16, 24, true);
  jiggle(net, 0.3, 17);
  std::vector<std::uint8_t> broken(net.bond_count(), 0);
  for (std::size_t b = 0; b < broken.size(); b += 13) broken[b] = 1;
  KernelParams params;
  params.layout = KernelLayout::bond_once;
  params.model.k_theta = 0.7;
  params.breaking = false;
  const auto fast = kernel_forces(net, params, broken);
  const auto angles = derive_angles(net);
  auto energy = [&](const Network& moved) { return evaluate(moved, angles, params.model, {}, broken).energy.total(); };
  const double h = 1e-5;
  double worst = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < net.atom_count(); i += 7)
    for (const int axis : {0, 1}) {
      Network plus = net, minus = net;
      (axis == 0 ? plus.position[i].x : plus.position[i].y) += h;
      (axis == 0 ? minus.position[i].x : minus.position[i].y) -= h;
      const double gradient = (energy(plus) - energy(minus)) / (2 * h);
      const double force = axis == 0 ? fast[i].x : fast[i].y;
      worst = std::max(worst, std::abs(force + gradient));
      scale = std::max(scale, std::abs(force));
    }
  ASSERT_GT(scale, 0.01);
  EXPECT_LT(worst, 1e-6 * scale);
}

TEST(MdKernel, StretchedBondBreaksAndTakesItsAngles) {
  Network net = honeycomb(8, 12, true);
  jiggle(net, 0.05, 3);
  // Pull atom 40 out along its first bond until that bond exceeds eps.
  const Adjacency adj = build_adjacency(net);
  const std::int32_t atom = 40, other = adj.neighbour[adj.offset[atom]], bond = adj.bond[adj.offset[atom]];
  const Vec2 d = net.box.minimum_image(net.position[atom] - net.position[other]);
  net.position[atom] += (5.3 / norm(d) - 1.0) * d;  // r = 5.3 > eps = 5
  KernelParams params;
  std::vector<std::uint8_t> after;
  const auto fast = kernel_forces(net, params, {}, &after);
  for (std::size_t b = 0; b < after.size(); ++b) EXPECT_EQ(after[b], b == static_cast<std::size_t>(bond)) << "bond " << b;
  // Same as the reference with that bond flagged broken: no stretch force, its angles gone.
  std::vector<Vec2> reference(net.atom_count());
  evaluate(net, derive_angles(net), params.model, reference, after);
  EXPECT_LT(max_difference(fast, reference), 1e-13);
  // And not what the bond's angles would give if they survived.
  std::vector<std::uint8_t> none(net.bond_count(), 0);
  std::vector<Vec2> with_angles(net.atom_count());
  evaluate(net, derive_angles(net), params.model, with_angles, none);
  EXPECT_GT(norm(with_angles[other] - fast[other]), 1e-4);
}

struct RunResult {
  double max_energy_error = 0.0;
  Observables first, last;
};

// Runs a network at rest-or-jiggled for `time` and tracks the energy balance.
RunResult run(Network net, const DynamicsParams& params, double time, std::span<const std::uint8_t> broken,
              const std::vector<Vec2>& velocity, bool grips) {
  const auto angles = derive_angles(net);
  const auto partition = partition_strips(net, mpi_size(), MPI_COMM_WORLD);
  const auto frozen = grips ? grip_mask(net) : std::vector<std::uint8_t>{};
  Dynamics dyn(net, angles, partition, params, frozen, velocity, broken, MPI_COMM_WORLD);
  RunResult r;
  r.first = dyn.observe();
  const auto steps = static_cast<std::int64_t>(std::lround(time / params.dt));
  for (std::int64_t s = 0; s < steps; ++s) {
    dyn.step();
    if ((s + 1) % 10 == 0) {
      const Observables o = dyn.observe();
      r.max_energy_error = std::max(r.max_energy_error, std::abs(o.total() - r.first.total()));
      r.last = o;
    }
  }
  return r;
}

class MdDynamicsLayout : public ::testing::TestWithParam<KernelLayout> {};

TEST_P(MdDynamicsLayout, EnergyConservedWithSecondOrderErrorAtZeroViscosity) {
  Network net = honeycomb(8, 12, true);
  jiggle(net, 0.25, 5);
  DynamicsParams p;
  p.kernel.layout = GetParam();
  p.kernel.breaking = false;
  const auto v = testing::random_velocities(net.atom_count(), 0.05, 9);
  p.dt = 0.04;
  const RunResult coarse = run(net, p, 40.0, {}, v, false);
  p.dt = 0.02;
  const RunResult fine = run(net, p, 40.0, {}, v, false);
  if (is_root())
    std::printf("energy %.6g: max error %.3e at dt 0.04, %.3e at dt 0.02 (ratio %.2f)\n", coarse.first.total(),
                coarse.max_energy_error, fine.max_energy_error, coarse.max_energy_error / fine.max_energy_error);
  EXPECT_LT(coarse.max_energy_error, 2e-3 * coarse.first.total());
  EXPECT_GT(coarse.max_energy_error / fine.max_energy_error, 3.0);  // O(dt^2): 4
  EXPECT_LT(coarse.max_energy_error / fine.max_energy_error, 5.0);
}

INSTANTIATE_TEST_SUITE_P(BothLayouts, MdDynamicsLayout, ::testing::Values(KernelLayout::per_atom, KernelLayout::bond_once),
                         [](const auto& info) { return info.param == KernelLayout::per_atom ? "PerAtom" : "BondOnce"; });

TEST(MdDynamics, ViscousEnergyBalanceFirstOrderAndMomentumConserved) {
  Network net = honeycomb(8, 12, true);
  jiggle(net, 0.25, 7);
  DynamicsParams p;
  p.kernel.eta = 1.5;
  p.kernel.damp_angles = true;
  p.kernel.breaking = false;
  auto v = testing::random_velocities(net.atom_count(), 0.05, 13);
  for (auto& u : v) u += Vec2{0.01, -0.02};  // a net drift the dashpots must not touch
  p.dt = 0.02;
  const RunResult coarse = run(net, p, 20.0, {}, v, false);
  p.dt = 0.01;
  const RunResult fine = run(net, p, 20.0, {}, v, false);
  if (is_root())
    std::printf("dissipated %.4g of %.4g: balance error %.3e at dt 0.02, %.3e at dt 0.01\n", coarse.last.dissipated,
                coarse.first.total(), coarse.max_energy_error, fine.max_energy_error);
  EXPECT_GT(coarse.last.dissipated, 0.3 * coarse.first.total());
  EXPECT_LT(coarse.max_energy_error, 0.02 * coarse.last.dissipated);
  EXPECT_GT(coarse.max_energy_error / fine.max_energy_error, 1.6);  // O(dt): 2
  const double p0x = coarse.first.momentum_x, p0y = coarse.first.momentum_y;
  EXPECT_NEAR(coarse.last.momentum_x, p0x, 1e-10 * net.atom_count());
  EXPECT_NEAR(coarse.last.momentum_y, p0y, 1e-10 * net.atom_count());
  EXPECT_GT(std::abs(p0y), 1.0);
}

TEST(MdDynamics, BreakingStripKeepsTheEnergyBalance) {
  Network net = honeycomb(16, 20, false);
  apply_affine_strain(net, 0.22 * 46.0);
  ASSERT_LT(max_stretch(net, Model{}), 1.0);
  const auto seed = seed_crack(net, 40.0);
  DynamicsParams p;
  p.kernel.eta = 1.0;
  p.dt = 0.02;
  const RunResult r = run(net, p, 30.0, seed, {}, true);
  std::int64_t seeded = 0;
  for (auto s : seed) seeded += s;
  if (is_root())
    std::printf("broken %lld (seed %lld), removed at breaks %.4g, dissipated %.4g, balance error %.3e\n",
                static_cast<long long>(r.last.broken_bonds), static_cast<long long>(seeded), r.last.removed_at_breaks,
                r.last.dissipated, r.max_energy_error);
  EXPECT_GT(r.last.broken_bonds, seeded + 3);
  EXPECT_GT(r.last.removed_at_breaks, 0.0);
  EXPECT_LT(r.max_energy_error, 0.05 * (r.last.dissipated + r.last.removed_at_breaks));
}

}  // namespace
}  // namespace crnfrac
