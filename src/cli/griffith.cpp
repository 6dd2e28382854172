#include <optional>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/griffith.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {

void add_griffith(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "griffith", "Griffith displacement Delta_G of a gripped strip (Delta = TOTAL relative grip displacement)");
  struct Options {
    std::string input;
    Model model;
    std::optional<double> B, mu;
    bool json = false;
  };
  auto opt = std::make_shared<Options>();
  add_input_file(cmd, opt->input, "strip sample file (H5MD): periodic in x, grips at the bottom and top");
  add_model_options(cmd, opt->model);
  cmd->add_option("--B", opt->B, "2D bulk modulus for the continuum value (default: closed form for a honeycomb, else the sample's /parameters B)")->check(finite);
  cmd->add_option("--mu", opt->mu, "2D shear modulus for the continuum value (default as for --B)")->check(finite);
  cmd->add_flag("--json", opt->json, "print a JSON record");
  cmd->callback([opt] {
    validate(opt->model);
    const Sample sample = read_sample(opt->input);
    const Parameters& params = sample.parameters;
    // Moduli for the continuum (B + mu) / (2 W): explicit options, else the honeycomb closed
    // form, else what the generator stored (a CRN's measured torus values).
    ElasticConstants moduli;
    std::string source;
    if (opt->B || opt->mu) {
      if (!(opt->B && opt->mu)) throw InputError("griffith: give both --B and --mu, or neither");
      moduli.B = *opt->B;
      moduli.mu = *opt->mu;
      source = "options";
    } else if (made_by(params, "honeycomb")) {
      moduli = honeycomb_elastic(opt->model);
      source = "honeycomb closed form";
    } else if (const auto B = number_parameter(params, "B"), mu = number_parameter(params, "mu"); B && mu) {
      moduli.B = *B;
      moduli.mu = *mu;
      source = "sample /parameters";
    } else {
      throw InputError(opt->input + ": no moduli for the continuum Delta_G: the sample is not a honeycomb and has no "
                       "/parameters B and mu; pass --B and --mu (e.g. from crnfrac elastic on the matching torus)");
    }
    if (!(moduli.B + moduli.mu > 0.0)) throw InputError(fmt::format("griffith: B + mu = {} must be > 0", moduli.B + moduli.mu));
    Griffith g;
    try {
      g = compute_griffith(sample.network, opt->model, moduli);
    } catch (const InputError& e) {
      throw InputError(opt->input + ": " + e.what());  // name the file the strip came from
    }
    if (opt->json) {
      print_json({{"delta_G", g.delta_G}, {"delta_G_discrete", g.delta_G_discrete},
                  {"delta_G_continuum", g.delta_G_continuum}, {"n_b", g.n_b}, {"W", g.W}, {"L_x", g.length},
                  {"C_discrete", g.C_discrete}, {"C_continuum", g.C_continuum}, {"B", moduli.B},
                  {"mu", moduli.mu}, {"moduli_source", source}, {"E_b", opt->model.broken_bond_energy()},
                  {"delta_convention", "total relative grip displacement"}});
      return;
    }
    say("{}: W = {:.10g} (grip to grip), L_x = {:.10g}\n", opt->input, g.W, g.length);
    say("n_b = {:.10g} bonds per length (min cut), E_b = {:.10g}\n", g.n_b, opt->model.broken_bond_energy());
    say("C discrete  = {:.8e}   C continuum = {:.8e}  (B = {:.8g}, mu = {:.8g} from {})\n", g.C_discrete,
        g.C_continuum, moduli.B, moduli.mu, source);
    say("Delta_G (total grip displacement): discrete {:.6f}, continuum {:.6f} ({:+.3f}%)\n", g.delta_G_discrete,
        g.delta_G_continuum, 100.0 * (g.delta_G_continuum / g.delta_G_discrete - 1.0));
  });
}

}  // namespace crnfrac::cli
