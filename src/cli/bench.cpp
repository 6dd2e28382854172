// crnfrac bench: the fracture engine's MD loop (breaking and Kelvin viscosity on) on a honeycomb
// strip or a sample file, timed without setup; prints atom-steps/s in total and per rank.
#include <algorithm>
#include <ctime>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/balance.hpp"
#include "crnfrac/integrator.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {
namespace {

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace

void add_bench(CLI::App& app) {
  auto* cmd = app.add_subcommand("bench", "time the fracture MD loop (atom-steps/s) on a honeycomb strip or a sample");
  struct Options {
    HoneycombSpec spec{162, 272};
    std::string sample;
    Model model;
    DynamicsParams dynamics;
    double strain = 0.1;
    std::int64_t steps = 2000;
    BalanceOptions balance{1000};
    bool json = false;
  };
  auto opt = std::make_shared<Options>();
  opt->dynamics.kernel.eta = 1.5;
  opt->dynamics.dt = 0.02;
  cmd->add_option("--width", opt->spec.width, "honeycomb atom levels across y")->capture_default_str();
  cmd->add_option("--length", opt->spec.length, "honeycomb atoms per level along x")->capture_default_str();
  cmd->add_option("--sample", opt->sample, "benchmark this strip sample instead (H5MD)")->check(CLI::ExistingFile);
  add_model_options(cmd, opt->model);
  cmd->add_option("--eta", opt->dynamics.kernel.eta, "Kelvin viscosity eta")->capture_default_str();
  cmd->add_option("--dt", opt->dynamics.dt, "time step")->capture_default_str();
  cmd->add_option("--strain", opt->strain, "affine grip strain Delta/W (a seed crack of length W is cut)")->capture_default_str();
  cmd->add_option("--steps", opt->steps, "time steps")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--balance-every", opt->balance.every, "steps between load-balance checks (0: never)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_flag("--json", opt->json, "print a JSON record");
  cmd->callback([opt] {
    validate(opt->model);
    Network net = opt->sample.empty() ? make_honeycomb(opt->spec) : read_sample(opt->sample).network;
    const auto [bottom, top] = grip_levels(net, opt->sample.empty() ? "honeycomb" : opt->sample);
    apply_affine_strain(net, opt->strain * (top - bottom));
    const auto seed = seed_crack(net, top - bottom);
    DynamicsParams p = opt->dynamics;
    p.kernel.model = opt->model;
    const auto angles = derive_angles(net);
    const auto grips = grip_mask(net);
    const auto partition = partition_strips(net, mpi_size(), MPI_COMM_WORLD);
    auto dyn = std::make_unique<Dynamics>(net, angles, partition, p, grips, std::span<const Vec2>{}, seed, MPI_COMM_WORLD);
    StripBalancer balancer(net, angles, grips, partition, opt->balance, MPI_COMM_WORLD);
    for (int s = 0; s < 20; ++s) dyn->step();  // warm up caches and the network
    const double force0 = dyn->force_seconds(), halo0 = dyn->halo_seconds();
    MPI_Barrier(MPI_COMM_WORLD);
    const double t0 = MPI_Wtime(), cpu0 = cpu_seconds();
    for (std::int64_t s = 0; s < opt->steps; ++s) {
      dyn->step();
      balancer.after_step(dyn);
    }
    const double cpu = cpu_seconds() - cpu0;  // this rank's CPU time: on a shared machine, wall time is not ours
    MPI_Barrier(MPI_COMM_WORLD);
    const double seconds = MPI_Wtime() - t0;
    double cpu_max = 0.0;
    MPI_Allreduce(&cpu, &cpu_max, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    const double cpu_rate = static_cast<double>(net.atom_count()) * opt->steps / cpu_max;  // per rank-CPU-second
    const Observables o = dyn->observe();
    const int ranks = mpi_size();
    const double rate = static_cast<double>(net.atom_count()) * opt->steps / seconds;
    double mem = static_cast<double>(dyn->memory_bytes()), mem_total = 0.0;
    MPI_Allreduce(&mem, &mem_total, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    const double force = dyn->force_seconds() - force0, halo = dyn->halo_seconds() - halo0;
    // Halo time is mostly waiting for the slowest neighbour: the spread of the force time shows why.
    double force_min = 0.0, force_max = 0.0, halo_max = 0.0;
    MPI_Allreduce(&force, &force_min, 1, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
    MPI_Allreduce(&force, &force_max, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    MPI_Allreduce(&halo, &halo_max, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    std::int64_t ghosts = dyn->domain().ghosts(), ghost_min = 0, ghost_max = 0;
    MPI_Allreduce(&ghosts, &ghost_min, 1, MPI_INT64_T, MPI_MIN, MPI_COMM_WORLD);
    MPI_Allreduce(&ghosts, &ghost_max, 1, MPI_INT64_T, MPI_MAX, MPI_COMM_WORLD);
    const auto& strips = balancer.partition().atoms;
    const std::int64_t strip_min = *std::min_element(strips.begin(), strips.end()),
                       strip_max = *std::max_element(strips.begin(), strips.end());
    if (opt->json) {
      print_json({{"atoms", net.atom_count()}, {"ranks", ranks}, {"steps", opt->steps}, {"seconds", seconds},
                  {"atom_steps_per_s", rate}, {"atom_steps_per_s_per_rank", rate / ranks},
                  {"cpu_seconds_max", cpu_max}, {"atom_steps_per_cpu_s", cpu_rate},
                  {"force_seconds_min", force_min}, {"force_seconds_max", force_max}, {"halo_seconds_max", halo_max},
                  {"engine_bytes_per_atom", mem_total / net.atom_count()}, {"broken_bonds", o.broken_bonds},
                  {"edge_cut", partition.edge_cut}, {"imbalance", partition.imbalance},
                  {"ghosts_min", ghost_min}, {"ghosts_max", ghost_max}, {"balance_moves", balancer.moves()},
                  {"balance_seconds", balancer.move_seconds()}, {"strip_atoms_min", strip_min},
                  {"strip_atoms_max", strip_max}});
    } else {
      say("bench: {} atoms, {} bonds, {} ranks, {} steps of dt {} (eta {}, breaking on)\n", net.atom_count(),
          net.bond_count(), ranks, opt->steps, p.dt, p.kernel.eta);
      say("  loop {:.3f} s: {:.4g} atom-steps/s ({:.4g} per rank); forces {:.3f}..{:.3f} s over ranks, halo up to {:.3f} s\n",
          seconds, rate, rate / ranks, force_min, force_max, halo_max);
      say("  loop CPU time {:.3f} s (slowest rank): {:.4g} atom-steps per CPU second of the slowest rank\n", cpu_max,
          cpu_rate);
      say("  engine memory {:.0f} bytes/atom; {} bonds broken; edge cut {}, imbalance {:.2f}%, ghost atoms per rank {}..{}\n",
          mem_total / net.atom_count(), o.broken_bonds, partition.edge_cut, 100 * partition.imbalance, ghost_min, ghost_max);
      if (balancer.moves() > 0)
        say("  load balance: {} moves of the cuts in {:.3f} s (in the loop time); atoms per strip now {}..{}\n",
            balancer.moves(), balancer.move_seconds(), strip_min, strip_max);
    }
  });
}

}  // namespace crnfrac::cli
