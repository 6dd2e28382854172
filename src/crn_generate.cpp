// The generation schedule (docs/crn.md, Schedule and Parallel generation): sweeps over the tiling
// (crn_tiling.hpp), each tile with its own random stream seeded by (seed, sweep, tile); ranks own
// the tiles of a colour round-robin and exchange what changed after every colour phase, so each
// rank holds the whole network and the result does not depend on the rank count. Then the
// targeted long-bond pass (tiled the same way), the closing relaxation, and checkpoints at sweep
// boundaries.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "crnfrac/cpu_time.hpp"
#include "crnfrac/crn.hpp"
#include "crnfrac/crn_tiling.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/newton_relax.hpp"
#include "crnfrac/relax.hpp"

namespace crnfrac {

namespace {

struct Stage {
  double kT;
  std::int64_t accept_target;  // stage ends at this many accepted switches (-1: no target)
  std::int64_t attempt_limit;  // ... or at this many attempts
};

std::vector<Stage> stages(const CrnOptions& o, std::size_t n_atoms) {
  const auto per_atom = [&](double x) { return static_cast<std::int64_t>(std::llround(x * static_cast<double>(n_atoms))); };
  const CrnSchedule& s = o.schedule;
  std::vector<Stage> out{{s.kT_randomise, per_atom(s.randomise_switches), per_atom(s.randomise_attempt_limit)}};
  for (int k = 1; k <= s.cooling_stages; ++k)
    out.push_back({s.kT_randomise * std::pow(s.kT_final / s.kT_randomise, static_cast<double>(k) / s.cooling_stages), -1,
                   per_atom(s.stage_attempts)});
  out.push_back({0.0, -1, per_atom(s.quench_attempts)});
  return out;
}

// Counters that tiles add up (in tile order, so every rank gets the same sums).
enum Slot {
  kAttempts, kAccepts, kRelaxed, kGaveUp, kCrossing, kOutside, kRelaxSteps, kTileRelaxations, kTileRelaxSteps,
  kPassTargets, kPassAttempts, kPassAccepted, kPassLengthened, kPassMoreHexagons, kPassMoreCrystallite,
  kVerdicts, kSlots = kVerdicts + 6
};
using Tally = std::array<std::int64_t, kSlots>;

void add(Tally& sum, const Tally& t) {
  for (std::size_t s = 0; s < sum.size(); ++s) sum[s] += t[s];
}

// Everything the trajectory depends on besides the network: restored exactly by a checkpoint.
// The random streams are functions of (seed, sweep, tile), so no generator state is kept.
struct Counters {
  std::int64_t stage = 0, stage_attempts = 0, stage_accepts = 0, sweep = 0;
  Tally total{};
};

// Option values that a resumed run must share with the run that wrote the checkpoint.
std::string fingerprint(const CrnOptions& o, const Model& m) {
  const CrnSchedule& s = o.schedule;
  return fmt::format("{} {} {} {} {} {} {:a} {} {:a} {:a} {} {:a} {:a} {:a} {:a} {:a} {:a} {} {:a} {:a} {:a} {} {:a} {} {} | {:a} {:a} {:a} {:a}",
                     o.width, o.length, o.seed, o.rules.min_ring, o.rules.max_ring, o.local_radius,
                     o.local_fire.force_tolerance, o.local_fire.max_steps, o.local_fire.k_soft, o.sweep_attempts,
                     o.global_fire.max_steps, o.global_fire.force_tolerance, o.final_force_tolerance, s.kT_randomise,
                     s.randomise_switches, s.randomise_attempt_limit, s.kT_final, s.cooling_stages, s.stage_attempts,
                     s.quench_attempts, o.local_fire.dt_max, s.long_bond_rounds, s.long_bond_length, s.long_bond_keep_hexagons,
                     s.long_bond_keep_crystallites, m.a, m.k_r, m.k_theta, m.cos_theta0);
}

constexpr const char* kCheckpointMagic = "crnfrac-www-checkpoint-3";

template <typename T>
void put(std::ostream& out, const T& value) { out.write(reinterpret_cast<const char*>(&value), sizeof(T)); }
template <typename T>
void get(std::istream& in, T& value) { in.read(reinterpret_cast<char*>(&value), sizeof(T)); }

void write_checkpoint(const std::string& path, const std::string& print, const SwitchNetwork& net, const Counters& counters) {
  const std::string tmp = temporary_name(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(fmt::format("{}: cannot write checkpoint", path));
    for (const std::string& text : {std::string(kCheckpointMagic), print}) {
      put(out, static_cast<std::uint64_t>(text.size()));
      out.write(text.data(), static_cast<std::streamsize>(text.size()));
    }
    put(out, counters);
    put(out, net.box());
    put(out, static_cast<std::uint64_t>(net.atom_count()));
    out.write(reinterpret_cast<const char*>(net.positions().data()), static_cast<std::streamsize>(net.atom_count() * sizeof(Vec2)));
    out.write(reinterpret_cast<const char*>(net.all_neighbours().data()),
              static_cast<std::streamsize>(net.atom_count() * sizeof(std::array<std::int32_t, 3>)));
    if (!out.flush()) throw InputError(fmt::format("{}: cannot write checkpoint", path));
  }
  commit_temporary(tmp, path);
}

SwitchNetwork read_checkpoint(const std::string& path, const std::string& print, Counters& counters) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot open checkpoint for --resume", path));
  auto text = [&] {
    std::uint64_t size = 0;
    get(in, size);
    if (!in || size > (1u << 20)) throw InputError(fmt::format("{}: not a crnfrac generate checkpoint", path));
    std::string s(size, '\0');
    in.read(s.data(), static_cast<std::streamsize>(size));
    return s;
  };
  if (text() != kCheckpointMagic) throw InputError(fmt::format("{}: not a crnfrac generate checkpoint (or from an older version)", path));
  if (text() != print) throw InputError(fmt::format("{}: checkpoint was written with different options or seed", path));
  get(in, counters);
  Box box;
  get(in, box);
  std::uint64_t n = 0;
  get(in, n);
  if (!in || n > (1u << 28)) throw InputError(fmt::format("{}: truncated checkpoint", path));
  std::vector<Vec2> positions(n);
  std::vector<std::array<std::int32_t, 3>> neighbours(n);
  in.read(reinterpret_cast<char*>(positions.data()), static_cast<std::streamsize>(n * sizeof(Vec2)));
  in.read(reinterpret_cast<char*>(neighbours.data()), static_cast<std::streamsize>(n * sizeof(neighbours[0])));
  if (!in) throw InputError(fmt::format("{}: truncated checkpoint", path));
  return SwitchNetwork(box, std::move(positions), std::move(neighbours));
}

// Wall and CPU time since the start of this session (CPU too: the machine may be shared).
struct Clocks {
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  double cpu_start = process_cpu_seconds();
  double seconds() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); }
  double cpu_seconds() const { return process_cpu_seconds() - cpu_start; }
};

