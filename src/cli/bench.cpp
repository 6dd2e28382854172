// crnfrac bench: the fracture engine's MD loop (breaking and Kelvin viscosity on) on a honeycomb
// strip or a sample file, timed without setup; prints atom-steps/s in total and per rank. With
// --strip R/P, the force kernel alone on one strip's layout against the whole network's.
#include <algorithm>
#include <cmath>
#include <ctime>
#include <memory>
#include <span>
#include <vector>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/balance.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/cpu_time.hpp"
#include "crnfrac/halo.hpp"
#include "crnfrac/integrator.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/sample_io.hpp"
#include "crnfrac/strip.hpp"

namespace crnfrac::cli {
namespace {

// One strip's force kernel with the state it evaluates (the kernel refers to its domain, which
// therefore stays in place).
struct KernelTiming {
  std::unique_ptr<LocalDomain> domain;
  AtomState state;
  std::unique_ptr<BondKernel> kernel;
  std::vector<double> fx, fy;
  double best = INFINITY;  // seconds per owned atom per evaluation, fastest round
};

KernelTiming kernel_of_strip(const Network& net, const std::vector<Angle>& angles, const StripPartition& partition,
                             int strip, const KernelParams& params, std::span<const std::uint8_t> broken) {
  KernelTiming t;
  t.domain = std::make_unique<LocalDomain>(build_strip_domain(net, angles, partition, strip));
  t.state = local_state(net, *t.domain);
  t.kernel = std::make_unique<BondKernel>(net, angles, *t.domain, params, broken);
  t.fx.resize(t.domain->owned);
  t.fy.resize(t.domain->owned);
  return t;
}

// --strip R/P: the force kernel alone on this core, on strip R of a P-strip partition (its ghosts
// held still: no communication) and on the whole network, in alternating rounds so that a drift
// in the machine's speed hits both alike. Their cost ratio per owned atom is what the strip's
// memory layout (shorter lattice levels, edge atoms, ghosts) adds to a P-rank run.
void strip_kernel_bench(const Network& net, const std::vector<Angle>& angles, const KernelParams& params,
                        std::span<const std::uint8_t> broken, int strip, int parts, std::int64_t evaluations, bool json) {
  if (mpi_size() != 1) throw InputError("bench --strip times one core: run it without mpirun (or with -n 1)");
  if (parts < 1 || strip < 0 || strip >= parts)
    throw InputError(fmt::format("bench --strip {}/{}: the strip must be R/P with 0 <= R < P", strip, parts));
  KernelTiming whole = kernel_of_strip(net, angles, partition_strips(net, 1, MPI_COMM_WORLD), 0, params, broken);
  KernelTiming part = kernel_of_strip(net, angles, partition_strips(net, parts, MPI_COMM_WORLD), strip, params, broken);
  constexpr int kRounds = 20;
  const std::int64_t per_round = std::max<std::int64_t>(1, evaluations / kRounds);
  for (int round = 0; round < kRounds; ++round)
    for (KernelTiming* t : {&whole, &part}) {
      const double t0 = MPI_Wtime();
      for (std::int64_t e = 0; e < per_round; ++e) t->kernel->compute(t->state, t->fx, t->fy);
      t->best = std::min(t->best, (MPI_Wtime() - t0) / static_cast<double>(per_round * t->domain->owned));
    }
  const double ratio = part.best / whole.best;
  if (json) {
    print_json({{"atoms", net.atom_count()}, {"strip", strip}, {"strips", parts}, {"strip_owned", part.domain->owned},
                {"strip_ghosts", part.domain->ghosts()}, {"evaluations", per_round * kRounds},
                {"whole_ns_per_atom", 1e9 * whole.best}, {"strip_ns_per_atom", 1e9 * part.best},
                {"strip_over_whole", ratio}, {"whole_gathered_share", whole.kernel->gathered_share()},
                {"strip_gathered_share", part.kernel->gathered_share()}, {"kernel", layout_name(params.layout)}});
    return;
  }
  say("bench --strip {}/{}: the force kernel alone on one core, ghosts held still; fastest of {} alternating rounds of {} evaluations\n",
      strip, parts, kRounds, per_round);
  say("  whole network: {} atoms, {:.3f} ns per atom per evaluation; {:.1f}% of the bond slots gathered\n",
      net.atom_count(), 1e9 * whole.best, 100 * whole.kernel->gathered_share());
  say("  strip {}: {} owned atoms and {} ghosts, {:.3f} ns per owned atom ({:.3f}x the whole network's); {:.1f}% gathered\n",
      strip, part.domain->owned, part.domain->ghosts(), 1e9 * part.best, ratio, 100 * part.kernel->gathered_share());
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
    std::vector<int> strip;  // R, P
    std::string kernel = layout_name(KernelLayout::per_atom);
    bool json = false;
  };
  auto opt = std::make_shared<Options>();
  opt->dynamics.kernel.eta = 1.5;
  opt->dynamics.dt = 0.02;
  cmd->add_option("--width", opt->spec.width, "honeycomb atom levels across y")->capture_default_str()->check(positive);
  cmd->add_option("--length", opt->spec.length, "honeycomb atoms per level along x")->capture_default_str()->check(positive);
  cmd->add_option("--sample", opt->sample, "benchmark this strip sample instead (H5MD)")->check(CLI::ExistingFile);
  add_model_options(cmd, opt->model);
  cmd->add_option("--eta", opt->dynamics.kernel.eta, "Kelvin viscosity eta")->capture_default_str()->check(non_negative);
  cmd->add_option("--dt", opt->dynamics.dt, "time step")->capture_default_str()->check(positive);
  cmd->add_option("--strain", opt->strain, "affine grip strain Delta/W (a seed crack of length W is cut)")->capture_default_str()->check(non_negative);
  cmd->add_option("--steps", opt->steps, "time steps")->capture_default_str()->check(positive);
  cmd->add_option("--balance-every", opt->balance.every, "steps between load-balance checks (0: never)")
      ->capture_default_str()->check(non_negative);
  cmd->add_option("--strip", opt->strip,
                  "R/P: time the force kernel alone on one core, on strip R of P and on the whole network (ghosts held "
                  "still, --steps evaluations each)")
      ->delimiter('/')
      ->expected(2);
  cmd->add_option("--kernel", opt->kernel,
                  "force kernel layout: per-atom (each bond evaluated at both ends) or bond-once (docs/performance.md)")
      ->capture_default_str()
      ->check(CLI::IsMember({layout_name(KernelLayout::per_atom), layout_name(KernelLayout::bond_once)}));
  cmd->add_flag("--json", opt->json, "print a JSON record");
  cmd->callback([opt] {
    validate(opt->model);
    Network net = opt->sample.empty() ? make_honeycomb(opt->spec) : read_sample(opt->sample).network;
    const auto [bottom, top] = grip_levels(net, opt->sample.empty() ? "honeycomb" : opt->sample);
    apply_affine_strain(net, opt->strain * (top - bottom));
    const auto seed = seed_crack(net, top - bottom);
    DynamicsParams p = opt->dynamics;
    p.kernel.model = opt->model;
    p.kernel.layout = opt->kernel == layout_name(KernelLayout::bond_once) ? KernelLayout::bond_once : KernelLayout::per_atom;
    const std::string& kernel = opt->kernel;
    const auto angles = derive_angles(net);
    if (!opt->strip.empty()) {
      strip_kernel_bench(net, angles, p.kernel, seed, opt->strip[0], opt->strip[1], opt->steps, opt->json);
      return;
    }
    const auto grips = grip_mask(net);
    const auto partition = partition_strips(net, mpi_size(), MPI_COMM_WORLD);
    auto dyn = std::make_unique<Dynamics>(net, angles, partition, p, grips, std::span<const Vec2>{}, seed, MPI_COMM_WORLD);
    StripBalancer balancer(net, angles, grips, partition, opt->balance, MPI_COMM_WORLD);
    for (int s = 0; s < 20; ++s) dyn->step();  // warm up caches and the network
    const double force0 = dyn->force_seconds(), halo0 = dyn->halo_seconds();
    MPI_Barrier(MPI_COMM_WORLD);
    const double t0 = MPI_Wtime(), cpu0 = process_cpu_seconds();
    for (std::int64_t s = 0; s < opt->steps; ++s) {
      dyn->step();
      balancer.after_step(dyn);
    }
    const double cpu = process_cpu_seconds() - cpu0;  // this rank's CPU time: on a shared machine, wall time is not ours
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
                  {"strip_atoms_max", strip_max}, {"kernel", kernel}, {"machine", machine_record()}});
    } else {
      say("bench: {} atoms, {} bonds, {} ranks, {} steps of dt {} (eta {}, breaking on), {} kernel\n", net.atom_count(),
          net.bond_count(), ranks, opt->steps, p.dt, p.kernel.eta, kernel);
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
