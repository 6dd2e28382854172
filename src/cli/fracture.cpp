// crnfrac fracture: the dynamic fracture run of a gripped strip (docs/fracture.md).
#include <cmath>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/fracture.hpp"
#include "crnfrac/material.hpp"
#include "crnfrac/run_io.hpp"
#include "crnfrac/sample_io.hpp"
#include "crnfrac/strip.hpp"

namespace crnfrac::cli {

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
    StripTorus torus = strip_torus(config.torus, sample, config.model.a);
    if (!torus.own)
      say("note: torus {} is not the strip's own torus (atoms or length differ): it stands for the same material\n",
          config.torus);
    const FractureResult r =
        run_fracture(config, sample, moduli, opt->output, opt->restart, MPI_COMM_WORLD, torus.torus);
    if (!opt->json) return;
    nlohmann::json record = {{"output", opt->output}, {"ranks", mpi_size()}, {"steps", r.final.step}, {"steps_run", r.steps_run},
                  {"time", r.final.time}, {"seconds", r.seconds}, {"atom_steps_per_s", r.atom_steps_per_s},
                  {"broken_bonds", r.final.broken_bonds}, {"tip_x", r.final.tip_x},
                  {"tip_reached_end", r.tip_reached_end}, {"arrested", r.arrested}, {"delta", r.delta}, {"delta_G", r.delta_G}, {"c_R", r.c_R},
                  {"strain_yy", r.strain_yy}, {"c_R_strained", std::isfinite(r.c_R_strained) ? nlohmann::json(r.c_R_strained) : nlohmann::json(nullptr)},
                  {"E_kinetic", r.final.kinetic}, {"E_potential", r.final.potential},
                  {"E_dissipated", r.final.dissipated}, {"E_removed_at_breaks", r.final.removed_at_breaks},
                  {"E_total", r.final.total()}, {"cpu_seconds", r.cpu_seconds}, {"machine", machine_record()}};
    if (r.resistance)
      record.update({{"resistance_solves", r.resistance->solves}, {"resistance_iterations", r.resistance->iterations},
                     {"resistance_setup_seconds", r.resistance->setup_seconds},
                     {"resistance_factor_updates", r.resistance->factor_updates},
                     {"resistance_factorisations", r.resistance->factorisations},
                     {"resistance_seconds", r.resistance->seconds}, {"resistance_cpu_seconds", r.resistance->cpu_seconds}});
    print_json(record);
  });
}

}  // namespace crnfrac::cli
