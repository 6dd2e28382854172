#include "crnfrac/run_summary.hpp"

#include <cmath>

#include "crnfrac/error.hpp"
#include "crnfrac/material.hpp"

namespace crnfrac {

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
  }
  return s;
}

}  // namespace crnfrac
