#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/rings.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {

void add_rings(CLI::App& app) {
  auto* cmd = app.add_subcommand("rings", "ring statistics and CRN quality figures of a sample (docs/crn.md)");
  struct Options {
    std::string input;
    Model model;
    bool json = false;
  };
  auto opt = std::make_shared<Options>();
  add_input_file(cmd, opt->input, "sample file (H5MD)");
  add_model_options(cmd, opt->model);
  cmd->add_flag("--json", opt->json, "print one JSON record");
  cmd->callback([opt] {
    const Sample sample = read_sample(opt->input);
    const Network& net = sample.network;
    const RingStatistics s = ring_statistics(net, opt->model);
    nlohmann::json rec;
    rec["file"] = opt->input;
    rec["atoms"] = net.atom_count();
    rec["bonds"] = net.bond_count();
    rec["rings_counted"] = s.closed;
    rec["rings_excluded_open"] = s.open;
    for (const auto& [n, k] : s.count) {
      rec["ring_count"][std::to_string(n)] = k;
      rec["P"][std::to_string(n)] = s.fraction(n);
    }
    for (const auto& [n, m] : s.neighbour_mean) rec["m"][std::to_string(n)] = m;
    rec["mean_ring_size"] = s.mean;
    rec["mu2"] = s.mu2;
    rec["weaire_sum"] = s.weaire_sum;
    rec["aboav_weaire"] = {{"convention", "m(n) = 6 - A + (6A + mu2)/n; weighted fit of n m(n) = (6 - A) n + c"},
                           {"A", s.aboav_A}, {"alpha", s.aboav_alpha}, {"slope", s.aboav_slope}, {"intercept", s.aboav_intercept}};
    rec["rms_angle_deviation_deg"] = s.rms_angle_deviation_deg;
    rec["rms_bond_deviation_over_a"] = s.rms_bond_deviation;
    rec["energy_per_atom"] = s.energy_per_atom;
    rec["energy_per_atom_over_kr_a2"] = s.energy_per_atom / (opt->model.k_r * opt->model.a * opt->model.a);
    rec["largest_hexagon_patch"] = s.largest_hexagon_patch;
    rec["crystalline_hexagons"] = s.crystalline_hexagons;
    rec["largest_crystallite"] = s.largest_crystallite;
    rec["coordination"] = {{"0", s.coordination[0]}, {"1", s.coordination[1]}, {"2", s.coordination[2]},
                           {"3", s.coordination[3]}, {">3", s.coordination[4]}};
    rec["crossing_bonds"] = s.crossing_bonds;
    if (opt->json) { print_json(rec); return; }
    say("{}: {} atoms, {} bonds; {} rings counted ({} open rings at cuts/edges excluded)\n", opt->input, net.atom_count(),
        net.bond_count(), s.closed, s.open);
    say("  n   count      P(n)     m(n)\n");
    for (const auto& [n, k] : s.count) {
      const auto m = s.neighbour_mean.find(n);
      say("  {:<3} {:<8} {:<9.5f} {}\n", n, k, s.fraction(n), m == s.neighbour_mean.end() ? "-" : fmt::format("{:.4f}", m->second));
    }
    say("  <n> = {:.6f}, mu2 = {:.5f}, sum P(n) n m(n) = {:.5f}\n", s.mean, s.mu2, s.weaire_sum);
    say("  Aboav-Weaire (classical m(n) = 6 - A + (6A + mu2)/n, weighted fit of n m(n) vs n): A = {:.4f} (alpha = A/6 = {:.4f})\n",
        s.aboav_A, s.aboav_alpha);
    say("  rms angle deviation {:.3f} deg, rms bond-length deviation {:.4f} a, energy/atom {:.6g}\n",
        s.rms_angle_deviation_deg, s.rms_bond_deviation, s.energy_per_atom);
    say("  crystallites: {} hexagons with six hexagon neighbours, the largest crystallite {} rings\n",
        s.crystalline_hexagons, s.largest_crystallite);
    say("  largest all-hexagon patch {} rings; coordination 0/1/2/3/>3: {}/{}/{}/{}/{}; crossing bond pairs {}\n",
        s.largest_hexagon_patch, s.coordination[0], s.coordination[1], s.coordination[2], s.coordination[3],
        s.coordination[4], s.crossing_bonds);
  });
}

}  // namespace crnfrac::cli
