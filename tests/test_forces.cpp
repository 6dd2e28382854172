// The reference energy, forces and virial of eq. (1): finite differences, Newton's third law,
// rotation invariance, the strain derivative, and the piecewise-linear breaking law.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "crnfrac/forces.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/relax.hpp"
#include "network_test_support.hpp"

using namespace crnfrac;

namespace {

using crnfrac::testing::perturb;

std::vector<std::uint8_t> random_breaks(const Network& net, double fraction, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::bernoulli_distribution pick(fraction);
  std::vector<std::uint8_t> broken(net.bond_count());
  for (auto& b : broken) b = pick(rng);
  return broken;
}

double energy(const Network& net, const std::vector<Angle>& angles, const Model& model,
              std::span<const std::uint8_t> broken) {
  return evaluate(net, angles, model, {}, broken).energy.total();
}

// max_i |F_i - F_i^fd| / max_i |F_i| with central differences of the total energy.
double force_error(Network net, const Model& model, std::span<const std::uint8_t> broken = {}) {
  const std::vector<Angle> angles = derive_angles(net);
  std::vector<Vec2> forces(net.atom_count());
  evaluate(net, angles, model, forces, broken);
  const double h = 1e-6;
  double worst = 0.0, largest = 0.0;
  for (std::size_t i = 0; i < net.atom_count(); ++i) {
    Vec2 fd;
    for (double Vec2::*axis : {&Vec2::x, &Vec2::y}) {
      const double saved = net.position[i].*axis;
      net.position[i].*axis = saved + h;
      const double up = energy(net, angles, model, broken);
      net.position[i].*axis = saved - h;
      const double down = energy(net, angles, model, broken);
      net.position[i].*axis = saved;
      fd.*axis = -(up - down) / (2 * h);
    }
    worst = std::max(worst, norm(fd - forces[i]));
    largest = std::max(largest, norm(forces[i]));
  }
  EXPECT_GT(largest, 1e-3) << "perturbation too small to test anything";
  return worst / largest;
}

Model stretch_only() { return Model{.k_theta = 0.0}; }
Model bending_only() { return Model{.k_r = 0.0}; }

Network perturbed_torus() {
  Network net = make_honeycomb({.width = 8, .length = 6, .periodic_y = true});
  perturb(net, 0.3, 11);
  return net;
}

Network perturbed_strip() {
  Network net = make_honeycomb({.width = 7, .length = 5});
  perturb(net, 0.3, 12);
  return net;
}

// A honeycomb patch with free edges all round: the strip without its x-periodic bonds.
Network free_patch() {
  Network net = make_honeycomb({.width = 8, .length = 6});
  net.box.periodic = {false, false};
  std::erase_if(net.bonds, [&](const Bond& b) { return norm(net.position[b[1]] - net.position[b[0]]) > 1.5 * 4.0; });
  perturb(net, 0.4, 13);
  return net;
}

}  // namespace

TEST(Forces, StretchMatchesFiniteDifferences) {
  EXPECT_LT(force_error(perturbed_torus(), stretch_only()), 1e-6);
  EXPECT_LT(force_error(perturbed_strip(), stretch_only()), 1e-6);
}

TEST(Forces, BendingMatchesFiniteDifferences) {
  EXPECT_LT(force_error(perturbed_torus(), bending_only()), 1e-6);
  EXPECT_LT(force_error(perturbed_strip(), bending_only()), 1e-6);
}

TEST(Forces, MatchFiniteDifferencesWithBrokenBonds) {
  const Network torus = perturbed_torus();
  const auto broken = random_breaks(torus, 0.15, 21);
  ASSERT_GT(std::count(broken.begin(), broken.end(), 1), 0);
  EXPECT_LT(force_error(torus, Model{}, broken), 1e-6);
}

TEST(Forces, NoNetForceOrTorqueOnFreePatch) {
  const Network patch = free_patch();
  const std::vector<Angle> angles = derive_angles(patch);
  const std::vector<std::uint8_t> intact;
  for (const auto& broken : {intact, random_breaks(patch, 0.2, 22)}) {
    std::vector<Vec2> forces(patch.atom_count());
    evaluate(patch, angles, Model{}, forces, broken);
    Vec2 total;
    double torque = 0.0, scale = 0.0;
    for (std::size_t i = 0; i < patch.atom_count(); ++i) {
      total += forces[i];
      torque += cross(patch.position[i], forces[i]);
      scale += norm(forces[i]) * norm(patch.position[i]);
    }
    EXPECT_GT(scale, 1.0);
    EXPECT_LT(norm(total), 1e-12);
    EXPECT_LT(std::abs(torque), 1e-13 * scale);
  }
}

// Under r <- F r, dE/dF_ab = -W_ba: check xx, yy and the simple shear x += gamma y (-W_yx)
// against finite differences of the energy on a perturbed torus; W is symmetric.
TEST(Virial, IsMinusTheStrainDerivativeOfTheEnergy) {
  const Network torus = perturbed_torus();
  const std::vector<Angle> angles = derive_angles(torus);
  const Model model;
  const Virial w = evaluate(torus, angles, model, {}).virial;
  const double h = 1e-6;
  auto derivative = [&](Deformation up, Deformation down) {
    Network a = torus, b = torus;
    deform(a, up);
    deform(b, down);
    return (energy(a, angles, model, {}) - energy(b, angles, model, {})) / (2 * h);
  };
  const double scale = std::abs(w.xx) + std::abs(w.yy);
  ASSERT_GT(scale, 1e-2);
  EXPECT_NEAR(derivative({1 + h, 0, 1}, {1 - h, 0, 1}), -w.xx, 1e-7 * scale);
  EXPECT_NEAR(derivative({1, 0, 1 + h}, {1, 0, 1 - h}), -w.yy, 1e-7 * scale);
  EXPECT_NEAR(derivative({1, h, 1}, {1, -h, 1}), -w.yx, 1e-7 * scale);
  EXPECT_NEAR(w.xy, w.yx, 1e-12 * scale);
}

TEST(BreakingLaw, ForceVanishesAndEnergyPlateausPastEps) {
  const Model model;
  Network pair;
  pair.box = {{100.0, 100.0}, {false, false}};
  pair.bonds = {{0, 1}};
  pair.grip = {Grip::none, Grip::none};
  auto at = [&](double r) {
    pair.position = {{10.0, 10.0}, {10.0 + r, 10.0}};
    std::vector<Vec2> f(2);
    const ForceResult res = evaluate(pair, {}, model, f);
    return std::pair{res.energy.bond, f[0].x};
  };
  const double eps = model.eps(), plateau = model.broken_bond_energy();
  EXPECT_DOUBLE_EQ(plateau, 0.5);
  for (double r : {eps + 1e-9, eps + 0.5, 3 * eps}) {
    const auto [e, f] = at(r);
    EXPECT_EQ(f, 0.0) << "r = " << r;
    EXPECT_DOUBLE_EQ(e, plateau) << "r = " << r;
  }
  const auto [e_below, f_below] = at(eps - 1e-9);
  EXPECT_NEAR(e_below, plateau, 1e-8);                  // continuous energy...
  EXPECT_NEAR(f_below, model.k_r * (eps - model.a), 1e-8);  // ...but the full force just below
  const auto [e_rest, f_rest] = at(model.a);
  EXPECT_EQ(e_rest, 0.0);
  EXPECT_EQ(f_rest, 0.0);
}
