// The moving window (docs/window.md) on a honeycomb strip: a crack in a window strip 3.25 W long
// runs at the velocity and dL/dt of a fixed strip three times as long; the energy taken out
// and put in by the shifts is booked, so at eta = 0 the total does not jump at them; and the
// run is bitwise the same on any number of ranks and across a restart from a checkpoint.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>

#include "crnfrac/crack.hpp"
#include "crnfrac/fracture.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/run_io.hpp"
#include "engine_test_support.hpp"

namespace crnfrac {
namespace {

constexpr int kWidth = 22;              // W = 64
constexpr int kWindowLength = 30;       // L_x = 207.8
constexpr double kFixedLength = 623.5;  // a 22 x 90 strip

FractureConfig window_config(double eta, std::int64_t steps) {
  FractureConfig c = testing::honeycomb_run_config(2.5, steps, 0.02);
  c.eta = eta;
  c.relax = true;
  c.relax_seeded = false;
  c.arrest_time = 100;
  c.snapshot_every = 0;
  c.checkpoint_every = 0;
  c.window_length = kFixedLength;
  return c;
}

CrackReport crack_of(const std::string& path) {
  const RunRecord r = read_run_record(path);
  return measure_crack(r.reference, r.break_time, r.seed, r.t_end, CrackOptions{});
}

TEST(MovingWindow, CrackRunsAsInAFixedStripThreeTimesLonger) {
  const auto moduli = honeycomb_elastic(Model{});
  FractureConfig fixed = window_config(1.5, 40000);
  fixed.window_length = 0;
  const FractureResult f = run_fracture(fixed, testing::honeycomb_strip(kWidth, 90), moduli, "fixed.h5", false, MPI_COMM_WORLD);
  const FractureResult w = run_fracture(window_config(1.5, 40000), testing::honeycomb_strip(kWidth, kWindowLength), moduli,
                                        "window.h5", false, MPI_COMM_WORLD);
  EXPECT_TRUE(f.tip_reached_end);
  EXPECT_TRUE(w.tip_reached_end);
  EXPECT_GE(w.window_shifts, 20);  // (623.5 - 207.8) / (W / 4) = 26 slabs
  MPI_Barrier(MPI_COMM_WORLD);
  if (!is_root()) return;
  const CrackReport cf = crack_of("fixed.h5"), cw = crack_of("window.h5");
  std::printf("v/c_R fixed %.4f window %.4f; dL/dt/c_R fixed %.4f window %.4f; %lld shifts\n", cf.v / f.c_R, cw.v / w.c_R,
              cf.length_rate_mean / f.c_R, cw.length_rate_mean / w.c_R, static_cast<long long>(w.window_shifts));
  EXPECT_EQ(cw.outcome, CrackOutcome::through);
  EXPECT_NEAR(cw.v / cf.v, 1.0, 0.01);  // measured: 7e-4 apart
  EXPECT_NEAR(cw.length_rate_mean / cf.length_rate_mean, 1.0, 0.02);
  EXPECT_EQ(cw.broken_off_midline, 0);
  EXPECT_NEAR(cw.x_end, cf.x_end, 0.25 * 64);  // the virtual strip is as long as the fixed one
}

// Largest change of the total energy between two observations of the run in `path`.
double largest_energy_step(const std::string& path) {
  h5::Handle file = h5::open_file(path);
  const auto total = h5::read_doubles(file, "/observables/total_energy/value", path);
  double step = 0;
  for (std::size_t k = 1; k < total.size(); ++k) step = std::max(step, std::abs(total[k] - total[k - 1]));
  return step;
}

TEST(MovingWindow, EnergyIsConservedAcrossTheShiftsAtZeroViscosity) {
  const auto moduli = honeycomb_elastic(Model{});
  FractureConfig fixed = window_config(0.0, 12000);
  fixed.window_length = 0;
  run_fracture(fixed, testing::honeycomb_strip(kWidth, 90), moduli, "undamped_fixed.h5", false, MPI_COMM_WORLD);
  const FractureResult w = run_fracture(window_config(0.0, 12000), testing::honeycomb_strip(kWidth, kWindowLength), moduli,
                                        "undamped.h5", false, MPI_COMM_WORLD);
  ASSERT_GE(w.window_shifts, 5);
  MPI_Barrier(MPI_COMM_WORLD);
  if (!is_root()) return;
  // The fixed strip sets the scale: the total changes by a few 1e-3 where a bond breaks past eps
  // (its energy drops to the plateau) and by the time-step error in between. The intervals with
  // a shift must stay on that scale, far below the energy a shift exchanges.
  const double window = largest_energy_step("undamped.h5"), fixed_strip = largest_energy_step("undamped_fixed.h5");
  const double per_shift = std::abs(w.final.exchanged) / static_cast<double>(w.window_shifts);
  std::printf("largest change of the total energy between observations: window %.3g, fixed strip %.3g; exchanged per "
              "shift %.4g (%lld shifts)\n", window, fixed_strip, per_shift, static_cast<long long>(w.window_shifts));
  EXPECT_LT(window, 2 * fixed_strip);
  EXPECT_GT(per_shift, 100 * window);  // without the booking the total would jump by this
}

GlobalState window_state(MPI_Comm comm, const std::string& output, std::int64_t steps, bool restart) {
  FractureConfig c = window_config(1.5, steps);
  c.checkpoint_every = 1000;
  return run_fracture(c, testing::honeycomb_strip(kWidth, kWindowLength), honeycomb_elastic(Model{}), output, restart, comm).state;
}

void expect_same(const GlobalState& a, const GlobalState& b) {
  auto same_bits = [](const std::vector<Vec2>& u, const std::vector<Vec2>& v) {
    return u.size() == v.size() && std::memcmp(u.data(), v.data(), u.size() * sizeof(Vec2)) == 0;
  };
  EXPECT_TRUE(same_bits(a.position, b.position));
  EXPECT_TRUE(same_bits(a.velocity, b.velocity));
  EXPECT_EQ(a.broken, b.broken);
  EXPECT_EQ(a.break_step, b.break_step);
}

TEST(MovingWindow, BitwiseOnAnyRankCountAndAcrossARestart) {
  const std::int64_t steps = 3500;  // shifts from step ~1500
  const GlobalState straight = window_state(MPI_COMM_WORLD, "straight.h5", steps, false);
  window_state(MPI_COMM_WORLD, "resumed.h5", 2500, false);  // checkpoint at 2000, after shifts
  const GlobalState resumed = window_state(MPI_COMM_WORLD, "resumed.h5", steps, true);
  expect_same(straight, resumed);
  int ok = !::testing::Test::HasFailure();
  if (is_root()) {
    expect_same(straight, window_state(MPI_COMM_SELF, "serial.h5", steps, false));
    ok = !::testing::Test::HasFailure();
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, MPI_COMM_WORLD);
  EXPECT_TRUE(ok);
}

// A window run stopped before its first shift: its unrolled history (the strip without the buffer
// slab) is read with its own bonds, not the strip's, so the run summarises.
TEST(MovingWindow, RunStoppedBeforeTheFirstShiftIsReadWithItsOwnBonds) {
  const FractureResult w = run_fracture(window_config(1.5, 500), testing::honeycomb_strip(kWidth, kWindowLength),
                                        honeycomb_elastic(Model{}), "unshifted.h5", false, MPI_COMM_WORLD);
  ASSERT_EQ(w.window_shifts, 0);
  MPI_Barrier(MPI_COMM_WORLD);
  if (!is_root()) return;
  const RunRecord r = read_run_record("unshifted.h5");
  const Network strip = testing::honeycomb_strip(kWidth, kWindowLength).network;
  EXPECT_LT(r.reference.atom_count(), strip.atom_count());  // the buffer slab is left out
  EXPECT_EQ(r.break_time.size(), r.reference.bond_count());
}

}  // namespace
}  // namespace crnfrac
