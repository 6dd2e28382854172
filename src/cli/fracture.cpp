// crnfrac fracture: the dynamic fracture run of a gripped strip (docs/fracture.md).
#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/fracture.hpp"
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
    const Sample sample = read_sample(config.sample);
    const auto [bottom, top] = grip_levels(sample.network, config.sample);  // InputError without grip rows
    const double separation = top - bottom;
    const auto moduli = sample_moduli(sample, config.sample, config.model, separation);
    const FractureResult r = run_fracture(config, sample, moduli, opt->output, opt->restart, MPI_COMM_WORLD);
    if (opt->json)
      print_json({{"output", opt->output}, {"ranks", mpi_size()}, {"steps", r.final.step}, {"steps_run", r.steps_run},
                  {"time", r.final.time}, {"seconds", r.seconds}, {"atom_steps_per_s", r.atom_steps_per_s},
                  {"broken_bonds", r.final.broken_bonds}, {"tip_x", r.final.tip_x},
                  {"tip_reached_end", r.tip_reached_end}, {"arrested", r.arrested}, {"delta", r.delta}, {"delta_G", r.delta_G}, {"c_R", r.c_R},
                  {"E_kinetic", r.final.kinetic}, {"E_potential", r.final.potential},
                  {"E_dissipated", r.final.dissipated}, {"E_removed_at_breaks", r.final.removed_at_breaks},
                  {"E_total", r.final.total()}});
  });
}

}  // namespace crnfrac::cli
