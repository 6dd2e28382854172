// The per-atom virial stress: its sum over the atoms is the network's virial, measured
// independently as the strain derivative of the energy (finite differences of an affine strain),
// on a perturbed torus and on a fracture run's frame written by 1 or 2 ranks; a uniformly strained
// honeycomb has the same stress on every atom; the frame fields leave the trajectory as it was.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "crnfrac/forces.hpp"
#include "crnfrac/fracture.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/relax.hpp"
#include "crnfrac/run_io.hpp"
#include "engine_test_support.hpp"

namespace crnfrac {
namespace {

double energy(const Network& net, const std::vector<Angle>& angles, const Model& model, std::span<const std::uint8_t> broken) {
  return evaluate(net, angles, model, {}, broken).energy.total();
}

// The virial {W_xx, W_yy, (W_xy + W_yx)/2} as minus the strain derivatives of the energy under
// r <- F r (dE/dF_ab = -W_ba), by central differences.
std::array<double, 3> virial_by_strain(const Network& net, const std::vector<Angle>& angles, const Model& model,
                                       std::span<const std::uint8_t> broken) {
  const double h = 1e-6;
  auto derivative = [&](Deformation up, Deformation down) {
    Network a = net, b = net;
    deform(a, up);
    deform(b, down);
    return (energy(a, angles, model, broken) - energy(b, angles, model, broken)) / (2 * h);
  };
  return {-derivative({1 + h, 0, 1}, {1 - h, 0, 1}), -derivative({1, 0, 1 + h}, {1, 0, 1 - h}),
          -derivative({1, h, 1}, {1, -h, 1})};
}

// -A sum_i sigma_i: the virial the per-atom stresses add up to.
std::array<double, 3> summed_virial(const std::vector<std::array<double, 3>>& sigma, double area) {
  std::array<double, 3> w{};
  for (const auto& s : sigma)
    for (int c = 0; c < 3; ++c) w[c] -= area * s[c];
  return w;
}

std::vector<std::uint8_t> some_broken(std::size_t bonds, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::bernoulli_distribution pick(0.05);
  std::vector<std::uint8_t> broken(bonds);
  for (auto& b : broken) b = pick(rng);
  return broken;
}

TEST(AtomStress, SumsToTheStrainDerivativeOfTheEnergy) {
  Network torus = make_honeycomb({.width = 8, .length = 6, .periodic_y = true});
  testing::jiggle(torus, 0.3, 21);
  deform(torus, {1.03, 0.01, 1.05});
  const std::vector<Angle> angles = derive_angles(torus);
  const Model model;
  const auto broken = some_broken(torus.bond_count(), 5);
  const auto expected = virial_by_strain(torus, angles, model, broken);
  const auto got = summed_virial(atom_stresses(torus, angles, model, broken), atomic_area(torus));
  // The angles carry a sizeable part of the virial here, so a per-atom split that lost them fails.
  Model no_angles = model;
  no_angles.k_theta = 0;
  const auto bonds_only = virial_by_strain(torus, angles, no_angles, broken);
  const double scale = std::abs(expected[0]) + std::abs(expected[1]) + std::abs(expected[2]);
  ASSERT_GT(scale, 1.0);
  ASSERT_GT(std::abs(expected[0] - bonds_only[0]) + std::abs(expected[2] - bonds_only[2]), 1e-2 * scale);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], expected[c], 1e-7 * scale) << "component " << c;
}

TEST(AtomStress, UniformInAStrainedHoneycombWithTensionPositive) {
  Network torus = make_honeycomb({.width = 8, .length = 6, .periodic_y = true});
  deform(torus, {1.0, 0.0, 1.02});
  const auto sigma = atom_stresses(torus, derive_angles(torus), Model{});
  EXPECT_GT(sigma[0][1], 1e-3);  // stretched along y: sigma_yy > 0
  for (const auto& s : sigma)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(s[c], sigma[0][c], 1e-12) << "component " << c;
}

FractureConfig run_config() {
  FractureConfig c = testing::honeycomb_run_config(3.0, 300, 0.03);
  c.observe_every = 50;
  c.snapshot_every = 150;
  c.checkpoint_every = 0;
  return c;
}

// The frame fields of a run on 1 or 2 ranks: the stress of the last frame sums to the virial of
// the final state, velocity and kinetic energy are the final state's (to float32), and the
// trajectory is bitwise that of a run without fields.
TEST(AtomStress, RunFramesCarryTheFieldsOfTheState) {
  const Sample sample = testing::honeycomb_strip(22, 24);
  const auto moduli = honeycomb_elastic(Model{});
  FractureConfig with_fields = run_config();
  with_fields.frames.fields = {FrameField::stress, FrameField::velocity, FrameField::kinetic_energy};
  const FractureResult plain = run_fracture(run_config(), sample, moduli, "plain.h5", false, MPI_COMM_WORLD);
  const FractureResult fields = run_fracture(with_fields, sample, moduli, "fields.h5", false, MPI_COMM_WORLD);
  const std::size_t n = plain.state.position.size();
  EXPECT_EQ(0, std::memcmp(plain.state.position.data(), fields.state.position.data(), n * sizeof(Vec2)));
  EXPECT_EQ(0, std::memcmp(plain.state.velocity.data(), fields.state.velocity.data(), n * sizeof(Vec2)));
  EXPECT_EQ(plain.state.broken, fields.state.broken);

  MPI_Barrier(MPI_COMM_WORLD);
  if (!is_root()) return;
  const RunRecord record = read_run_record("fields.h5");
  const RunFrame frame = read_run_frame("fields.h5", run_frame_count("fields.h5") - 1);
  ASSERT_EQ(frame.step, 300);
  ASSERT_EQ(frame.stress.size(), n);
  ASSERT_EQ(frame.velocity.size(), n);
  ASSERT_EQ(frame.kinetic_energy.size(), n);
  Network final = record.reference;
  final.position = fields.state.position;
  const auto angles = derive_angles(final);
  const auto expected = virial_by_strain(final, angles, Model{}, fields.state.broken);
  const auto got = summed_virial(frame.stress, atomic_area(record.reference));
  double scale = 0;  // float32 storage: compare on the scale of the per-atom terms
  for (const auto& s : frame.stress) scale += atomic_area(record.reference) * (std::abs(s[0]) + std::abs(s[1]) + std::abs(s[2]));
  ASSERT_GT(std::abs(expected[1]), 1e-2 * scale) << "the strip should be under tension";
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], expected[c], 1e-6 * scale) << "component " << c;
  double speed = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 v = fields.state.velocity[i];
    EXPECT_EQ(frame.velocity[i].x, static_cast<double>(static_cast<float>(v.x)));
    EXPECT_EQ(frame.velocity[i].y, static_cast<double>(static_cast<float>(v.y)));
    EXPECT_EQ(frame.kinetic_energy[i], static_cast<double>(static_cast<float>(0.5 * dot(v, v))));
    speed = std::max(speed, norm(v));
  }
  EXPECT_GT(speed, 1e-3) << "the atoms should move in this run";
}

}  // namespace
}  // namespace crnfrac