// Bonds i < j with atom i in `atoms`, longer than `length`, longest first (ties by atom ids).
std::vector<std::pair<double, std::array<std::int32_t, 2>>> long_bonds(const SwitchNetwork& net, std::span<const std::int32_t> atoms,
                                                                       double length) {
  std::vector<std::pair<double, std::array<std::int32_t, 2>>> out;
  for (std::int32_t i : atoms)
    for (std::int32_t j : net.neighbours(i))
      if (i < j)
        if (const double r = norm(net.box().minimum_image(net.positions()[j] - net.positions()[i])); r > length)
          out.push_back({r, {i, j}});
  std::sort(out.begin(), out.end(), [](const auto& p, const auto& q) { return p.first != q.first ? p.first > q.first : p.second < q.second; });
  return out;
}

// Bond i-j first, then the 4 bonds that share an atom with it, then the 8 bonds one further
// out: each once, as (atom, neighbour), in a fixed order.
std::vector<std::pair<std::int32_t, std::int32_t>> nearby_bonds(const SwitchNetwork& net, std::int32_t i, std::int32_t j) {
  std::vector<std::pair<std::int32_t, std::int32_t>> bonds{{i, j}};
  auto known = [&](std::int32_t u, std::int32_t v) {
    return std::any_of(bonds.begin(), bonds.end(), [&](const auto& b) { return (b.first == u && b.second == v) || (b.first == v && b.second == u); });
  };
  for (std::size_t shell = 0, begin = 0; shell < 2; ++shell) {
    const std::size_t end = bonds.size();
    for (std::size_t k = begin; k < end; ++k)
      for (std::int32_t atom : {bonds[k].first, bonds[k].second})
        for (std::int32_t other : net.neighbours(atom))
          if (!known(atom, other)) bonds.push_back({atom, other});
    begin = end;
  }
  return bonds;
}

