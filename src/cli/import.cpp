#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/lammps_data.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {

void add_import(CLI::App& app) {
  auto* cmd = app.add_subcommand("import", "convert a LAMMPS data file (Atoms, Bonds) to a sample file");
  struct Options {
    std::string input, output;
    bool nonperiodic_x = false, nonperiodic_y = false;
  };
  auto opt = std::make_shared<Options>();
  add_input_file(cmd, opt->input, "LAMMPS data file");
  cmd->add_option("-o,--output", opt->output, "sample file to write (H5MD)")->required();
  cmd->add_flag("--nonperiodic-x", opt->nonperiodic_x, "x is not periodic (default: periodic, minimum-image bonds)");
  cmd->add_flag("--nonperiodic-y", opt->nonperiodic_y, "y is not periodic (default: periodic, or as a crnfrac-written file says)");
  cmd->callback([opt] {
    check_outputs({opt->output}, {opt->input});
    LammpsReadOptions read;
    if (opt->nonperiodic_x) read.periodic[0] = false;
    if (opt->nonperiodic_y) read.periodic[1] = false;
    const Network net = read_lammps_data(opt->input, read);
    const Parameters params{{"generator", std::string("lammps-import")}, {"source", opt->input}};
    on_root([&] { write_sample(opt->output, net, params); });
    say("wrote {}: {} atoms, {} bonds, box {:.6g} x {:.6g} ({} x {})\n", opt->output, net.atom_count(),
        net.bond_count(), net.box.length.x, net.box.length.y, net.box.periodic[0] ? "periodic" : "free",
        net.box.periodic[1] ? "periodic" : "free");
  });
}

}  // namespace crnfrac::cli
