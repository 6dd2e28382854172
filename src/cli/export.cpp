#include <fmt/format.h>
#include <fmt/os.h>

#include <algorithm>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/lammps_data.hpp"
#include "crnfrac/run_io.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {

namespace {

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

// One frame in LAMMPS's text dump format (https://docs.lammps.org/dump.html), as read_dump and
// OVITO read it: ids and types as in write_lammps_data (1 free, 2 bottom grip, 3 top grip), z = 0,
// then the fields the run stored (vx vy vz, ke, sxx syy sxy). A periodic axis spans [0, L); a free
// one is widened to enclose every atom.
void write_dump_frame(fmt::ostream& out, const RunFrame& f) {
  double lo[2] = {0.0, 0.0}, hi[2] = {f.box.length.x, f.box.length.y};
  for (int axis = 0; axis < 2; ++axis) {
    if (f.box.periodic[axis]) continue;
    for (const Vec2& p : f.position) {
      const double x = axis == 0 ? p.x : p.y;
      lo[axis] = std::min(lo[axis], x), hi[axis] = std::max(hi[axis], x);
    }
    const double margin = 1e-6 * (hi[axis] - lo[axis]) + 1e-6;
    lo[axis] -= margin, hi[axis] += margin;
  }
  auto boundary = [&](int axis) { return f.box.periodic[axis] ? "pp" : "ff"; };
  out.print("ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS {} {} pp\n{:.17g} {:.17g}\n{:.17g} {:.17g}\n"
            "-0.5 0.5\nITEM: ATOMS id type x y z",
            f.step, f.position.size(), boundary(0), boundary(1), lo[0], hi[0], lo[1], hi[1]);
  if (!f.velocity.empty()) out.print(" vx vy vz");
  if (!f.kinetic_energy.empty()) out.print(" ke");
  if (!f.stress.empty()) out.print(" sxx syy sxy");
  out.print("\n");
  for (std::size_t i = 0; i < f.position.size(); ++i) {
    const int type = f.grip[i] == Grip::bottom ? 2 : f.grip[i] == Grip::top ? 3 : 1;
    out.print("{} {} {:.9g} {:.9g} 0", i + 1, type, f.position[i].x, f.position[i].y);
    if (!f.velocity.empty()) out.print(" {:.9g} {:.9g} 0", f.velocity[i].x, f.velocity[i].y);
    if (!f.kinetic_energy.empty()) out.print(" {:.9g}", f.kinetic_energy[i]);
    if (!f.stress.empty()) out.print(" {:.9g} {:.9g} {:.9g}", f.stress[i][0], f.stress[i][1], f.stress[i][2]);
    out.print("\n");
  }
}

// Frame `frame` (-1: the last) or every frame of a run file into one dump, written atomically.
void write_dump(const std::string& run, const std::string& output, std::int64_t frame, bool all) {
  const hsize_t frames = run_frame_count(run);
  const hsize_t first = all ? 0 : frame < 0 ? frames - 1 : static_cast<hsize_t>(frame), last = all ? frames - 1 : first;
  const std::string tmp = temporary_name(output);
  std::size_t atoms = 0;
  try {
    auto out = fmt::output_file(tmp);
    for (hsize_t k = first; k <= last; ++k) {
      const RunFrame f = read_run_frame(run, k);
      write_dump_frame(out, f);
      atoms = f.position.size();
    }
    out.close();
  } catch (const std::system_error& e) {
    std::remove(tmp.c_str());
    throw InputError(fmt::format("{}: cannot write the dump ({})", output, e.what()));
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  commit_temporary(tmp, output);
  say("wrote {}: frames {}..{} of {} ({} atoms)\n", output, first, last, run, atoms);
}

}  // namespace

void add_export(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "export", "write a sample (or a run's strip, FILE.data) as a LAMMPS data file, or a run's frames as a LAMMPS dump");
  struct Options {
    std::string input, output;
    double mass = 1.0;
    std::int64_t frame = -1;
    bool all = false;
  };
  auto opt = std::make_shared<Options>();
  add_input_file(cmd, opt->input, "sample file (H5MD) or the run file of a fracture run");
  cmd->add_option("-o,--output", opt->output, "LAMMPS data file (sample; run: a name ending in .data) or dump (run) to write")
      ->required();
  cmd->add_option("--mass", opt->mass, "atom mass written to Masses")->capture_default_str()->check(positive);
  auto* frame = cmd->add_option("--frame", opt->frame, "run file: the frame to dump (0-based; default: the last)")
                    ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--all", opt->all, "run file: every frame into one dump")->excludes(frame);
  cmd->callback([opt] {
    check_outputs({opt->output}, {opt->input});
    const bool run = is_run_file(opt->input);
    const bool dump = opt->frame >= 0 || opt->all || !ends_with(opt->output, ".data");
    if (!run && (opt->frame >= 0 || opt->all))
      throw InputError(fmt::format("--frame/--all: {} is a sample, not a run file", opt->input));
    if (run && dump) {
      if (is_root()) write_dump(opt->input, opt->output, opt->frame, opt->all);
      return;
    }
    Network net;
    if (run) {
      h5::Handle file = h5::open_file(opt->input);
      net = read_network(file, opt->input, "/particles/reference");  // the strip the frames move
    } else {
      net = read_sample(opt->input).network;
    }
    on_root([&] { write_lammps_data(opt->output, net, opt->mass); });
    say("wrote {}: {} atoms, {} bonds\n", opt->output, net.atom_count(), net.bond_count());
  });
}

}  // namespace crnfrac::cli