double longest_bond_over_a(const SwitchNetwork& net, double a) {
  double longest = 0.0;
  for (std::int32_t i = 0; i < static_cast<std::int32_t>(net.atom_count()); ++i)
    for (std::int32_t j : net.neighbours(i)) longest = std::max(longest, norm(net.box().minimum_image(net.positions()[j] - net.positions()[i])));
  return longest / a;
}

// The Monte Carlo part of one generation: the network (whole on every rank), its mover, the
// plan and the counters.
struct Generation {
  Clocks clocks;
  const CrnOptions& options;
  const CrnRun& run;
  const std::string print;
  Counters k;
  SwitchNetwork net;
  std::vector<Stage> plan;
  SwitchMonteCarlo mc;
  int rank = 0, ranks = 1;
  double margin, guard;     // of the tiling: how far a tile's work reaches beyond it; gap between zones
  double tile_cpu = 0.0;    // CPU time of the tile relaxations (this session, this rank)
  Tally window{};           // since the last progress line
  double next_progress = 0.0, next_checkpoint = 0.0;
  int rounds = 0;           // of the long-bond pass
  double longest_before_pass = 0.0;

  Generation(const CrnOptions& o, const Model& model, const CrnRun& r)
      : options(o), run(r), print(fingerprint(o, model)),
        net(r.resume ? read_checkpoint(r.checkpoint, print, k)
                     : SwitchNetwork(make_honeycomb({.width = o.width, .length = o.length, .periodic_y = true, .a = model.a}))),
        plan(stages(o, net.atom_count())), mc(net, model, o),
        // A switch region reaches local_radius + 2 bonds beyond b or c, i.e. <= local_radius + 3 from b.
        margin((o.local_radius + 3) * model.a), guard(model.a),
        next_progress(r.progress_seconds), next_checkpoint(r.checkpoint_seconds) {
    MPI_Comm_rank(r.comm, &rank);
    MPI_Comm_size(r.comm, &ranks);
  }

  std::int64_t atoms() const { return static_cast<std::int64_t>(net.atom_count()); }
  TileGrid grid() const { return {net.box(), margin, guard, options.seed, k.sweep}; }
  void progress(const std::string& line) const {
    if (rank == 0 && run.progress) run.progress(line);
  }
  Tally colour_phase(const TileGrid& grid, int colour, const std::function<Tally(int tile)>& work);
  Tally sweep(const std::function<Tally(std::span<const std::int32_t> members, int tile)>& work);
  Tally switch_tile(std::span<const std::int32_t> members, int tile, double kT, double per_atom);
  Tally shorten_in_tile(std::span<const std::int32_t> members, double length);
  void relax_tile(std::span<const std::int32_t> members, Tally& t);
  void between_sweeps();
  void report();
  void anneal();
  void shorten_long_bonds(double a);
};

