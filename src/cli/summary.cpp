// crnfrac summary: the crack measurements of a finished fracture run (physics.md section 4,
// docs/fracture.md "Crack measurements").
#include <cmath>
#include <optional>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/crack.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/run_io.hpp"

namespace crnfrac::cli {

namespace {

// A number for the JSON record, or null when it is unknown (never NaN).
nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

std::string shown(double v, const char* format = "{:.4g}") {
  return std::isfinite(v) ? fmt::format(fmt::runtime(format), v) : std::string("unknown");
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
    const RunRecord run = read_run_record(opt->input);
    const Parameters& p = run.parameters;
    auto param = [&](const char* key) { return number_parameter(p, key).value_or(NAN); };
    CrackOptions options = opt->crack;
    const double a = param("a"), break_ratio = param("break_ratio");
    if (!std::isfinite(a) || !std::isfinite(break_ratio))
      throw InputError(opt->input + ": /parameters lacks a or break_ratio: not a crnfrac fracture run file");
    options.a = a;
    options.eps = a * break_ratio;
    options.arrest_time = number_parameter(p, "arrest_time").value_or(0.0);  // the run stopped by this rule
    const CrackReport r = measure_crack(run.reference, run.break_time, run.seed, run.t_end, options);

    const double delta = param("delta_resolved"), delta_G = param("delta_G"), c_R = param("c_R");
    const double ratio = delta / delta_G;  // NaN (shown as unknown / null) without Delta_G
    const double v_cR = r.v / c_R, v_err_cR = r.v_err / c_R;
    // The Rayleigh speed of the uniformly strained strip (run files from before it was stored: unknown).
    const double c_R_strained = param("c_R_strained"), v_cR_strained = r.v / c_R_strained;
    const bool moving = r.outcome != CrackOutcome::arrested && r.v > 0;
    const double dLdt_v = moving ? r.length_rate_mean / r.v : NAN;
    const double off_fraction = r.broken_total ? static_cast<double>(r.broken_off_midline) / r.broken_total : 0.0;
    const double longest = r.branches.empty() ? 0.0 : r.branches.front().length;
    const bool macro = r.outcome == CrackOutcome::branched;
    nlohmann::json lengths = nlohmann::json::array();
    for (const Branch& b : r.branches) lengths.push_back(b.length);
    std::optional<ResistanceReport> layer;
    if (!run.resistance.empty())
      layer = measure_resistance(run.resistance_time, run.resistance, run.intact_resistance, run.layer_width, r);
    nlohmann::json resistance = nullptr;
    if (layer)
      resistance = {{"samples_in_window", layer->samples},
                    {"R_final_over_R0", number_or_null(layer->final_relative)},
                    {"rate_mean_over_cR", number_or_null(layer->rate_mean / c_R)},
                    {"rate_rms_over_cR", number_or_null(layer->rate_rms / c_R)}};

    if (opt->json) {
      print_json({{"input", opt->input},
                  {"delta_ratio", number_or_null(ratio)},
                  {"delta", number_or_null(delta)},
                  {"delta_G", number_or_null(delta_G)},
                  {"eta", number_or_null(param("eta"))},
                  {"dt", number_or_null(param("dt"))},
                  {"c_R", number_or_null(c_R)},
                  {"t_end", run.t_end},
                  {"v", r.v},
                  {"v_err", r.v_err},
                  {"v_over_cR", number_or_null(v_cR)},
                  {"v_over_cR_err", number_or_null(v_err_cR)},
                  {"strain_yy", number_or_null(param("strain_yy"))},
                  {"c_R_strained", number_or_null(c_R_strained)},
                  {"v_over_cR_strained", number_or_null(v_cR_strained)},
                  {"v_over_cR_strained_err", number_or_null(r.v_err / c_R_strained)},
                  {"window", {{"t0", r.window_t0}, {"t1", r.window_t1}, {"x0", r.window_x0}, {"x1", r.window_x1},
                              {"tip_points", r.window_points},
                              {"fitted", r.v_from_damage_front ? "damage front" : "main-crack tip"}}},
                  {"tip_x_final", r.tip_x_final},
                  {"t_last_advance", r.t_last_advance},
                  {"dLdt_mean", r.length_rate_mean},
                  {"dLdt_over_cR", number_or_null(r.length_rate_mean / c_R)},
                  {"dLdt_rms_over_cR", number_or_null(r.length_rate_rms / c_R)},
                  {"v_rms_over_cR", number_or_null(r.tip_rate_rms / c_R)},
                  {"dLdt_over_v", number_or_null(dLdt_v)},
                  {"smoothing_time", r.smoothing_time},
                  {"broken_bonds", r.broken_total},
                  {"main_path_bonds", r.main_path_bonds},
                  {"off_midline_bonds", r.broken_off_midline},
                  {"off_midline_fraction", off_fraction},
                  {"branches", {{"count", r.branches.size()}, {"lengths", lengths}, {"longest", longest},
                                {"macro_reaches_end", macro}}},
                  {"resistance", resistance},
                  {"resistance_rate_rms_over_cR", layer ? number_or_null(layer->rate_rms / c_R) : nlohmann::json(nullptr)},
                  {"outcome", to_string(r.outcome)}});
      return;
    }
    say("{}: outcome {}\n", opt->input, to_string(r.outcome));
    say("  Delta/Delta_G = {} (Delta = {}, Delta_G = {}), eta = {}, dt = {}, c_R = {}\n", shown(ratio), shown(delta),
        shown(delta_G), shown(param("eta")), shown(param("dt")), shown(c_R));
    if (r.outcome == CrackOutcome::arrested)
      say("  arrested: the tip stopped at x = {:.4g} at t = {:.4g} (run ended at t = {:.4g}); v = 0\n", r.tip_x_final,
          r.t_last_advance, run.t_end);
    else
      say("  v/c_R = {} +- {} (v = {:.4g} +- {:.2g}); steady window t = {:.4g}..{:.4g}, x = {:.4g}..{:.4g} ({} points of "
          "the {})\n",
          shown(v_cR), shown(v_err_cR, "{:.2g}"), r.v, r.v_err, r.window_t0, r.window_t1, r.window_x0, r.window_x1,
          r.window_points, r.v_from_damage_front ? "damage front: the main tip jumped across the window" : "main-crack tip");
    say("  uniformly strained strip (strain_yy {}): c_R_strained = {}, v/c_R_strained = {}\n", shown(param("strain_yy")),
        shown(c_R_strained), shown(v_cR_strained));
    say("  dL/dt / c_R: mean {}, RMS {} (moving regression over {:.4g}); (dL/dt)/v = {} (straight zigzag: 0.722); "
        "tip velocity RMS / c_R {} (same smoothing)\n",
        shown(r.length_rate_mean / c_R), shown(r.length_rate_rms / c_R), r.smoothing_time,
        moving ? shown(dLdt_v) : std::string("n/a (arrested)"), shown(r.tip_rate_rms / c_R));
    say("  broken bonds {} (main path {}, off the midline {} = {:.3g}); branches {}, longest {:.4g}, macro-branch to the end: {}\n",
        r.broken_total, r.main_path_bonds, r.broken_off_midline, off_fraction, r.branches.size(), longest,
        macro ? "yes" : "no");
    if (layer)
      say("  resistance: R/R0 at the end {}; conductance crack length rate / c_R: mean {}, RMS {} (same smoothing)\n",
          layer->final_relative == INFINITY ? std::string("inf (cut through)") : shown(layer->final_relative),
          shown(layer->rate_mean / c_R), shown(layer->rate_rms / c_R));
  });
}

}  // namespace crnfrac::cli
