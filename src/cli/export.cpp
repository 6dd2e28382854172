#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/lammps_data.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {

void add_export(CLI::App& app) {
  auto* cmd = app.add_subcommand("export", "write a sample as a LAMMPS data file (atom style angle)");
  struct Options {
    std::string input, output;
    double mass = 1.0;
  };
  auto opt = std::make_shared<Options>();
  add_input_file(cmd, opt->input, "sample file (H5MD)");
  cmd->add_option("-o,--output", opt->output, "LAMMPS data file to write")->required();
  cmd->add_option("--mass", opt->mass, "atom mass written to Masses")->capture_default_str()->check(positive);
  cmd->callback([opt] {
    check_outputs({opt->output}, {opt->input});
    const Sample sample = read_sample(opt->input);
    on_root([&] { write_lammps_data(opt->output, sample.network, opt->mass); });
    say("wrote {}: {} atoms, {} bonds\n", opt->output, sample.network.atom_count(), sample.network.bond_count());
  });
}

}  // namespace crnfrac::cli