// The tiles of one colour, dealt round-robin to the ranks; each rank does its own and applies
// the others' changes. Returns the summed counters.
Tally Generation::colour_phase(const TileGrid& grid, int colour, const std::function<Tally(int tile)>& work) {
  std::vector<int> owner(grid.count(), -1);
  int tiles = 0;
  for (int t = 0; t < grid.count(); ++t)
    if (grid.colour(t) == colour) owner[t] = tiles++ % ranks;
  if (tiles == 0) return {};
  std::vector<TileChanges> mine;
  for (int t = 0; t < grid.count(); ++t) {
    if (owner[t] != rank) continue;
    mc.restrict_to([&grid, t](Vec2 p) { return grid.in_zone(t, p); });
    TileChanges& c = mine.emplace_back();
    c.tile = t;
    const Tally tally = work(t);
    c.tally.assign(tally.begin(), tally.end());
    c.switches = mc.take_switches();
    std::vector<std::int32_t> moved = mc.take_moved();
    std::sort(moved.begin(), moved.end());
    moved.erase(std::unique(moved.begin(), moved.end()), moved.end());
    for (std::int32_t atom : moved) c.moved.emplace_back(atom, net.positions()[atom]);
  }
  mc.restrict_to({});
  const std::vector<TileChanges> all = ranks > 1 ? share_tile_changes(run.comm, mine) : mine;
  Tally sum{};
  for (const TileChanges& c : all) {
    if (owner[c.tile] != rank) {
      for (const Switch& s : c.switches) net.apply(s);
      for (const auto& [atom, p] : c.moved) net.positions()[atom] = p;
    }
    for (std::size_t s = 0; s < sum.size(); ++s) sum[s] += c.tally[s];
  }
  return sum;
}

// One sweep: a new tile grid (its origin moves every sweep), the atoms of each tile by position
// at the start, and the four colour phases.
Tally Generation::sweep(const std::function<Tally(std::span<const std::int32_t> members, int tile)>& work) {
  const TileGrid g = grid();
  const auto members = g.members(net.positions());
  Tally sum{};
  for (int colour = 0; colour < 4; ++colour)
    add(sum, colour_phase(g, colour, [&](int tile) { return work(members[tile], tile); }));
  ++k.sweep;
  return sum;
}

void Generation::relax_tile(std::span<const std::int32_t> members, Tally& t) {
  const double before = process_cpu_seconds();
  const int steps = mc.relax_region(members);
  tile_cpu += process_cpu_seconds() - before;
  if (steps < 0) return;
  ++t[kTileRelaxations];
  t[kTileRelaxSteps] += steps;
}

// per_atom x (atoms of the tile) Metropolis attempts on bonds from the tile's atoms, drawn from
// the tile's stream, then a relaxation of the tile with its surroundings fixed.
Tally Generation::switch_tile(std::span<const std::int32_t> members, int tile, double kT, double per_atom) {
  Tally t{};
  if (members.empty()) return t;
  std::mt19937_64 rng(tile_stream_seed(options.seed, k.sweep, tile));
  const auto n = static_cast<std::uint64_t>(members.size());
  const auto attempts = std::max<std::int64_t>(1, std::llround(per_atom * static_cast<double>(n)));
  for (std::int64_t i = 0; i < attempts; ++i) {
    const std::uint64_t pick = rng(), draw = rng();
    const std::int32_t atom = members[((pick >> 32) * n) >> 32];
    const int slot = static_cast<int>((pick & 0xffff) % 3);
    const bool left = ((pick >> 16) & 1) != 0;
    const double u = static_cast<double>((draw >> 11) + 1) * 0x1.0p-53;
    const SwitchAttempt a = mc.attempt(atom, slot, left, kT, u);
    ++t[kAttempts];
    t[kAccepts] += a.accepted;
    ++t[kVerdicts + static_cast<std::size_t>(a.verdict)];
    t[kRelaxed] += a.relaxed;
    t[kGaveUp] += a.gave_up;
    t[kCrossing] += a.crossing;
    t[kOutside] += a.outside;
    t[kRelaxSteps] += a.steps;
  }
  relax_tile(members, t);
  return t;
}

