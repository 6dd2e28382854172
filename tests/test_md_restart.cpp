// Restart equality: a fracture run interrupted at a checkpoint and continued with --restart ends
// in bitwise the same state (positions, velocities, broken bonds) and energies as the
// uninterrupted run, and the run file holds every frame once.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>

#include <fmt/format.h>

#include "crnfrac/fracture.hpp"
#include "crnfrac/h5.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/strip.hpp"
#include "engine_test_support.hpp"

namespace crnfrac {
namespace {

FractureConfig config(std::int64_t steps) {
  FractureConfig c = testing::honeycomb_run_config(3.0, steps, 0.03);
  c.observe_every = 50;
  c.snapshot_every = 100;
  c.checkpoint_every = 200;
  return c;
}

TEST(MdRestart, ContinuedRunIsBitwiseTheUninterruptedOne) {
  const Sample sample = testing::honeycomb_strip(22, 24);
  const auto moduli = honeycomb_elastic(Model{});
  const FractureResult whole = run_fracture(config(700), sample, moduli, "whole.h5", false, MPI_COMM_WORLD);
  // "Killed" after step 500: the last checkpoint is at step 400.
  run_fracture(config(500), sample, moduli, "part.h5", false, MPI_COMM_WORLD);
  const FractureResult resumed = run_fracture(config(700), sample, moduli, "part.h5", true, MPI_COMM_WORLD);
  EXPECT_EQ(resumed.steps_run, 300);

  std::int64_t seeded = 0, broken = 0;
  for (auto b : whole.state.broken) broken += b;
  const auto [bottom, top] = grip_levels(sample.network, "strip");
  for (auto b : seed_crack(open_ends(sample.network), top - bottom)) seeded += b;  // default crack_length W
  EXPECT_GT(broken, seeded + 3) << "the crack should run in this test";
  ASSERT_EQ(whole.state.position.size(), resumed.state.position.size());
  EXPECT_EQ(0, std::memcmp(whole.state.position.data(), resumed.state.position.data(), whole.state.position.size() * sizeof(Vec2)));
  EXPECT_EQ(0, std::memcmp(whole.state.velocity.data(), resumed.state.velocity.data(), whole.state.velocity.size() * sizeof(Vec2)));
  EXPECT_EQ(whole.state.broken, resumed.state.broken);
  EXPECT_EQ(whole.state.break_step, resumed.state.break_step);
  EXPECT_EQ(whole.final.broken_bonds, resumed.final.broken_bonds);
  // The checkpoint at step 400 was written after that step's observation had evaluated its forces:
  // the dashpot work it holds includes their power, which the restart must not add again.
  const auto energies = [](const Observables& o) {
    return std::vector<double>{o.kinetic, o.potential, o.dissipated, o.removed_at_breaks};
  };
  EXPECT_GT(whole.final.dissipated, 0.0);
  EXPECT_GT(whole.final.removed_at_breaks, 0.0);
  EXPECT_EQ(energies(whole.final), energies(resumed.final));

  MPI_Barrier(MPI_COMM_WORLD);
  if (is_root()) {
    h5::Handle a = h5::open_file("whole.h5"), b = h5::open_file("part.h5");
    const auto steps_a = h5::read_integers(a, "/particles/network/position/step", "whole.h5");
    const auto steps_b = h5::read_integers(b, "/particles/network/position/step", "part.h5");
    EXPECT_EQ(steps_a, steps_b);
    EXPECT_EQ(h5::read_doubles(a, "/particles/network/position/value", "whole.h5"),
              h5::read_doubles(b, "/particles/network/position/value", "part.h5"));
    EXPECT_EQ(h5::read_integers(a, "/observables/broken_bonds/step", "whole.h5"),
              h5::read_integers(b, "/observables/broken_bonds/step", "part.h5"));
    for (const char* energy : {"dissipated_energy", "kinetic_energy", "removed_at_breaks_energy"}) {
      const std::string set = fmt::format("/observables/{}/value", energy);
      EXPECT_EQ(h5::read_doubles(a, set, "whole.h5"), h5::read_doubles(b, set, "part.h5")) << energy;
    }
    const auto times_a = h5::read_doubles(a, "/connectivity/break_time", "whole.h5");
    EXPECT_EQ(times_a, h5::read_doubles(b, "/connectivity/break_time", "part.h5"));
    EXPECT_EQ(h5::read_integers(a, "/connectivity/seed", "whole.h5"), h5::read_integers(b, "/connectivity/seed", "part.h5"));
    // breaks after the checkpoint (step 400) are in the resumed file
    EXPECT_TRUE(std::any_of(times_a.begin(), times_a.end(), [](double t) { return t > 400 * 0.03 && t < 1e300; }));
    EXPECT_FALSE(std::filesystem::exists("part.h5.partial"));
  }
}

// The run file's rows are global atom indices whatever the ranks' memory order (bands here).
TEST(MdRestart, FramesHoldTheAtomsInGlobalOrder) {
  Sample sample = testing::honeycomb_strip(22, 24);
  testing::renumber_atoms(sample.network, 3);
  const FractureResult run = run_fracture(config(300), sample, honeycomb_elastic(Model{}), "frames.h5", false, MPI_COMM_WORLD);
  MPI_Barrier(MPI_COMM_WORLD);
  if (is_root()) {
    h5::Handle f = h5::open_file("frames.h5");
    ASSERT_EQ(h5::read_integers(f, "/particles/network/position/step", "frames.h5").back(), 300);
    const auto frames = h5::read_doubles(f, "/particles/network/position/value", "frames.h5");
    const std::size_t n = run.state.position.size();
    ASSERT_EQ(frames.size() % (2 * n), 0u);
    // frames store float32 positions (frame_precision = "single")
    for (std::size_t i = 0; i < n; ++i) {
      ASSERT_EQ(frames[frames.size() - 2 * n + 2 * i], static_cast<double>(static_cast<float>(run.state.position[i].x))) << i;
      ASSERT_EQ(frames[frames.size() - 2 * n + 2 * i + 1], static_cast<double>(static_cast<float>(run.state.position[i].y))) << i;
    }
  }
}

}  // namespace
}  // namespace crnfrac
