// crnfrac summary: the crack measurements of a finished fracture run (docs/model.md, Crack measurements;
// options in docs/fracture.md).
#include <algorithm>
#include <cmath>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/run_summary.hpp"

namespace crnfrac::cli {

namespace {

// A number for the JSON record, or null when it is unknown (never NaN).
nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

std::string shown(double v, const char* format = "{:.4g}") {
  return std::isfinite(v) ? fmt::format(fmt::runtime(format), v) : std::string("unknown");
}

void print_json_record(const std::string& input, const RunSummary& s) {
  const CrackReport& r = s.crack;
  nlohmann::json lengths = nlohmann::json::array();
  for (const Branch& b : r.branches) lengths.push_back(b.length);
  nlohmann::json resistance = nullptr;
  if (s.layer)
    resistance = {{"samples_in_window", s.layer->samples},
                  {"R_final_over_R0", number_or_null(s.layer->final_relative)},
                  {"rate_mean_over_cR", number_or_null(s.layer_rate_mean_over_cR)},
                  {"rate_rms_over_cR", number_or_null(s.layer_rate_rms_over_cR)}};
  print_json({{"input", input},
              {"delta_ratio", number_or_null(s.delta_ratio)},
              {"delta", number_or_null(s.delta)},
              {"delta_G", number_or_null(s.delta_G)},
              {"eta", number_or_null(s.eta)},
              {"dt", number_or_null(s.dt)},
              {"c_R", number_or_null(s.c_R)},
              {"t_end", s.t_end},
              {"v", r.v},
              {"v_err", r.v_err},
              {"v_over_cR", number_or_null(s.v_over_cR)},
              {"v_over_cR_err", number_or_null(s.v_err_over_cR)},
              {"strain_yy", number_or_null(s.strain_yy)},
              {"c_R_strained", number_or_null(s.c_R_strained)},
              {"v_over_cR_strained", number_or_null(s.v_over_cR_strained)},
              {"v_over_cR_strained_err", number_or_null(s.v_err_over_cR_strained)},
              {"window", {{"t0", r.window_t0}, {"t1", r.window_t1}, {"x0", r.window_x0}, {"x1", r.window_x1},
                          {"tip_points", r.window_points},
                          {"longest_pause", {{"t0", r.pause_t0}, {"duration", r.pause_duration}, {"x", r.pause_x}}},
                          {"fitted", r.v_from_damage_front ? "damage front" : "main-crack tip"}}},
              {"tip_x_final", r.tip_x_final},
              {"t_last_advance", r.t_last_advance},
              {"dLdt_mean", r.length_rate_mean},
              {"dLdt_over_cR", number_or_null(s.dLdt_over_cR)},
              {"dLdt_rms_over_cR", number_or_null(s.dLdt_rms_over_cR)},
              {"v_rms_over_cR", number_or_null(s.v_rms_over_cR)},
              {"dLdt_over_v", number_or_null(s.dLdt_over_v)},
              {"smoothing_time", r.smoothing_time},
              {"broken_bonds", r.broken_total},
              {"main_path_bonds", r.main_path_bonds},
              {"off_midline_bonds", r.broken_off_midline},
              {"off_midline_fraction", s.off_midline_fraction},
              {"branches", {{"count", r.branches.size()}, {"lengths", lengths}, {"longest", s.longest_branch},
                            {"macro_reaches_end", s.macro_branch}}},
              {"resistance", resistance},
              {"resistance_rate_rms_over_cR", s.layer ? number_or_null(s.layer_rate_rms_over_cR) : nlohmann::json(nullptr)},
              {"corr_dRdt_dLdt", number_or_null(s.corr_layer_rate_length_rate)},
              {"corr_dRdt_v_tip", number_or_null(s.corr_layer_rate_tip_rate)},
              {"outcome", to_string(r.outcome)}});
}

void print_text(const std::string& input, const RunSummary& s) {
  const CrackReport& r = s.crack;
  say("{}: outcome {}\n", input, to_string(r.outcome));
  say("  Delta/Delta_G = {} (Delta = {}, Delta_G = {}), eta = {}, dt = {}, c_R = {}\n", shown(s.delta_ratio),
      shown(s.delta), shown(s.delta_G), shown(s.eta), shown(s.dt), shown(s.c_R));
  if (r.outcome == CrackOutcome::arrested)
    say("  arrested: the tip stopped at x = {:.4g} at t = {:.4g} (run ended at t = {:.4g}); v = 0\n", r.tip_x_final,
        r.t_last_advance, s.t_end);
  else
    say("  v/c_R = {} +- {} (v = {:.4g} +- {:.2g}); steady window t = {:.4g}..{:.4g}, x = {:.4g}..{:.4g} ({} points of "
        "the {})\n",
        shown(s.v_over_cR), shown(s.v_err_over_cR, "{:.2g}"), r.v, r.v_err, r.window_t0, r.window_t1, r.window_x0,
        r.window_x1, r.window_points,
        r.v_from_damage_front ? "damage front: the main tip jumped across the window" : "main-crack tip");
  if (r.outcome != CrackOutcome::arrested)
    say("  longest pause of the tip in the window: {:.4g} from t = {:.4g} at x = {:.4g} ({:.3g} of the window)\n",
        r.pause_duration, r.pause_t0, r.pause_x, r.pause_duration / std::max(r.window_t1 - r.window_t0, 1e-300));
  say("  uniformly strained strip (strain_yy {}): c_R_strained = {}, v/c_R_strained = {}\n", shown(s.strain_yy),
      shown(s.c_R_strained), shown(s.v_over_cR_strained));
  say("  dL/dt / c_R: mean {}, RMS {} (moving regression over {:.4g}); (dL/dt)/v = {} (straight zigzag: 0.722); "
      "tip velocity RMS / c_R {} (same smoothing)\n",
      shown(s.dLdt_over_cR), shown(s.dLdt_rms_over_cR), r.smoothing_time,
      s.moving ? shown(s.dLdt_over_v) : std::string("n/a (arrested)"), shown(s.v_rms_over_cR));
  say("  broken bonds {} (main path {}, off the midline {} = {:.3g}); branches {}, longest {:.4g}, macro-branch to the end: {}\n",
      r.broken_total, r.main_path_bonds, r.broken_off_midline, s.off_midline_fraction, r.branches.size(),
      s.longest_branch, s.macro_branch ? "yes" : "no");
  if (s.layer)
    say("  resistance: R/R0 at the end {}; conductance crack length rate / c_R: mean {}, RMS {} (same smoothing); "
        "its correlation with dL/dt {}, with the tip velocity {}\n",
        s.layer->final_relative == INFINITY ? std::string("inf (cut through)") : shown(s.layer->final_relative),
        shown(s.layer_rate_mean_over_cR), shown(s.layer_rate_rms_over_cR), shown(s.corr_layer_rate_length_rate, "{:.3f}"),
        shown(s.corr_layer_rate_tip_rate, "{:.3f}"));
}

}  // namespace

void add_summary(CLI::App& app) {
  auto* cmd = app.add_subcommand("summary", "crack measurements of a fracture run: v/c_R, dL/dt, branches, outcome");
  struct Options {
    std::string input;
    bool json = false;
    CrackOptions crack;
  };
  auto opt = std::make_shared<Options>();
  add_input_file(cmd, opt->input, "run file of crnfrac fracture");
  cmd->add_flag("--json", opt->json, "print a JSON record on stdout");
  cmd->add_option("--transient", opt->crack.transient_length, "tip advance left out at the start of the fit (< 0: W)")
      ->capture_default_str()->check(finite);
  cmd->add_option("--end-margin", opt->crack.end_margin, "end zone left out of the fit (< 0: W/4)")->capture_default_str()->check(finite);
  cmd->add_option("--smoothing-time", opt->crack.smoothing_time, "dL/dt regression window (< 0: time to advance 5 a at v)")
      ->capture_default_str()->check(finite);
  cmd->add_option("--arrest-fraction", opt->crack.arrest_fraction,
                  "arrested: short of the end and no tip advance in this last fraction of the run")
      ->capture_default_str()
      ->check(number_in(0.0, 1.0, "in [0, 1]"));
  cmd->callback([opt] {
    const RunSummary summary = summarise_run(read_run_record(opt->input), opt->input, opt->crack);
    if (opt->json) print_json_record(opt->input, summary);
    else print_text(opt->input, summary);
  });
}

}  // namespace crnfrac::cli