// One progress line: stage, acceptance, energy, ring fractions, time and an ETA from the plan.
void Generation::report() {
  if (rank != 0 || !run.progress) return;
  const auto& h = net.histogram();
  auto p = [&](std::size_t size) { return size < h.size() ? static_cast<double>(h[size]) / net.ring_count() : 0.0; };
  const std::int64_t attempts = k.total[kAttempts], accepts = k.total[kAccepts];
  // Planned attempts: the randomisation estimated from its acceptance so far.
  double planned = 0.0, done = 0.0;
  for (std::size_t s = 0; s < plan.size(); ++s) {
    double len = static_cast<double>(plan[s].attempt_limit);
    if (plan[s].accept_target >= 0 && accepts > 0 && s == 0)
      len = std::min(len, plan[s].accept_target * static_cast<double>(std::max<std::int64_t>(attempts, 1)) /
                              static_cast<double>(std::max<std::int64_t>(k.stage == 0 ? k.stage_accepts : accepts, 1)));
    planned += len;
    if (static_cast<std::int64_t>(s) < k.stage) done += len;
  }
  done += static_cast<double>(k.stage_attempts);
  const double t = clocks.seconds(), eta = done > 0.0 ? t * (planned - done) / done : 0.0;
  run.progress(fmt::format("generate: stage {}/{} kT {:.4f} | sweep {} attempts {} accepted {} ({:.1f}% now) | E/atom {:.5f} | "
                           "P4 {:.3f} P5 {:.3f} P6 {:.3f} P7 {:.3f} P8 {:.3f} | {:.0f} s, ETA {:.0f} s",
                           std::min<std::size_t>(k.stage + 1, plan.size()), plan.size(),
                           plan[std::min<std::size_t>(k.stage, plan.size() - 1)].kT, k.sweep, attempts, accepts,
                           window[kAttempts] ? 100.0 * window[kAccepts] / window[kAttempts] : 0.0, mc.energy() / atoms(),
                           p(4), p(5), p(6), p(7), p(8), t, std::max(eta, 0.0)));
  window = {};
}

// Progress lines and checkpoints on wall-time intervals (rank 0; they do not touch the state).
void Generation::between_sweeps() {
  if (rank != 0) return;
  const double t = clocks.seconds();
  if (t >= next_progress) {
    report();
    next_progress = t + run.progress_seconds;
  }
  if (!run.checkpoint.empty() && t >= next_checkpoint) {
    write_checkpoint(run.checkpoint, print, net, k);
    next_checkpoint = t + run.checkpoint_seconds;
  }
}

// Randomisation, cooling and T = 0 quench: the Metropolis stages of the plan, in sweeps of at
// most sweep_attempts per atom (a stage ends after the sweep that reaches its target or limit).
void Generation::anneal() {
  for (; k.stage < static_cast<std::int64_t>(plan.size()); ++k.stage, k.stage_attempts = k.stage_accepts = 0) {
    const Stage& st = plan[k.stage];
    while (k.stage_attempts < st.attempt_limit && (st.accept_target < 0 || k.stage_accepts < st.accept_target)) {
      const double per_atom =
          std::min(options.sweep_attempts, static_cast<double>(st.attempt_limit - k.stage_attempts) / static_cast<double>(atoms()));
      const Tally t = sweep([&](std::span<const std::int32_t> members, int tile) { return switch_tile(members, tile, st.kT, per_atom); });
      add(k.total, t);
      add(window, t);
      k.stage_attempts += t[kAttempts];
      k.stage_accepts += t[kAccepts];
      between_sweeps();
    }
  }
  report();
}

