// crnfrac fracture: the dynamic fracture run of a gripped strip (docs/fracture.md).
#include <cmath>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/fracture.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/run_io.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {

namespace {

// B, mu and density for c_R and the continuum Delta_G: closed forms for a honeycomb, else the
// sample's /parameters B and mu (density from /parameters, else atoms * m / strip area).
std::optional<ElasticConstants> sample_moduli(const Sample& sample, const std::string& path, const Model& model,
                                              double grip_separation) {
  if (made_by(sample.parameters, "honeycomb")) return honeycomb_elastic(model);
  const auto B = number_parameter(sample.parameters, "B"), mu = number_parameter(sample.parameters, "mu");
  if (!B || !mu) return std::nullopt;
  // The stored moduli belong to the model they were measured with: a run with other force
  // constants would get a wrong c_R and Delta_G.
  for (const auto& [key, value] : {std::pair{"k_r", model.k_r}, {"k_theta", model.k_theta}, {"a", model.a}}) {
    const auto measured_with = number_parameter(sample.parameters, key);
    if (measured_with && *measured_with != value)
      throw InputError(fmt::format("{}: {} = {} in this run, but the sample's moduli B and mu (/parameters, for c_R and "
                                   "Delta_G) were measured with {} = {}: regenerate the sample with this model",
                                   path, key, value, key, *measured_with));
  }
  ElasticConstants m;
  m.B = *B;
  m.mu = *mu;
  const double area = sample.network.box.length.x * grip_separation;
  m.density = number_parameter(sample.parameters, "density").value_or(sample.network.atom_count() * model.mass / area);
  return m;
}

// The torus whose uniformly strained state models the strip's interior (for c_R_strained): the
// deck's 'torus' sample; else, for a honeycomb strip, a small honeycomb torus of the strip's
// orientation and bond length; else none. A CRN strip cannot be closed back into its torus (the
// seam's bonds and the torus height are not stored), so CRN runs need the 'torus' key.
std::optional<Network> sample_torus(const FractureConfig& config, const Sample& strip) {
  if (!config.torus.empty()) {
    const Network torus = read_sample(config.torus).network;
    if (!(torus.box.periodic[0] && torus.box.periodic[1]))
      throw InputError(config.torus + ": torus: must be periodic in x and y (crnfrac generate --periodic-y)");
    if (torus.atom_count() != strip.network.atom_count() ||
        std::abs(torus.box.length.x - strip.network.box.length.x) > 1e-9 * strip.network.box.length.x)
      say("note: torus {} is not the strip's own torus (atoms or length differ): it stands for the same material\n",
          config.torus);
    return torus;
  }
  if (!made_by(strip.parameters, "honeycomb")) return std::nullopt;
  const auto orientation = strip.parameters.find("orientation");
  const bool armchair = orientation != strip.parameters.end() &&
                        std::holds_alternative<std::string>(orientation->second) &&
                        std::get<std::string>(orientation->second) == "armchair";
  return make_honeycomb({.width = armchair ? 4 : 8, .length = 4,
                         .orientation = armchair ? Orientation::armchair : Orientation::zigzag, .periodic_y = true,
                         .a = number_parameter(strip.parameters, "a").value_or(config.model.a)});
}

}  // namespace

void add_fracture(CLI::App& app) {
  auto* cmd = app.add_subcommand("fracture", "dynamic mode-I fracture of a gripped strip (run it under mpirun -n P)");
  struct Options {
    std::string deck, output = "run.h5";
    std::vector<std::string> set;
    bool restart = false, json = false;
  };
  auto opt = std::make_shared<Options>();
  cmd->add_option("deck", opt->deck, "TOML deck of keys (docs/fracture.md); optional")->check(CLI::ExistingFile);
  cmd->add_option("--set", opt->set, "override a deck key: --set key=value (repeatable)")->allow_extra_args(false);
  cmd->add_option("-o,--output", opt->output, "run file to write (H5MD; an .xmf companion goes beside it)")->capture_default_str();
  cmd->add_flag("--restart", opt->restart, "continue an interrupted run from its newer checkpoint");
  cmd->add_flag("--json", opt->json, "print a final JSON record on stdout");
  cmd->callback([opt] {
    const FractureConfig config = read_fracture_config(opt->deck, opt->set);
    check_outputs({opt->output, RunFile::partial_name(opt->output), checkpoint_name(opt->output, 0),
                   checkpoint_name(opt->output, 1)},
                  {opt->deck, config.sample, config.torus});
    const Sample sample = read_sample(config.sample);
    const auto [bottom, top] = grip_levels(sample.network, config.sample);  // InputError without grip rows
    const double separation = top - bottom;
    const auto moduli = sample_moduli(sample, config.sample, config.model, separation);
    const FractureResult r =
        run_fracture(config, sample, moduli, opt->output, opt->restart, MPI_COMM_WORLD, sample_torus(config, sample));
    if (opt->json)
      print_json({{"output", opt->output}, {"ranks", mpi_size()}, {"steps", r.final.step}, {"steps_run", r.steps_run},
                  {"time", r.final.time}, {"seconds", r.seconds}, {"atom_steps_per_s", r.atom_steps_per_s},
                  {"broken_bonds", r.final.broken_bonds}, {"tip_x", r.final.tip_x},
                  {"tip_reached_end", r.tip_reached_end}, {"arrested", r.arrested}, {"delta", r.delta}, {"delta_G", r.delta_G}, {"c_R", r.c_R},
                  {"strain_yy", r.strain_yy}, {"c_R_strained", std::isfinite(r.c_R_strained) ? nlohmann::json(r.c_R_strained) : nlohmann::json(nullptr)},
                  {"E_kinetic", r.final.kinetic}, {"E_potential", r.final.potential},
                  {"E_dissipated", r.final.dissipated}, {"E_removed_at_breaks", r.final.removed_at_breaks},
                  {"E_total", r.final.total()}});
  });
}

}  // namespace crnfrac::cli
