// FIRE relaxation: tight convergence from a perturbed torus, box and tilt relaxed back to the
// perfect lattice, frozen atoms held, broken bonds respected.
#include <gtest/gtest.h>

#include <cmath>

#include "crnfrac/lattice.hpp"
#include "crnfrac/relax.hpp"
#include "network_test_support.hpp"

using namespace crnfrac;

namespace {

using crnfrac::testing::perturb;

void expect_perfect_bonds(const Network& net, double a) {
  for (std::size_t b = 0; b < net.bond_count(); ++b) EXPECT_NEAR(norm(net.bond_vector(b)), a, 1e-9) << "bond " << b;
}

}  // namespace

TEST(Relax, PerturbedTorusConvergesToThePerfectLattice) {
  Network net = make_honeycomb({.width = 16, .length = 12, .periodic_y = true});
  perturb(net, 0.5, 1);
  const RelaxResult r = relax(net, derive_angles(net), Model{}, {});
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.max_force, 1e-10);
  EXPECT_LT(r.steps, 3000);
  EXPECT_LT(r.energy.total(), 1e-16);
  expect_perfect_bonds(net, 4.0);
  std::cout << "relax: 192-atom torus perturbed by 0.5 converged in " << r.steps << " steps\n";
}

TEST(Relax, BoxAndTiltRelaxToZeroStress) {
  const Network perfect = make_honeycomb({.width = 8, .length = 6, .periodic_y = true});
  Network net = perfect;
  deform(net, {1.03, 0.02, 0.97});
  perturb(net, 0.2, 2);
  const std::vector<Angle> angles = derive_angles(net);
  RelaxOptions options;
  options.relax_box = options.relax_shear = true;
  const RelaxResult r = relax(net, angles, Model{}, options);
  ASSERT_TRUE(r.converged);
  EXPECT_LT(r.energy.total(), 1e-16);
  EXPECT_NEAR(net.box.length.x, perfect.box.length.x, 1e-8);
  EXPECT_NEAR(net.box.length.y, perfect.box.length.y, 1e-8);
  EXPECT_NEAR(net.box.tilt, 0.0, 1e-8);
  expect_perfect_bonds(net, 4.0);
  const Virial w = evaluate(net, angles, Model{}, {}).virial;
  EXPECT_LT(std::abs(w.xx) + std::abs(w.yy) + std::abs(w.xy), 1e-8);
  std::cout << "relax: box + tilt from 3% strain converged in " << r.steps << " steps\n";
}

TEST(Relax, FrozenAtomsStayAndBrokenBondsCarryNoForce) {
  Network net = make_honeycomb({.width = 10, .length = 6});
  std::vector<std::uint8_t> frozen(net.atom_count()), broken(net.bond_count());
  for (std::size_t i = 0; i < net.atom_count(); ++i) {
    frozen[i] = net.grip[i] != Grip::none;
    if (net.grip[i] == Grip::top) net.position[i].y += 0.8;  // pull the top grip
  }
  broken[net.bond_count() / 2] = 1;
  const Network start = net;
  RelaxOptions options;
  options.frozen = frozen;
  options.broken = broken;
  const std::vector<Angle> angles = derive_angles(net);
  const RelaxResult r = relax(net, angles, Model{}, options);
  ASSERT_TRUE(r.converged);
  for (std::size_t i = 0; i < net.atom_count(); ++i)
    if (frozen[i]) { EXPECT_EQ(net.position[i], start.position[i]); }
  std::vector<Vec2> forces(net.atom_count());
  evaluate(net, angles, Model{}, forces, broken);
  for (std::size_t i = 0; i < net.atom_count(); ++i)
    if (!frozen[i]) { EXPECT_LT(norm(forces[i]), 1e-10); }
  EXPECT_GT(r.energy.total(), Model{}.broken_bond_energy());  // the plateau plus the stretch
}