// The targeted pass in one tile: for each long bond of the tile, longest first, the switches of
// the bond and of the 12 bonds within two bonds of it (both trans pairs) in a fixed order until
// one lowers the energy and shortens the longest bond of its region; then the tile relaxes if
// anything changed. No random numbers.
Tally Generation::shorten_in_tile(std::span<const std::int32_t> members, double length) {
  // keep_hexagons 1: only switches that add no 6-ring; 2: those first, then any.
  const int keep = options.schedule.long_bond_keep_hexagons;
  std::vector<Acceptance> rules{keep == 0 ? Acceptance::shortening : Acceptance::shortening_keeping_hexagons};
  if (keep == 2) rules.push_back(Acceptance::shortening);
  Tally t{};
  for (const auto& [r0, bond] : long_bonds(net, members, length)) {
    const auto [i, j] = bond;
    if (net.slot_of(i, j) < 0 || norm(net.box().minimum_image(net.positions()[j] - net.positions()[i])) <= length) continue;
    ++t[kPassTargets];
    bool done = false;
    const auto candidates = nearby_bonds(net, i, j);
    for (std::size_t rule = 0; rule < rules.size() && !done; ++rule)
      for (const auto& [u, v] : candidates) {
        for (bool left : {true, false}) {
          const SwitchAttempt a = mc.attempt(u, net.slot_of(u, v), left, 0.0, 1.0, rules[rule]);
          t[kPassAttempts] += a.relaxed;
          t[kPassMoreHexagons] += a.more_hexagons;
          t[kPassMoreCrystallite] += a.more_crystallite;
          t[kPassLengthened] += a.lengthened;
          t[kOutside] += a.outside;
          if ((done = a.accepted)) break;
        }
        if (done) break;
      }
    t[kPassAccepted] += done;
  }
  if (t[kPassAccepted] > 0) relax_tile(members, t);
  return t;
}

// The targeted T = 0 pass (CrnSchedule::long_bond_rounds): rounds of tiled sweeps until a round
// keeps no switch.
void Generation::shorten_long_bonds(double a) {
  const double length = options.schedule.long_bond_length * a;
  longest_before_pass = longest_bond_over_a(net, a);
  for (rounds = 0; rounds < options.schedule.long_bond_rounds;) {
    const Tally t = sweep([&](std::span<const std::int32_t> members, int) { return shorten_in_tile(members, length); });
    add(k.total, t);
    ++rounds;
    if (t[kPassAccepted] == 0) break;
  }
}

Parameters figures(const Generation& g, const RelaxResult& final_relax, const NewtonReport& newton, const Network& torus, double a) {
  const char* verdict_names[6] = {"ok", "small_ring", "large_ring", "duplicate_bond", "adjacent_far_rings", "degenerate"};
  const Tally& k = g.k.total;
  const TileGrid grid = g.grid();
  Parameters f;
  f["attempts"] = k[kAttempts];
  f["accepted"] = k[kAccepts];
  for (std::size_t v = 1; v < 6; ++v) f[fmt::format("rejected_{}", verdict_names[v])] = k[kVerdicts + v];
  f["relaxed_attempts"] = k[kRelaxed];
  f["rejected_early"] = k[kGaveUp];
  f["rejected_crossing"] = k[kCrossing];
  f["rejected_outside_tile"] = k[kOutside];
  f["mean_local_relax_steps"] = k[kRelaxed] ? static_cast<double>(k[kRelaxSteps]) / k[kRelaxed] : 0.0;
  f["sweeps"] = g.k.sweep;
  f["tiles_x"] = std::int64_t{grid.nx()};
  f["tiles_y"] = std::int64_t{grid.ny()};
  f["tile_relaxations"] = k[kTileRelaxations];
  f["mean_tile_relax_steps"] = k[kTileRelaxations] ? static_cast<double>(k[kTileRelaxSteps]) / k[kTileRelaxations] : 0.0;
  f["long_bond_pass_rounds"] = std::int64_t{g.rounds};
  f["long_bond_pass_targets"] = k[kPassTargets];
  f["long_bond_pass_attempts"] = k[kPassAttempts];
  f["long_bond_pass_accepted"] = k[kPassAccepted];
  f["long_bond_pass_rejected_lengthened"] = k[kPassLengthened];
  f["long_bond_pass_rejected_more_hexagons"] = k[kPassMoreHexagons];
  f["long_bond_pass_rejected_crystallite"] = k[kPassMoreCrystallite];
  f["longest_bond_before_pass"] = g.longest_before_pass;
  double longest = 0.0;
  for (const Bond& b : torus.bonds) longest = std::max(longest, norm(torus.box.minimum_image(torus.position[b[1]] - torus.position[b[0]])));
  f["longest_bond"] = longest / a;
  f["final_relax_steps"] = std::int64_t{final_relax.steps};
  f["final_relax_converged"] = std::int64_t{final_relax.converged};
  f["final_max_force"] = final_relax.max_force;
  if (newton.newton_steps > 0 || newton.box_steps > 0) {  // absent for FIRE: its samples keep their files
    f["final_relax_newton_steps"] = std::int64_t{newton.newton_steps};
    f["final_relax_cg_iterations"] = std::int64_t{newton.linear_iterations};
    f["final_relax_box_steps"] = std::int64_t{newton.box_steps};
  }
  return f;
}

