#include <cstdio>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/forces.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {

namespace {

void write_forces(const std::string& path, const std::vector<Vec2>& forces) {
  write_text_atomically(path, [&](std::FILE* out) {
    fmt::print(out, "# index fx fy\n");
    for (std::size_t i = 0; i < forces.size(); ++i) fmt::print(out, "{} {:.17g} {:.17g}\n", i, forces[i].x, forces[i].y);
  });
}

}  // namespace

void add_energy(CLI::App& app) {
  auto* cmd = app.add_subcommand("energy", "energy and forces of a sample under the paper's eq. (1)");
  struct Options {
    std::string input, forces;
    Model model;
    bool json = false;
  };
  auto opt = std::make_shared<Options>();
  add_input_file(cmd, opt->input, "sample file (H5MD)");
  add_model_options(cmd, opt->model);
  cmd->add_option("--forces", opt->forces, "write per-atom forces 'index fx fy' to this file");
  cmd->add_flag("--json", opt->json, "print a JSON record");
  cmd->callback([opt] {
    validate(opt->model);
    check_outputs({opt->forces}, {opt->input});
    const Sample sample = read_sample(opt->input);
    const Network& net = sample.network;
    std::vector<Vec2> forces(net.atom_count());
    const ForceResult r = evaluate(net, derive_angles(net), opt->model, forces);
    if (!opt->forces.empty()) on_root([&] { write_forces(opt->forces, forces); });
    if (opt->json) {
      print_json({{"atoms", net.atom_count()}, {"bonds", net.bond_count()}, {"E_bond", r.energy.bond},
                  {"E_angle", r.energy.angle}, {"E_total", r.energy.total()}});
    } else {
      say("atoms {}  bonds {}\nE_bond  {:.17g}\nE_angle {:.17g}\nE_total {:.17g}\n", net.atom_count(),
          net.bond_count(), r.energy.bond, r.energy.angle, r.energy.total());
    }
  });
}

}  // namespace crnfrac::cli
