// The unrelaxed start (relax = false: affine strain and seed, MD from rest, the crack faces spring
// open dynamically) through the whole fracture driver: bitwise the same final state on every rank
// count of MPI_COMM_WORLD as serially on MPI_COMM_SELF, and a run continued from its checkpoint
// ends bitwise where the uninterrupted one does.
#include <gtest/gtest.h>

#include <cstring>

#include "crnfrac/fracture.hpp"
#include "crnfrac/parallel.hpp"
#include "engine_test_support.hpp"

namespace crnfrac {
namespace {

FractureConfig unrelaxed(std::int64_t steps) {
  FractureConfig c = testing::honeycomb_run_config(3.3, steps, 0.03);
  c.relax = false;
  c.observe_every = 50;
  c.snapshot_every = 100;
  c.checkpoint_every = 200;
  return c;
}

bool same_state(const FractureResult& a, const FractureResult& b) {
  const auto bytes = [](const std::vector<Vec2>& v) { return v.size() * sizeof(Vec2); };
  return a.state.position.size() == b.state.position.size() &&
         std::memcmp(a.state.position.data(), b.state.position.data(), bytes(a.state.position)) == 0 &&
         std::memcmp(a.state.velocity.data(), b.state.velocity.data(), bytes(a.state.velocity)) == 0 &&
         a.state.broken == b.state.broken && a.state.break_step == b.state.break_step;
}

std::int64_t count(const std::vector<std::uint8_t>& flags) {
  std::int64_t n = 0;
  for (auto f : flags) n += f;
  return n;
}

TEST(UnrelaxedStart, BitwiseIndependentOfRankCount) {
  const Sample sample = testing::honeycomb_strip(22, 24);
  const auto moduli = honeycomb_elastic(Model{});
  const FractureResult distributed = run_fracture(unrelaxed(1200), sample, moduli, "world.h5", false, MPI_COMM_WORLD);
  int ok = 1;
  if (is_root()) {
    const FractureResult serial = run_fracture(unrelaxed(1200), sample, moduli, "self.h5", false, MPI_COMM_SELF);
    const auto [bottom, top] = grip_levels(sample.network, "strip");
    EXPECT_GT(count(serial.state.broken), count(seed_crack(open_ends(sample.network), top - bottom)) + 3)
        << "the crack should run in this test";
    EXPECT_TRUE(same_state(serial, distributed));
    ok = !::testing::Test::HasFailure();
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, MPI_COMM_WORLD);
  EXPECT_TRUE(ok);
}

TEST(UnrelaxedStart, ContinuedRunIsBitwiseTheUninterruptedOne) {
  const Sample sample = testing::honeycomb_strip(22, 24);
  const auto moduli = honeycomb_elastic(Model{});
  const FractureResult whole = run_fracture(unrelaxed(700), sample, moduli, "whole.h5", false, MPI_COMM_WORLD);
  run_fracture(unrelaxed(500), sample, moduli, "part.h5", false, MPI_COMM_WORLD);  // last checkpoint at 400
  const FractureResult resumed = run_fracture(unrelaxed(700), sample, moduli, "part.h5", true, MPI_COMM_WORLD);
  EXPECT_EQ(resumed.steps_run, 300);
  EXPECT_TRUE(same_state(whole, resumed));
}

}  // namespace
}  // namespace crnfrac
