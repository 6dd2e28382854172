#include "crnfrac/run_summary.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "crnfrac/error.hpp"
#include "crnfrac/material.hpp"

namespace crnfrac {

double correlation(std::span<const double> x, std::span<const double> y) {
  const std::size_t n = std::min(x.size(), y.size());
  if (n < 3) return NAN;
  double mx = 0, my = 0;
  for (std::size_t k = 0; k < n; ++k) mx += x[k], my += y[k];
  mx /= n, my /= n;
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t k = 0; k < n; ++k) sxy += (x[k] - mx) * (y[k] - my), sxx += (x[k] - mx) * (x[k] - mx), syy += (y[k] - my) * (y[k] - my);
  return sxx > 0 && syy > 0 ? sxy / std::sqrt(sxx * syy) : NAN;
}

namespace {

// corr(dl_R/dt, dL/dt) and corr(dl_R/dt, v_tip) at the layer's sample times: L(t) = eps (bonds
// broken since t = 0) and the main tip's x(t) are sampled there, so the three rates share one
// grid and one smoothing (that of dL/dt), and only the samples in the steady window count.
void correlate_layer_rates(const RunRecord& run, double eps, RunSummary& s) {
  const CrackReport& r = s.crack;
  std::vector<double> broken;
  for (std::size_t b = 0; b < run.break_time.size(); ++b)
    if (!run.seed[b] && run.break_time[b] != kIntact) broken.push_back(run.break_time[b]);
  std::sort(broken.begin(), broken.end());
  const std::vector<double>& time = run.resistance_time;
  std::vector<double> layer(time.size()), length(time.size()), tip(time.size());
  std::size_t advance = 0;
  double tip_x = r.x_seed_tip;
  for (std::size_t k = 0; k < time.size(); ++k) {
    layer[k] = run.layer_width * (1.0 - run.intact_resistance / run.resistance[k]);
    length[k] = eps * static_cast<double>(std::upper_bound(broken.begin(), broken.end(), time[k]) - broken.begin());
    while (advance < r.tip.size() && r.tip[advance].t <= time[k]) tip_x = r.tip[advance++].x;
    tip[k] = tip_x;
  }
  auto rate = [&](const std::vector<double>& v) { return smoothed_rate(time, v, r.smoothing_time, r.window_t0, r.window_t1).rate; };
  const std::vector<double> layer_rate = rate(layer), length_rate = rate(length), tip_rate = rate(tip);
  std::vector<double> in_layer, in_length, in_tip;
  for (std::size_t k = 0; k < time.size(); ++k)
    if (time[k] >= r.window_t0 && time[k] <= r.window_t1)
      in_layer.push_back(layer_rate[k]), in_length.push_back(length_rate[k]), in_tip.push_back(tip_rate[k]);
  s.corr_layer_rate_length_rate = correlation(in_layer, in_length);
  s.corr_layer_rate_tip_rate = correlation(in_layer, in_tip);
}

}  // namespace

RunSummary summarise_run(const RunRecord& run, const std::string& path, CrackOptions options) {
  const Parameters& p = run.parameters;
  auto param = [&](const char* key) { return number_parameter(p, key).value_or(NAN); };
  const double a = param("a"), break_ratio = param("break_ratio");
  if (!std::isfinite(a) || !std::isfinite(break_ratio))
    throw InputError(path + ": /parameters lacks a or break_ratio: not a crnfrac fracture run file");
  options.a = a;
  options.eps = a * break_ratio;
  options.arrest_time = number_parameter(p, "arrest_time").value_or(0.0);  // the run stopped by this rule

  RunSummary s;
  s.crack = measure_crack(run.reference, run.break_time, run.seed, run.t_end, options);
  const CrackReport& r = s.crack;
  s.t_end = run.t_end;
  s.delta = param("delta_resolved"), s.delta_G = param("delta_G"), s.c_R = param("c_R");
  s.eta = param("eta"), s.dt = param("dt");
  s.delta_ratio = s.delta / s.delta_G;  // NaN without Delta_G
  s.v_over_cR = r.v / s.c_R, s.v_err_over_cR = r.v_err / s.c_R;
  // The Rayleigh speed of the uniformly strained strip (run files from before it was stored: unknown).
  s.strain_yy = param("strain_yy"), s.c_R_strained = param("c_R_strained");
  s.v_over_cR_strained = r.v / s.c_R_strained, s.v_err_over_cR_strained = r.v_err / s.c_R_strained;
  s.dLdt_over_cR = r.length_rate_mean / s.c_R, s.dLdt_rms_over_cR = r.length_rate_rms / s.c_R;
  s.v_rms_over_cR = r.tip_rate_rms / s.c_R;
  s.moving = r.outcome != CrackOutcome::arrested && r.v > 0;
  s.dLdt_over_v = s.moving ? r.length_rate_mean / r.v : NAN;
  s.off_midline_fraction = r.broken_total ? static_cast<double>(r.broken_off_midline) / r.broken_total : 0.0;
  s.longest_branch = r.branches.empty() ? 0.0 : r.branches.front().length;
  s.macro_branch = r.outcome == CrackOutcome::branched;
  if (!run.resistance.empty()) {
    s.layer = measure_resistance(run.resistance_time, run.resistance, run.intact_resistance, run.layer_width, r);
    s.layer_rate_mean_over_cR = s.layer->rate_mean / s.c_R, s.layer_rate_rms_over_cR = s.layer->rate_rms / s.c_R;
    correlate_layer_rates(run, options.eps, s);
  }
  return s;
}

}  // namespace crnfrac
