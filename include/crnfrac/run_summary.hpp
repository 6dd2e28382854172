#pragma once
// The summary of a finished fracture run: its crack measurements (docs/model.md, Crack
// measurements) and the conducting layer's (docs/model.md, The resistor grid), with the figures
// derived from the run's /parameters (Delta/Delta_G, v/c_R, v/c_R_strained, (dL/dt)/v, ...).
// `crnfrac summary` prints it. A figure that is unknown (no c_R or Delta_G for the sample, no
// torus for c_R_strained) is NaN.
#include <cmath>
#include <optional>
#include <span>
#include <string>

#include "crnfrac/crack.hpp"
#include "crnfrac/run_io.hpp"

namespace crnfrac {

struct RunSummary {
  CrackReport crack;
  std::optional<ResistanceReport> layer;  // with the run's R(t) (resistance_every)
  double t_end = 0;
  double delta = 0, delta_G = 0, delta_ratio = 0, eta = 0, dt = 0, c_R = 0;
  double v_over_cR = 0, v_err_over_cR = 0;
  double strain_yy = 0, c_R_strained = 0, v_over_cR_strained = 0, v_err_over_cR_strained = 0;
  double dLdt_over_cR = 0, dLdt_rms_over_cR = 0, v_rms_over_cR = 0;
  bool moving = false;      // not arrested, v > 0
  double dLdt_over_v = 0;   // NaN when not moving
  double off_midline_fraction = 0, longest_branch = 0;
  bool macro_branch = false;  // the outcome is `branched`
  double layer_rate_mean_over_cR = 0, layer_rate_rms_over_cR = 0;
  // Over the steady window, at the layer's sample times, all three rates smoothed alike: the
  // correlation of the conductance crack length's rate (dR/dt in the paper's sense) with dL/dt
  // and with the main tip's velocity (the paper: R follows dL/dt). NaN without R(t) or with
  // fewer than 3 samples in the window.
  double corr_layer_rate_length_rate = NAN, corr_layer_rate_tip_rate = NAN;
};

// Pearson correlation coefficient of x and y; NaN for fewer than 3 points or a constant series.
double correlation(std::span<const double> x, std::span<const double> y);

// `options` sets the measurement windows; a, eps and the arrest time come from the run's
// /parameters. InputError (naming `path`) if they are missing or the crack cannot be measured.
RunSummary summarise_run(const RunRecord& run, const std::string& path, CrackOptions options);

}  // namespace crnfrac
