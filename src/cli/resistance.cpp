#include <petscsys.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/resistance.hpp"
#include "crnfrac/run_io.hpp"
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

CutRule cut_rule(const std::string& name) {
  return name == "literal" ? CutRule::literal : name == "bisector" ? CutRule::bisector : CutRule::dual;
}

// R of one frame of a run file, from the frame's broken flags: the run's own R(t) computation
// (resistance_history over the strip, default grid) at the frame's time with just those bonds
// broken, so it equals the run's R(t) sample at that step.
void run_frame_resistance(const std::string& path, std::int64_t frame_option, const std::string& rule, bool json) {
  const RunRecord run = read_run_record(path);
  const hsize_t frames = run_frame_count(path);
  const hsize_t frame = frame_option < 0 ? frames - 1 : static_cast<hsize_t>(frame_option);
  const RunFrame f = read_run_frame(path, frame);
  std::vector<double> break_time(f.broken.size(), std::numeric_limits<double>::infinity());
  std::int64_t broken = 0;
  for (std::size_t b = 0; b < f.broken.size(); ++b)
    if (f.broken[b]) break_time[b] = std::min(run.break_time[b], f.time), ++broken;
  petsc_initialize();
  const double start = MPI_Wtime();
  const ResistanceHistory h = resistance_history(MPI_COMM_WORLD, run.reference, break_time, std::vector{f.time}, cut_rule(rule));
  const double seconds = MPI_Wtime() - start, r = h.resistance.front(), r0 = h.intact_resistance;
  if (json) {
    auto finite = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
    print_json({{"frame", frame}, {"step", f.step}, {"time", f.time}, {"nx", h.grid.nx}, {"ny", h.grid.ny},
                {"spacing", h.grid.spacing}, {"rule", rule}, {"broken_bonds", broken}, {"R", finite(r)}, {"R0", r0},
                {"R_over_R0", finite(r / r0)}, {"ranks", mpi_size()}, {"solve_seconds", seconds}});
  } else {
    say("frame {} of {} (step {}, t = {:.6g}): {} broken bonds\n", frame, frames, f.step, f.time, broken);
    say("grid {} x {} nodes, spacing {:.6g}, rule {}\n", h.grid.nx, h.grid.ny, h.grid.spacing, rule);
    say("R    {:.15g}\nR0   {:.15g}\nR/R0 {:.15g}\n", r, r0, r / r0);
  }
}

}  // namespace

void add_resistance(CLI::App& app) {
  auto* cmd = app.add_subcommand("resistance", "resistance of a conducting layer glued to a (cracked) sample");
  struct Options {
    std::string input, broken, rule = "dual", petsc_options;
    double spacing = 0.0, cut_length = 0.0;
    std::int64_t frame = -1;
    bool json = false;
  };
  auto opt = std::make_shared<Options>();
  add_input_file(cmd, opt->input,
                 "sample file (H5MD; its positions are the reference coordinates) or the run file of a fracture run");
  cmd->add_option("--frame", opt->frame, "with a run file: the frame whose broken bonds cut the layer (default: the last)")
      ->check(CLI::NonNegativeNumber);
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
    if (is_run_file(opt->input)) {
      if (!opt->broken.empty() || opt->cut_length > 0.0 || opt->spacing > 0.0 || !opt->petsc_options.empty())
        throw InputError(fmt::format("{}: a run file takes only --frame, --rule and --json (its frames say which bonds "
                                     "are broken; the grid is the run's own)", opt->input));
      run_frame_resistance(opt->input, opt->frame, opt->rule, opt->json);
      return;
    }
    if (opt->frame >= 0) throw InputError(fmt::format("--frame: {} is not a run file", opt->input));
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
    const std::vector<Segment> cracks = crack_segments(net, broken, cut_rule(opt->rule));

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
