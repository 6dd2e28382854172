// The relaxed uniform start (relax = true, relax_seeded = false): the strained strip is relaxed
// whole and the seed cut after it, so at t = 0 the seed's faces are still closed (its bonds at
// their uniform-state lengths, below eps) and the MD opens them; the relaxed seeded start opens
// the crack statically (its mouth far past eps), where the bond at its tip may already be past
// eps and break at the first check; from the uniform start nothing but the seed is broken.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "crnfrac/fracture.hpp"
#include "crnfrac/strip.hpp"
#include "engine_test_support.hpp"

namespace crnfrac {
namespace {

struct Start {
  double longest_seed_bond = 0.0;  // at t = 0
  std::int64_t broken = 0, seeded = 0;
};

Start start_of(bool relax_seeded, const std::string& output) {
  const Sample sample = testing::honeycomb_strip(22, 24);
  FractureConfig c = testing::honeycomb_run_config(3.0, 0, 0.03);
  c.relax = true;
  c.relax_seeded = relax_seeded;
  c.snapshot_every = 0;
  c.checkpoint_every = 0;
  const FractureResult r = run_fracture(c, sample, honeycomb_elastic(Model{}), output, false, MPI_COMM_WORLD);
  const auto [bottom, top] = grip_levels(sample.network, "strip");
  const auto seed = seed_crack(open_ends(sample.network), top - bottom);
  Start s;
  for (std::size_t b = 0; b < seed.size(); ++b) {
    s.broken += r.state.broken[b];
    if (!seed[b]) continue;
    ++s.seeded;
    const auto [i, j] = sample.network.bonds[b];
    const Vec2 d = r.state.position[j] - r.state.position[i];
    s.longest_seed_bond = std::max(s.longest_seed_bond, std::hypot(d.x, d.y));
  }
  return s;
}

TEST(RelaxedUniformStart, SeedFacesStartClosedAndOpenInTheSeededRelaxation) {
  const double eps = Model{}.eps();
  const Start uniform = start_of(false, "uniform.h5"), seeded = start_of(true, "seeded.h5");
  EXPECT_GT(uniform.seeded, 3);
  EXPECT_EQ(uniform.broken, uniform.seeded);
  EXPECT_GE(seeded.broken, seeded.seeded);
  EXPECT_LT(uniform.longest_seed_bond, eps);
  EXPECT_GT(seeded.longest_seed_bond, 2 * eps);
}

}  // namespace
}  // namespace crnfrac
