#pragma once
// The fracture run (docs/model.md, Loading and starts; keys in docs/fracture.md): a TOML deck of flat keys, each
// overridable with --set key=value; loading (affine strain, seed crack, static relaxation with
// breaking off); the MD loop with observables, snapshots, checkpoints, progress and a timing table.
#include <mpi.h>

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "crnfrac/elastic.hpp"
#include "crnfrac/integrator.hpp"
#include "crnfrac/resistance.hpp"
#include "crnfrac/run_io.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac {

struct FractureConfig {
  std::string sample;                 // strip sample file (H5MD) with grip rows
  std::string torus;                  // torus sample modelling the strip's interior, for c_R_strained (empty: see sample_torus)
  std::optional<double> delta;        // total grip displacement Delta (length)
  std::optional<double> delta_ratio;  // or Delta / Delta_G
  Model model;                        // k_theta, k_r, a, break_ratio, mass
  double eta = 1.5;                   // Kelvin viscosity (time)
  bool damp_angles = false;
  double dt = 0.02;
  std::int64_t steps = 100000;
  double crack_length = -1.0;         // seed crack from x = 0; < 0: the grip separation W
  double drive_speed = 0.0;           // driven start: midline bonds cut ahead of the seed at this speed (0: off)
  double drive_length = 0.0;          // ... until the cut front is this far past the seed's end
  bool breaking = true;
  bool periodic_x = false;            // keep the sample's periodic x; default: free left and right ends
  bool relax = true;                  // static relaxation (breaking off) before the run
  bool relax_seeded = true;           // relax with the seed cut (the crack opens statically), or the
                                      // uniform strip, the seed cut after it (the faces spring open)
  double relax_tolerance = 1e-6;
  std::int64_t relax_steps = 100000;
  double window_length = 0.0;         // moving window (docs/window.md): length of the virtual strip; 0: off
  double window_ahead = -1.0;         // ... shift when the tip is this close to the right end; < 0: Lx / 2
  double window_slab = -1.0;          // ... length recycled per shift; < 0: W / 4
  double stop_margin = -1.0;          // stop when the tip is this close to the right end; < 0: W/4
  double arrest_time = 0.0;           // stop when no bond broke for this long after the drive; 0: never
  std::int64_t observe_every = 100;
  std::int64_t snapshot_every = 1000;
  std::int64_t checkpoint_every = 10000;  // 0: none
  std::int64_t progress_every = 1000;     // 0: quiet
  std::int64_t resistance_every = 0;      // R(t) of the conducting layer every this many steps; 0: none
  std::int64_t balance_every = 1000;      // steps between load-balance checks of the strips; 0: never
  double balance_threshold = 0.05;        // move the cuts when the slowest rank's compute time is this far over the mean
  bool force_dt = false;              // run even if dt exceeds the stability estimate (warn only)
  FrameOptions frames;                // frame_fields, frame_compression, frame_precision (its model: set by the run)
};

// Every key a deck may hold, in documentation order.
const std::vector<std::string>& fracture_keys();
// Reads `deck_path` (may be empty), then applies "key=value" overrides (TOML values; bare words
// are strings). InputError naming the key (and listing the allowed ones) on any problem.
FractureConfig read_fracture_config(const std::string& deck_path, const std::vector<std::string>& overrides);
// InputError naming the first key whose value is out of range (or a missing sample, or not
// exactly one of delta and delta_ratio).
void validate(const FractureConfig& c);
// The physics of a run at total grip displacement `delta` on `sample` (by content: a sample
// edited in place is another run), which a restart must share (not the step limit or intervals).
std::string physics_fingerprint(const FractureConfig& c, double delta, const Network& sample);
Parameters to_parameters(const FractureConfig& c);

struct FractureResult {
  Observables final;
  std::int64_t steps_run = 0;       // steps done by this invocation
  double seconds = 0.0;             // wall time of the MD loop
  double cpu_seconds = 0.0;         // its CPU time per process, the maximum over the ranks
  std::optional<ResistanceHistory> resistance;  // R(t) with its solves and cost (resistance_every > 0)
  double atom_steps_per_s = 0.0;
  double delta = 0.0, delta_G = 0.0, c_R = 0.0;
  double strain_yy = 0.0;            // Delta / W of the uniformly strained strip
  double c_R_strained = 0.0;         // its surface-wave speed along x (NaN: no torus, or none found)
  GlobalState state;                // final state (global order)
  bool tip_reached_end = false;
  bool arrested = false;            // stopped by arrest_time
  std::int64_t window_shifts = 0;   // of a moving window
};

// Collective over `comm`. `sample` was read from config.sample; `moduli` (B, mu, density) give
// c_R and the continuum Delta_G (absent: neither is known, so delta_ratio is refused). `output` is
// the run file; `restart` continues from its checkpoints. `torus` (same on every rank; absent:
// c_R_strained is NaN) is a periodic network whose state under F0 = diag(1, 1 + Delta/W) is the
// strip's uniformly strained interior: rank 0 measures its strained Rayleigh speed.
FractureResult run_fracture(const FractureConfig& config, const Sample& sample,
                            const std::optional<ElasticConstants>& moduli, const std::string& output, bool restart,
                            MPI_Comm comm, const std::optional<Network>& torus = std::nullopt);

}  // namespace crnfrac
