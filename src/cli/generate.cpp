#include <cstdio>
#include <optional>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/cpu_time.hpp"
#include "crnfrac/crn.hpp"
#include "crnfrac/elastic.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/newton_relax.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/resistance.hpp"
#include "crnfrac/rings.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {

namespace {

struct GenerateOptions {
  std::string deck, output, checkpoint, minimiser = "auto";
  Model model;
  int width = 0, length = 0, min_ring = 0, max_ring = 0, local_radius = 0;
  std::uint64_t seed = 0;
  bool periodic_y = false, resume = false, elastic = true, quiet = false;
  double checkpoint_seconds = 300.0, progress_seconds = 10.0;
};

// Quality figures of the torus, keyed for /parameters (docs/crn.md, Measured quality).
void add_quality(Parameters& p, const RingStatistics& s) {
  for (const auto& [n, count] : s.count) p[fmt::format("P{}", n)] = s.fraction(n);
  p["ring_mean"] = s.mean;
  p["mu2"] = s.mu2;
  p["aboav_A"] = s.aboav_A;
  p["aboav_alpha"] = s.aboav_alpha;
  p["weaire_sum"] = s.weaire_sum;
  p["rms_angle_deviation_deg"] = s.rms_angle_deviation_deg;
  p["rms_bond_deviation"] = s.rms_bond_deviation;
  p["energy_per_atom"] = s.energy_per_atom;
  p["largest_hexagon_patch"] = std::int64_t{s.largest_hexagon_patch};
  p["crystalline_hexagons"] = s.crystalline_hexagons;
  p["largest_crystallite"] = std::int64_t{s.largest_crystallite};
  p["crossing_bonds"] = s.crossing_bonds;
  p["undercoordinated_atoms"] = s.coordination[0] + s.coordination[1] + s.coordination[2];
}

Parameters describe(const CrnOptions& o, const Model& m, const std::string& deck) {
  const CrnSchedule& s = o.schedule;
  return {{"generator", std::string("www")},
          {"deck", deck},
          {"width", std::int64_t{o.width}},
          {"length", std::int64_t{o.length}},
          {"seed", static_cast<std::int64_t>(o.seed)},
          {"a", m.a},
          {"k_r", m.k_r},
          {"k_theta", m.k_theta},
          {"min_ring", std::int64_t{o.rules.min_ring}},
          {"max_ring", std::int64_t{o.rules.max_ring}},
          {"local_radius", std::int64_t{o.local_radius}},
          {"local_force_tolerance", o.local_fire.force_tolerance},
          {"reject_stiffness", o.local_fire.k_soft},
          {"sweep_attempts", o.sweep_attempts},
          {"kT_randomise", s.kT_randomise},
          {"randomise_switches", s.randomise_switches},
          {"randomise_attempt_limit", s.randomise_attempt_limit},
          {"kT_final", s.kT_final},
          {"cooling_stages", std::int64_t{s.cooling_stages}},
          {"stage_attempts", s.stage_attempts},
          {"quench_attempts", s.quench_attempts},
          {"long_bond_rounds", std::int64_t{s.long_bond_rounds}},
          {"long_bond_length", s.long_bond_length},
          {"long_bond_keep_hexagons", std::int64_t{s.long_bond_keep_hexagons}},
          {"long_bond_keep_crystallites", std::int64_t{s.long_bond_keep_crystallites}}};
}

}  // namespace