// Closing relaxation (every rank, the same arithmetic) to final_force_tolerance with the box at
// zero normal stress: FIRE at fixed box (global_fire) and then with the box, or Newton with
// the box from the Monte Carlo state followed by FIRE from where it stopped (normally no step).
NewtonReport close(Generation& g, CrnResult& result, const Model& model) {
  const CrnOptions& o = g.options;
  const bool newton = uses_newton(o.closing_minimiser, g.net.atom_count());
  g.progress(fmt::format("generate: Monte Carlo done; relaxing the network and its box to zero stress ({})",
                         newton ? "Newton-Krylov" : "FIRE"));
  if (!newton) g.mc.relax_globally();
  result.torus = g.net.network();
  NewtonReport report;
  result.final_relax = minimise(result.torus, derive_angles(result.torus), model,
                                {.force_tolerance = o.final_force_tolerance, .relax_box = true},
                                newton ? Minimiser::newton : Minimiser::fire, &report);
  g.progress(fmt::format("generate: relaxed: {} Newton steps ({} CG solves, {} iterations), {} box steps, {} FIRE steps; "
                         "max force {:.3g}; {:.0f} s",
                         report.newton_steps, report.linear_solves, report.linear_iterations, report.box_steps, result.final_relax.steps,
                         result.final_relax.max_force, g.clocks.seconds()));
  return report;
}

}  // namespace

CrnResult generate_crn(const CrnOptions& options, const Model& model, const CrnRun& run) {
  validate(options, model);
  Generation g(options, model, run);
  g.anneal();
  const double mc_seconds = g.clocks.seconds(), mc_cpu_seconds = g.clocks.cpu_seconds();
  if (options.schedule.long_bond_rounds > 0) {
    g.shorten_long_bonds(model.a);
    g.progress(fmt::format("generate: long-bond pass: {} rounds, {} targets, {} of {} switches kept (longest bond {:.4f} a before)",
                           g.rounds, g.k.total[kPassTargets], g.k.total[kPassAccepted], g.k.total[kPassAttempts],
                           g.longest_before_pass));
  }
  CrnResult result;
  result.pass_seconds = g.clocks.seconds();
  result.pass_cpu_seconds = g.clocks.cpu_seconds();
  const NewtonReport newton = close(g, result, model);
  for (Vec2& x : result.torus.position)
    x = {wrap(x.x, result.torus.box.length.x), wrap(x.y, result.torus.box.length.y)};
  result.figures = figures(g, result.final_relax, newton, result.torus, model.a);
  result.mc_seconds = mc_seconds;
  result.mc_cpu_seconds = mc_cpu_seconds;
  result.tile_relax_cpu_seconds = g.tile_cpu;
  result.seconds = g.clocks.seconds();
  result.cpu_seconds = g.clocks.cpu_seconds();
  return result;
}

}  // namespace crnfrac
