#include <petscsys.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/resistance.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {

namespace {

// One bond index per line; blank lines and '#' comments are skipped.
std::vector<std::int32_t> read_broken_bonds(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("{}: cannot read broken-bond list", path));
  std::vector<std::int32_t> bonds;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    line = line.substr(0, line.find('#'));
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::size_t used = 0;
    long long value = -1;
    try {
      value = std::stoll(line, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || line.find_first_not_of(" \t\r", used) != std::string::npos || value < 0 ||
        value > std::numeric_limits<std::int32_t>::max())
      throw InputError(fmt::format("{}:{}: expected one bond index >= 0, got '{}'", path, number, line));
    bonds.push_back(static_cast<std::int32_t>(value));
  }
  return bonds;
}

}  // namespace

void add_resistance(CLI::App& app) {
  auto* cmd = app.add_subcommand("resistance", "resistance of a conducting layer glued to a (cracked) sample");
  struct Options {
    std::string input, broken, rule = "dual", petsc_options;
    double spacing = 0.0, cut_length = 0.0;
    bool json = false;
  };
  auto opt = std::make_shared<Options>();
  add_input_file(cmd, opt->input, "sample file (H5MD); its positions are the reference coordinates");
  auto* broken = cmd->add_option("--broken", opt->broken, "file of broken bond indices, one per line")
                     ->check(CLI::ExistingFile);
  cmd->add_option("--cut-length", opt->cut_length, "cut the bonds crossing the midline with midpoint x < L")
      ->excludes(broken)
      ->check(non_negative);
  cmd->add_option("--spacing", opt->spacing, "grid spacing h (default: half the mean bond length)")
      ->check(positive);
  cmd->add_option("--rule", opt->rule,
                  "crack segment of a broken bond: dual edge (ring centroids), perpendicular bisector, the bond")
      ->capture_default_str()
      ->check(CLI::IsMember({"dual", "bisector", "literal"}));
  cmd->add_option("--petsc-options", opt->petsc_options, "PETSc options, e.g. '-res_pc_type hypre -res_ksp_monitor'");
  cmd->add_flag("--json", opt->json, "print a JSON record");
  cmd->callback([opt] {
    const Sample sample = read_sample(opt->input);
    const Network& net = sample.network;
    if (net.bond_count() == 0) throw InputError(fmt::format("{}: the sample has no bonds", opt->input));
    const double spacing = opt->spacing > 0.0 ? opt->spacing : default_grid_spacing(net);
    const ResistorGrid grid = grid_covering(net.position, spacing);

    std::vector<std::int32_t> broken;
    if (!opt->broken.empty()) {
      broken = read_broken_bonds(opt->broken);
    } else if (opt->cut_length > 0.0) {
      const double y_mid = grid.origin.y + 0.5 * (grid.ny - 1) * grid.spacing;
      broken = straight_cut_bonds(net, y_mid, opt->cut_length);
    }
    const CutRule rule = opt->rule == "literal"    ? CutRule::literal
                         : opt->rule == "bisector" ? CutRule::bisector
                                                   : CutRule::dual;
    const std::vector<Segment> cracks = crack_segments(net, broken, rule);

    petsc_initialize();
    if (!opt->petsc_options.empty() && PetscOptionsInsertString(nullptr, opt->petsc_options.c_str()) != 0)
      throw InputError(fmt::format("--petsc-options '{}': PETSc cannot parse it: {}", opt->petsc_options, petsc_error_message()));
    ResistanceSolver solver(MPI_COMM_WORLD, grid);
    const double start = MPI_Wtime();
    const ResistanceResult r = solver.solve(cracks);
    const double seconds = MPI_Wtime() - start;

    if (opt->json) {
      // JSON has no infinity: an open circuit is null.
      auto finite = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
      print_json({{"nx", grid.nx}, {"ny", grid.ny}, {"spacing", grid.spacing}, {"rule", opt->rule},
                  {"broken_bonds", broken.size()}, {"removed_edges", r.removed_edges},
                  {"pinned_nodes", r.pinned_nodes}, {"connected", r.connected}, {"R", finite(r.resistance)},
                  {"R0", r.intact_resistance}, {"R_over_R0", finite(r.relative())}, {"I_top", r.current_top},
                  {"I_bottom", r.current_bottom}, {"iterations", r.iterations}, {"reason", r.converged_reason},
                  {"ranks", mpi_size()}, {"solve_seconds", seconds}});
    } else {
      say("grid {} x {} nodes, spacing {:.6g}, rule {}\n", grid.nx, grid.ny, grid.spacing, opt->rule);
      say("broken bonds {}  removed edges {}  pinned nodes {}\n", broken.size(), r.removed_edges, r.pinned_nodes);
      say("R    {:.15g}\nR0   {:.15g}\nR/R0 {:.15g}\n", r.resistance, r.intact_resistance, r.relative());
      say("iterations {} ({})  solve {:.3f} s on {} ranks\n", r.iterations, r.converged_reason, seconds, mpi_size());
    }
  });
}

}  // namespace crnfrac::cli