void add_generate(CLI::App& app) {
  auto* cmd = app.add_subcommand("generate",
                                 "make a 2D WWW continuous random network (bond switching on a honeycomb torus); "
                                 "writes the gripped strip, or the torus with --periodic-y");
  auto opt = std::make_shared<GenerateOptions>();
  cmd->add_option("deck", opt->deck, "TOML input deck (docs/crn.md); defaults without")->check(CLI::ExistingFile);
  cmd->add_option("--width", opt->width, "atom levels across y (multiple of 4)");
  cmd->add_option("--length", opt->length, "atoms per level along x");
  cmd->add_option("--seed", opt->seed, "random seed");
  cmd->add_option("--min-ring", opt->min_ring, "smallest ring allowed (4-6)");
  cmd->add_option("--max-ring", opt->max_ring, "largest ring allowed (>= 7)");
  cmd->add_option("--local-radius", opt->local_radius, "bonds from the switched bond that relax locally");
  add_model_options(cmd, opt->model);
  cmd->add_flag("--periodic-y", opt->periodic_y, "write the torus instead of the fracture strip");
  cmd->add_flag("!--no-elastic", opt->elastic, "skip measuring B, mu, c_R of the torus");
  cmd->add_option("--minimiser", opt->minimiser,
                  "closing and elastic relaxations: fire, newton (Newton-Krylov, PETSc), or auto (newton above 200000 atoms)")
      ->capture_default_str();
  cmd->add_option("--checkpoint", opt->checkpoint, "checkpoint file (default: OUTPUT.checkpoint)");
  cmd->add_option("--checkpoint-seconds", opt->checkpoint_seconds, "wall time between checkpoints")
      ->capture_default_str()->check(positive);
  cmd->add_flag("--resume", opt->resume, "continue from the checkpoint");
  cmd->add_option("--progress-seconds", opt->progress_seconds, "wall time between progress lines on stderr")
      ->capture_default_str()->check(positive);
  cmd->add_flag("-q,--quiet", opt->quiet, "no progress lines");
  cmd->add_option("-o,--output", opt->output, "sample file to write (H5MD)")->required();

  cmd->callback([cmd, opt] {
    CrnOptions options;
    Model model;
    if (!opt->deck.empty()) read_crn_deck(opt->deck, options, model);
    auto given = [&](const char* name) { return cmd->get_option(name)->count() > 0; };
    if (given("--width")) options.width = opt->width;
    if (given("--length")) options.length = opt->length;
    if (given("--seed")) options.seed = opt->seed;
    if (given("--min-ring")) options.rules.min_ring = opt->min_ring;
    if (given("--max-ring")) options.rules.max_ring = opt->max_ring;
    if (given("--local-radius")) options.local_radius = opt->local_radius;
    if (given("--a")) model.a = opt->model.a;
    if (given("--k-r")) model.k_r = opt->model.k_r;
    if (given("--k-theta")) model.k_theta = opt->model.k_theta;
    if (given("--break-ratio")) model.break_ratio = opt->model.break_ratio;
    if (given("--mass")) model.mass = opt->model.mass;
    const Minimiser minimiser = parse_minimiser(opt->minimiser, "--minimiser");
    options.closing_minimiser = minimiser;
    validate(options, model);  // on every rank, before any rank starts work
    if (uses_newton(minimiser, static_cast<std::size_t>(options.width) * options.length)) petsc_initialize();

    CrnRun run;
    run.checkpoint = opt->checkpoint.empty() ? opt->output + ".checkpoint" : opt->checkpoint;
    check_outputs({opt->output, run.checkpoint}, {opt->deck});
    run.checkpoint_seconds = opt->checkpoint_seconds;
    run.resume = opt->resume;
    run.progress_seconds = opt->progress_seconds;
    if (!opt->quiet) run.progress = [](const std::string& line) { fmt::print(stderr, "{}\n", line); };

    // Every rank takes part (the tiles are shared out; the network is the same at any rank
    // count); rank 0 measures the rings and writes the file.
    run.comm = MPI_COMM_WORLD;
    CrnResult result = generate_crn(options, model, run);
    std::optional<ElasticConstants> elastic;
    const double elastic_start = MPI_Wtime(), elastic_cpu_start = process_cpu_seconds();
    if (opt->elastic) {
      if (run.progress && is_root())
        run.progress(fmt::format("generate: measuring the elastic constants of the torus (B, mu, c_R) on {} ranks", mpi_size()));
      elastic = measure_elastic(result.torus, model, 1e-4, MPI_COMM_WORLD, is_root() ? run.progress : nullptr, minimiser);
    }
    const double elastic_seconds = MPI_Wtime() - elastic_start, elastic_cpu = process_cpu_seconds() - elastic_cpu_start;
    on_root([&] {
      Parameters params = describe(options, model, opt->deck);
      params.insert(result.figures.begin(), result.figures.end());
      const RingStatistics quality = ring_statistics(result.torus, model);
      add_quality(params, quality);
      if (elastic) {
        const ElasticConstants& c = *elastic;
        params["B"] = c.B;
        params["mu"] = c.mu;
        params["mu_simple"] = c.mu_simple;
        params["C11"] = c.C11;
        params["C22"] = c.C22;
        params["c_l"] = c.c_l;
        params["c_t"] = c.c_t;
        params["c_R"] = c.c_R;
        params["density"] = c.density;  // of the torus: the strip's grip-to-grip area is a little smaller
      }
      Network out = result.torus;
      params["periodic_y"] = std::int64_t{opt->periodic_y};
      if (!opt->periodic_y) params["seam_bonds_cut"] = cut_to_strip(out);
      write_sample(opt->output, out, params);
      std::remove(run.checkpoint.c_str());
      fmt::print(stderr, "wrote {}: {} atoms, {} bonds, box {:.6g} x {:.6g}; P5 {:.3f} P6 {:.3f} P7 {:.3f}, "
                 "rms angle {:.2f} deg\n", opt->output, out.atom_count(), out.bond_count(), out.box.length.x,
                 out.box.length.y, quality.fraction(5), quality.fraction(6), quality.fraction(7),
                 quality.rms_angle_deviation_deg);
      const auto attempts = std::get<std::int64_t>(params["attempts"]);
      fmt::print(stderr, "timing (rank 0 of {}): monte carlo {:.1f} s wall, {:.1f} s cpu ({:.1f} s in tile relaxations), {} attempts, "
                 "{:.0f} attempts/s wall; long-bond pass {:.1f} s wall, {:.1f} s cpu; closing relaxation {:.1f} s wall, {:.1f} s cpu; "
                 "generation {:.1f} s wall, {:.1f} s cpu; elastic constants {:.1f} s wall, {:.1f} s cpu\n",
                 mpi_size(), result.mc_seconds, result.mc_cpu_seconds, result.tile_relax_cpu_seconds, attempts,
                 attempts / std::max(result.mc_seconds, 1e-9), result.pass_seconds - result.mc_seconds,
                 result.pass_cpu_seconds - result.mc_cpu_seconds, result.seconds - result.pass_seconds,
                 result.cpu_seconds - result.pass_cpu_seconds, result.seconds, result.cpu_seconds, elastic_seconds, elastic_cpu);
    });
  });
}

}  // namespace crnfrac::cli
