#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {

void add_lattice(CLI::App& app) {
  auto* cmd = app.add_subcommand("lattice", "write a perfect honeycomb sample (strip or torus)");
  struct Options {
    HoneycombSpec spec;
    std::string orientation = "zigzag";
    std::string output;
  };
  auto opt = std::make_shared<Options>();
  cmd->add_option("--width", opt->spec.width, "atom levels across y")->capture_default_str()->check(positive);
  cmd->add_option("--length", opt->spec.length, "atoms per level along x")->capture_default_str()->check(positive);
  cmd->add_option("--orientation", opt->orientation, "hexagon edge along x")
      ->capture_default_str()->check(CLI::IsMember({"zigzag", "armchair"}));
  cmd->add_flag("--periodic-y", opt->spec.periodic_y, "make a torus instead of a gripped strip");
  cmd->add_option("--a", opt->spec.a, "bond length a")->capture_default_str()->check(positive);
  cmd->add_option("-o,--output", opt->output, "sample file to write (H5MD)")->required();
  cmd->callback([opt] {
    check_outputs({opt->output}, {});
    opt->spec.orientation = opt->orientation == "zigzag" ? Orientation::zigzag : Orientation::armchair;
    const Network net = make_honeycomb(opt->spec);
    const Parameters params{
        {"generator", std::string("honeycomb")},
        {"orientation", opt->orientation},
        {"width", std::int64_t{opt->spec.width}},
        {"length", std::int64_t{opt->spec.length}},
        {"a", opt->spec.a},
        {"periodic_y", std::int64_t{opt->spec.periodic_y}},
        {"cut_density", honeycomb_cut_density(opt->spec.orientation, opt->spec.a)},
    };
    on_root([&] { write_sample(opt->output, net, params); });
    say("wrote {}: {} atoms, {} bonds, box {:.6g} x {:.6g}\n", opt->output, net.atom_count(), net.bond_count(),
        net.box.length.x, net.box.length.y);
  });
}

}  // namespace crnfrac::cli
