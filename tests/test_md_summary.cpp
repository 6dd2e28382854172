// Crack measurements of real fracture runs, read back from the run file: a crack running at
// 3 Delta_G in a honeycomb strip goes straight along the zigzag midline, so dL/dt = 0.722 v
// (docs/model.md, Crack measurements), and a driven start cuts the midline bonds on its schedule, after
// which a crack at Delta_G stops.
#include <gtest/gtest.h>

#include <cmath>

#include "crnfrac/crack.hpp"
#include "crnfrac/fracture.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/run_io.hpp"
#include "crnfrac/strip.hpp"
#include "engine_test_support.hpp"

namespace crnfrac {
namespace {

FractureConfig strip_config(double delta_ratio, std::int64_t steps) {
  FractureConfig c = testing::honeycomb_run_config(delta_ratio, steps, 0.02);
  c.eta = 1.5;
  c.snapshot_every = 0;
  c.checkpoint_every = 0;
  return c;
}

TEST(MdSummary, RunningHoneycombCrackIsStraightAtZigzagSurfaceRate) {
  const Sample sample = testing::honeycomb_strip(42, 64);
  const auto moduli = honeycomb_elastic(Model{});
  FractureConfig config = strip_config(3.0, 20000);
  config.resistance_every = 200;
  const FractureResult run = run_fracture(config, sample, moduli, "running.h5", false, MPI_COMM_WORLD);
  EXPECT_TRUE(run.tip_reached_end);
  MPI_Barrier(MPI_COMM_WORLD);
  if (!is_root()) return;
  const RunRecord r = read_run_record("running.h5");
  ASSERT_EQ(r.break_time.size(), r.reference.bond_count());
  // The file's break times are the engine's break steps.
  for (std::size_t b = 0; b < r.break_time.size(); ++b)
    ASSERT_EQ(std::isinf(r.break_time[b]), run.state.break_step[b] < 0) << "bond " << b;
  CrackOptions options;
  const CrackReport c = measure_crack(r.reference, r.break_time, r.seed, r.t_end, options);
  const double v_cR = c.v / run.c_R;
  {  // the run wrote the same measurement under /observables
    h5::Handle file = h5::open_file("running.h5");
    const auto tip = h5::read_doubles(file, "/observables/main_crack_tip_x/value", "running.h5");
    ASSERT_EQ(tip.size(), c.tip.size());
    EXPECT_EQ(tip.back(), c.tip.back().x);
    EXPECT_EQ(h5::read_doubles(file, "/observables/fracture_length_rate/value", "running.h5"), c.length_rate);
  }
  std::printf("v/c_R = %.4f +- %.4f, (dL/dt)/v = %.4f, broken %d, off midline %d\n", v_cR, c.v_err / run.c_R,
              c.length_rate_mean / c.v, c.broken_total, c.broken_off_midline);
  EXPECT_EQ(c.outcome, CrackOutcome::through);
  EXPECT_GT(v_cR, 0.3);
  EXPECT_LT(v_cR, 1.5);
  EXPECT_NEAR(c.length_rate_mean / c.v, 1.25 / std::sqrt(3.0), 0.1 * 1.25 / std::sqrt(3.0));
  EXPECT_EQ(c.broken_off_midline, 0);
  EXPECT_TRUE(c.branches.empty());
  // A straight crack advances one bond per sqrt(3) a: the smoothed tip velocity only ripples.
  EXPECT_GT(c.tip_rate_rms, 0.0);
  EXPECT_LT(c.tip_rate_rms, 0.15 * c.v);
  // The layer: R sampled every 200 steps from t = 0, the seed already cuts it, R never decreases,
  // and for a straight crack the conductance crack length advances with the tip.
  ASSERT_EQ(r.resistance.size(), static_cast<std::size_t>(std::floor(r.t_end / (200 * 0.02) + 1e-9)) + 1);
  EXPECT_GT(r.resistance.front(), 1.05 * r.intact_resistance);
  for (std::size_t k = 1; k < r.resistance.size(); ++k) ASSERT_GE(r.resistance[k], r.resistance[k - 1] * (1 - 1e-10)) << k;
  const ResistanceReport layer = measure_resistance(r.resistance_time, r.resistance, r.intact_resistance, r.layer_width, c);
  std::printf("conductance crack length rate / v = %.4f, RMS / v = %.4f, R/R0 at the end %.3f\n", layer.rate_mean / c.v,
              layer.rate_rms / c.v, layer.final_relative);
  EXPECT_GT(layer.samples, 10);
  EXPECT_NEAR(layer.rate_mean / c.v, 1.0, 0.05);
}

TEST(MdSummary, DrivenStartCutsTheMidlineOnScheduleThenTheCrackArrestsAtDeltaG) {
  const Sample sample = testing::honeycomb_strip(42, 64);
  const auto moduli = honeycomb_elastic(Model{});
  FractureConfig config = strip_config(1.0, 5000);
  config.drive_speed = 1.0;
  config.drive_length = 40.0;
  const FractureResult run = run_fracture(config, sample, moduli, "driven.h5", false, MPI_COMM_WORLD);
  MPI_Barrier(MPI_COMM_WORLD);
  if (!is_root()) return;
  const RunRecord r = read_run_record("driven.h5");
  const auto [bottom, top] = grip_levels(r.reference, "strip");
  const double W = top - bottom, y_mid = 0.5 * (bottom + top);
  int driven = 0;
  for (std::size_t b = 0; b < r.reference.bond_count(); ++b) {
    const Vec2 p0 = r.reference.position[r.reference.bonds[b][0]], d = r.reference.bond_vector(b);
    const double x = p0.x + 0.5 * d.x;
    const bool crosses = std::min(p0.y, p0.y + d.y) < y_mid && std::max(p0.y, p0.y + d.y) > y_mid;
    if (!crosses || r.seed[b]) continue;
    const double due = (x - W) / config.drive_speed;  // when the front crack_length + v t passes it
    if (due < 0 || due >= config.drive_length / config.drive_speed - config.dt) continue;
    // cut at the first step whose time puts the front past it (unless it broke by itself earlier)
    EXPECT_LE(r.break_time[b], due + config.dt + 1e-9) << "bond at x = " << x;
    driven += r.break_time[b] > due;
  }
  EXPECT_GE(driven, 4);
  const CrackReport c = measure_crack(r.reference, r.break_time, r.seed, r.t_end, CrackOptions{});
  EXPECT_EQ(c.outcome, CrackOutcome::arrested);
  EXPECT_EQ(c.v, 0.0);
  EXPECT_LT(c.tip_x_final, W + config.drive_length + 3 * config.model.a);
}

}  // namespace
}  // namespace crnfrac
