#include "crnfrac/crn.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

#include "crnfrac/cpu_time.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/relax.hpp"
#include "crnfrac/rings.hpp"

namespace crnfrac {

namespace {

// Sum of the counter-clockwise turns v0 -> v1 -> v2 -> v0 is 2 pi iff the three bonds around
// an atom are still in counter-clockwise order (4 pi if the atom has flipped).
bool counter_clockwise(Vec2 v0, Vec2 v1, Vec2 v2) {
  auto turn = [](Vec2 u, Vec2 w) {
    const double t = std::atan2(cross(u, w), dot(u, w));
    return t < 0.0 ? t + 2.0 * std::numbers::pi : t;
  };
  return turn(v0, v1) + turn(v1, v2) + turn(v2, v0) < 3.0 * std::numbers::pi;
}

}  // namespace

void validate(const CrnOptions& o, const Model& model) {
  validate(model);
  // The network is made on a torus (and a strip cut from it), whatever the output.
  if (o.width < 8 || o.width % 4 != 0)
    throw InputError(fmt::format("width = {}: must be a multiple of 4, >= 8 (the zigzag honeycomb torus the network is "
                                 "made on closes up only then)", o.width));
  validate(HoneycombSpec{.width = o.width, .length = o.length, .periodic_y = true, .a = model.a});
  if (o.rules.min_ring < 4) throw InputError(fmt::format("min_ring = {}: must be >= 4 (3-rings are never allowed)", o.rules.min_ring));
  if (o.rules.min_ring > 5)
    throw InputError(fmt::format("min_ring = {}: must be <= 5 (a switch turns four 6-rings into two 5- and two 7-rings)",
                                 o.rules.min_ring));
  if (o.rules.max_ring < 7) throw InputError(fmt::format("max_ring = {}: must be >= 7 (a switch makes 7-rings)", o.rules.max_ring));
  if (o.local_radius < 2 || o.local_radius > 20)
    throw InputError(fmt::format("local_radius = {}: must be in [2, 20] bonds", o.local_radius));
  // The region (radius + 2 bonds of shell) must not wrap around the torus onto itself.
  const double reach = 2.0 * (o.local_radius + 3) * model.a;
  const double box_x = o.length * std::sqrt(3.0) * model.a, box_y = o.width / 2 * 1.5 * model.a;
  if (std::min(box_x, box_y) < reach)
    throw InputError(fmt::format("width {} x length {}: torus {:.4g} x {:.4g} too small for local_radius {} (needs >= {:.4g} across)",
                                 o.width, o.length, box_x, box_y, o.local_radius, reach));
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) throw InputError(fmt::format("{} = {}: must be > 0", name, v));
  };
  auto non_negative = [](double v, const char* name) {
    if (!(v >= 0.0) || !std::isfinite(v)) throw InputError(fmt::format("{} = {}: must be >= 0", name, v));
  };
  // Attempts per atom: beyond 1e6 the counts overflow (and the run would never end anyway).
  auto per_atom = [](double v, const char* name) {
    if (!(v <= 1e6)) throw InputError(fmt::format("{} = {}: must be <= 1e6 per atom", name, v));
  };
  const CrnSchedule& s = o.schedule;
  positive(s.kT_randomise, "schedule.kT_randomise");
  positive(s.kT_final, "schedule.kT_final");
  non_negative(s.randomise_switches, "schedule.randomise_switches");
  positive(s.randomise_attempt_limit, "schedule.randomise_attempt_limit");
  non_negative(s.stage_attempts, "schedule.stage_attempts");
  non_negative(s.quench_attempts, "schedule.quench_attempts");
  per_atom(s.randomise_switches, "schedule.randomise_switches");
  per_atom(s.randomise_attempt_limit, "schedule.randomise_attempt_limit");
  per_atom(s.stage_attempts, "schedule.stage_attempts");
  per_atom(s.quench_attempts, "schedule.quench_attempts");
  if (s.kT_final >= s.kT_randomise)
    throw InputError(fmt::format("schedule.kT_final = {} must be below schedule.kT_randomise = {} (cooling)", s.kT_final, s.kT_randomise));
  if (s.cooling_stages < 1 || s.cooling_stages > 10000)
    throw InputError(fmt::format("schedule.cooling_stages = {}: must be in [1, 10000]", s.cooling_stages));
  positive(o.global_relax_every, "relax.global_every");
  for (const FireOptions* f : {&o.local_fire, &o.global_fire}) {
    positive(f->force_tolerance, "relax force tolerance");
    if (f->max_steps < 1) throw InputError(fmt::format("relax max_steps = {}: must be >= 1", f->max_steps));
    positive(f->k_soft, "relax.reject_stiffness");
  }
  positive(o.final_force_tolerance, "relax.final_force_tolerance");
  if (s.long_bond_rounds < 0 || s.long_bond_rounds > 1000)
    throw InputError(fmt::format("schedule.long_bond_rounds = {}: must be in [0, 1000] (0: no long-bond pass)", s.long_bond_rounds));
  if (s.long_bond_keep_hexagons < 0 || s.long_bond_keep_hexagons > 1)
    throw InputError(fmt::format("schedule.long_bond_keep_hexagons = {}: must be 0 or 1", s.long_bond_keep_hexagons));
  if (!(s.long_bond_length >= 1.0 && s.long_bond_length < model.break_ratio))
    throw InputError(fmt::format("schedule.long_bond_length = {}: must be in [1, break_ratio = {}) bond lengths a",
                                 s.long_bond_length, model.break_ratio));
}

// ---------------------------------------------------------------------------------------------
// One switch attempt

SwitchMonteCarlo::SwitchMonteCarlo(SwitchNetwork& net, const Model& model, const CrnOptions& options)
    : net_(net), model_(model), options_(options), local_of_(net.atom_count(), -1) {}

void SwitchMonteCarlo::collect_free(std::int32_t b, std::int32_t c) {
  free_.assign({b, c});
  local_of_[b] = 0;
  local_of_[c] = 1;
  std::size_t level = 0;
  for (int depth = 0; depth < options_.local_radius; ++depth) {
    const std::size_t end = free_.size();
    for (; level < end; ++level)
      for (std::int32_t j : net_.neighbours(free_[level]))
        if (local_of_[j] < 0) {
          local_of_[j] = static_cast<std::int32_t>(free_.size());
          free_.push_back(j);
        }
  }
}

std::int32_t SwitchMonteCarlo::local_id(LocalTerms& terms, std::int32_t atom) {
  if (local_of_[atom] < 0) {
    local_of_[atom] = static_cast<std::int32_t>(terms.atoms.size());
    terms.atoms.push_back(atom);
  }
  return local_of_[atom];
}

// Every bond and angle of the current topology that touches a free atom. Shell atoms get local
// ids as they are met; the caller clears them from local_of_.
void SwitchMonteCarlo::collect_terms(LocalTerms& terms) {
  const auto nf = static_cast<std::int32_t>(free_.size());
  terms.atoms = free_;
  terms.free_count = free_.size();
  terms.bonds.clear();
  terms.angles.clear();
  constexpr int kPairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  for (std::int32_t i = 0; i < nf; ++i) {
    const auto& nb = net_.neighbours(free_[i]);
    std::array<std::int32_t, 3> l{};
    for (int k = 0; k < 3; ++k) {
      l[k] = local_id(terms, nb[k]);
      if (l[k] >= nf || i < l[k]) terms.bonds.push_back({i, l[k]});
    }
    for (const auto& p : kPairs) terms.angles.push_back({i, l[p[0]], l[p[1]]});
  }
  const std::size_t shell_end = terms.atoms.size();
  auto is_free = [&](std::int32_t atom) { return local_of_[atom] >= 0 && local_of_[atom] < nf; };
  for (std::size_t v = terms.free_count; v < shell_end; ++v) {
    const auto& nb = net_.neighbours(terms.atoms[v]);
    for (const auto& p : kPairs)
      if (is_free(nb[p[0]]) || is_free(nb[p[1]]))
        terms.angles.push_back({static_cast<std::int32_t>(v), local_id(terms, nb[p[0]]), local_id(terms, nb[p[1]])});
  }
}

bool SwitchMonteCarlo::planar(const LocalTerms& terms, std::span<const Vec2> x) const {
  const Box& box = net_.box();
  auto at = [&](std::int32_t l) { return x[0] + box.minimum_image(x[l] - x[0]); };
  for (std::size_t v = 0; v < terms.atoms.size(); ++v) {
    const auto& nb = net_.neighbours(terms.atoms[v]);
    if (local_of_[nb[0]] < 0 || local_of_[nb[1]] < 0 || local_of_[nb[2]] < 0) continue;
    const Vec2 p = at(static_cast<std::int32_t>(v));
    if (!counter_clockwise(at(local_of_[nb[0]]) - p, at(local_of_[nb[1]]) - p, at(local_of_[nb[2]]) - p)) return false;
  }
  std::vector<std::array<Vec2, 2>> seg;
  seg.reserve(terms.bonds.size());
  for (const auto& [i, j] : terms.bonds) seg.push_back({at(i), at(j)});
  for (std::size_t p = 0; p < seg.size(); ++p)
    for (std::size_t q = p + 1; q < seg.size(); ++q) {
      const auto& bp = terms.bonds[p];
      const auto& bq = terms.bonds[q];
      if (bp[0] == bq[0] || bp[0] == bq[1] || bp[1] == bq[0] || bp[1] == bq[1]) continue;
      if (segments_cross(seg[p][0], seg[p][1], seg[q][0], seg[q][1])) return false;
    }
  return true;
}

double SwitchMonteCarlo::longest_bond(const LocalTerms& terms, std::span<const Vec2> x) const {
  double longest = 0.0;
  for (const auto& [i, j] : terms.bonds) longest = std::max(longest, norm(net_.box().minimum_image(x[j] - x[i])));
  return longest;
}

SwitchAttempt SwitchMonteCarlo::attempt(std::int32_t atom, int slot, bool left, double kT, double u, Acceptance acceptance) {
  const bool shortening = acceptance != Acceptance::metropolis;
  if (shortening) kT = 0.0;
  SwitchAttempt out;
  Switch s;
  out.verdict = net_.check(atom, slot, left, options_.rules, s);
  if (out.verdict != SwitchVerdict::ok) return out;
  out.relaxed = true;
  const Box& box = net_.box();
  const auto& pos = net_.positions();

  collect_free(s.b, s.c);
  collect_terms(before_);
  for (std::size_t k = before_.free_count; k < before_.atoms.size(); ++k) local_of_[before_.atoms[k]] = -1;
  x_before_.resize(before_.atoms.size());
  for (std::size_t k = 0; k < before_.atoms.size(); ++k) x_before_[k] = pos[before_.atoms[k]];
  const double e_before = local_energy(before_, x_before_, box, model_, {});

  const auto hexagons = [&] { return net_.histogram().size() > 6 ? net_.histogram()[6] : 0; };
  const std::int64_t hexagons_before = hexagons();
  net_.apply(s);
  if (acceptance == Acceptance::shortening_keeping_hexagons && hexagons() > hexagons_before) {
    net_.undo();
    for (std::int32_t g : free_) local_of_[g] = -1;
    out.relaxed = false;
    out.more_hexagons = true;
    return out;
  }
  collect_terms(after_);
  x_after_.resize(after_.atoms.size());
  for (std::size_t k = 0; k < after_.atoms.size(); ++k) x_after_[k] = pos[after_.atoms[k]];
  // Start from b-c turned by 90 degrees about its midpoint, the way that brings c to a and b to d.
  const Vec2 half = 0.5 * box.minimum_image(x_after_[1] - x_after_[0]);
  const Vec2 mid = x_after_[0] + half;
  const Vec2 turned{-half.y, half.x};
  auto miss = [&](Vec2 to_c) {
    const Vec2 ca = box.minimum_image(mid + to_c - pos[s.a]), bd = box.minimum_image(mid - to_c - pos[s.d]);
    return dot(ca, ca) + dot(bd, bd);
  };
  const Vec2 to_c = miss(turned) <= miss(-turned) ? turned : -turned;
  x_after_[0] = mid - to_c;
  x_after_[1] = mid + to_c;

  // Metropolis by a threshold drawn first (Barkema-Mousseau): accept iff dE < -kT ln u.
  const double threshold = kT > 0.0 ? -kT * std::log(u) : 0.0;
  FireOptions fire = options_.local_fire;
  fire.give_up_above = e_before + threshold;
  const FireResult r = fire_minimise(after_, x_after_, box, model_, fire);
  out.steps = r.steps;
  out.gave_up = r.gave_up;
  out.delta_energy = r.energy - e_before;
  out.accepted = !r.gave_up && out.delta_energy < threshold;
  if (out.accepted && shortening && longest_bond(after_, x_after_) >= longest_bond(before_, x_before_)) {
    out.accepted = false;
    out.lengthened = true;
  }
  if (out.accepted && !planar(after_, x_after_)) {
    out.accepted = false;
    out.crossing = true;
  }
  if (out.accepted) {
    auto& p = net_.positions();
    for (std::size_t k = 0; k < after_.free_count; ++k)
      p[after_.atoms[k]] = {wrap(x_after_[k].x, box.length.x), wrap(x_after_[k].y, box.length.y)};
  } else {
    net_.undo();
  }
  for (std::int32_t g : after_.atoms) local_of_[g] = -1;
  return out;
}

namespace {

LocalTerms all_terms(const SwitchNetwork& net) {
  LocalTerms t;
  const auto n = static_cast<std::int32_t>(net.atom_count());
  t.atoms.resize(n);
  for (std::int32_t i = 0; i < n; ++i) t.atoms[i] = i;
  t.free_count = static_cast<std::size_t>(n);
  for (std::int32_t i = 0; i < n; ++i) {
    const auto& nb = net.neighbours(i);
    for (std::int32_t j : nb)
      if (i < j) t.bonds.push_back({i, j});
    t.angles.push_back({i, nb[0], nb[1]});
    t.angles.push_back({i, nb[0], nb[2]});
    t.angles.push_back({i, nb[1], nb[2]});
  }
  return t;
}

}  // namespace

double SwitchMonteCarlo::relax_globally() {
  const LocalTerms t = all_terms(net_);
  auto& p = net_.positions();
  const FireResult r = fire_minimise(t, p, net_.box(), model_, options_.global_fire);
  for (Vec2& x : p) x = {wrap(x.x, net_.box().length.x), wrap(x.y, net_.box().length.y)};
  return r.energy;
}

double SwitchMonteCarlo::energy() { return local_energy(all_terms(net_), net_.positions(), net_.box(), model_, {}); }

// ---------------------------------------------------------------------------------------------
// The schedule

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

// Everything the trajectory depends on besides the network: restored exactly by a checkpoint.
struct Counters {
  std::int64_t stage = 0, stage_attempts = 0, stage_accepts = 0;
  std::int64_t attempts = 0, accepts = 0, since_global = 0, global_relaxations = 0;
  std::int64_t relaxed = 0, gave_up = 0, crossing = 0, relax_steps = 0;
  std::array<std::int64_t, 6> verdicts{};
};

// Option values that a resumed run must share with the run that wrote the checkpoint.
std::string fingerprint(const CrnOptions& o, const Model& m) {
  const CrnSchedule& s = o.schedule;
  return fmt::format("{} {} {} {} {} {} {:a} {} {:a} {:a} {} {:a} {:a} {:a} {:a} {:a} {:a} {} {:a} {:a} {:a} {} {:a} {} | {:a} {:a} {:a} {:a}",
                     o.width, o.length, o.seed, o.rules.min_ring, o.rules.max_ring, o.local_radius,
                     o.local_fire.force_tolerance, o.local_fire.max_steps, o.local_fire.k_soft, o.global_relax_every,
                     o.global_fire.max_steps, o.global_fire.force_tolerance, o.final_force_tolerance, s.kT_randomise,
                     s.randomise_switches, s.randomise_attempt_limit, s.kT_final, s.cooling_stages, s.stage_attempts,
                     s.quench_attempts, o.local_fire.dt_max, s.long_bond_rounds, s.long_bond_length, s.long_bond_keep_hexagons, m.a, m.k_r, m.k_theta, m.cos_theta0);
}

constexpr const char* kCheckpointMagic = "crnfrac-www-checkpoint-1";

template <typename T>
void put(std::ostream& out, const T& value) { out.write(reinterpret_cast<const char*>(&value), sizeof(T)); }
template <typename T>
void get(std::istream& in, T& value) { in.read(reinterpret_cast<char*>(&value), sizeof(T)); }

void write_checkpoint(const std::string& path, const std::string& print, const SwitchNetwork& net,
                      const std::mt19937_64& rng, const Counters& counters) {
  const std::string tmp = temporary_name(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(fmt::format("{}: cannot write checkpoint", path));
    std::ostringstream rng_state;
    rng_state << rng;
    for (const std::string& text : {std::string(kCheckpointMagic), print, rng_state.str()}) {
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

SwitchNetwork read_checkpoint(const std::string& path, const std::string& print, std::mt19937_64& rng, Counters& counters) {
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
  if (text() != kCheckpointMagic) throw InputError(fmt::format("{}: not a crnfrac generate checkpoint", path));
  if (text() != print) throw InputError(fmt::format("{}: checkpoint was written with different options or seed", path));
  std::istringstream rng_state(text());
  rng_state >> rng;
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

// The Monte Carlo part of one generation: the network, its mover, the plan and the counters.
struct Generation {
  Clocks clocks;
  const CrnOptions& options;
  const CrnRun& run;
  const std::string print;
  std::mt19937_64 rng;
  Counters k;
  SwitchNetwork net;
  std::vector<Stage> plan;
  SwitchMonteCarlo mc;
  double energy = 0.0;      // for progress lines only
  double global_cpu = 0.0;  // CPU time of the periodic global relaxations (this session)
  std::int64_t window_attempts = 0, window_accepts = 0;

  Generation(const CrnOptions& o, const Model& model, const CrnRun& r)
      : options(o), run(r), print(fingerprint(o, model)), rng(o.seed),
        net(r.resume ? read_checkpoint(r.checkpoint, print, rng, k)
                     : SwitchNetwork(make_honeycomb({.width = o.width, .length = o.length, .periodic_y = true, .a = model.a}))),
        plan(stages(o, net.atom_count())), mc(net, model, o), energy(mc.energy()) {}

  std::int64_t atoms() const { return static_cast<std::int64_t>(net.atom_count()); }
  void report();
  void anneal();
  void relax_if_due();
};

// One progress line: stage, acceptance, energy, ring fractions, time and an ETA from the plan.
void Generation::report() {
  if (!run.progress) return;
  const auto& h = net.histogram();
  auto p = [&](std::size_t size) { return size < h.size() ? static_cast<double>(h[size]) / net.ring_count() : 0.0; };
  // Planned attempts: the randomisation estimated from its acceptance so far.
  double planned = 0.0, done = 0.0;
  for (std::size_t s = 0; s < plan.size(); ++s) {
    double len = static_cast<double>(plan[s].attempt_limit);
    if (plan[s].accept_target >= 0 && k.accepts > 0 && s == 0)
      len = std::min(len, plan[s].accept_target * static_cast<double>(std::max<std::int64_t>(k.attempts, 1)) /
                              static_cast<double>(std::max<std::int64_t>(k.stage == 0 ? k.stage_accepts : k.accepts, 1)));
    planned += len;
    if (static_cast<std::int64_t>(s) < k.stage) done += len;
  }
  done += static_cast<double>(k.stage_attempts);
  const double t = clocks.seconds(), eta = done > 0.0 ? t * (planned - done) / done : 0.0;
  run.progress(fmt::format("generate: stage {}/{} kT {:.4f} | attempts {} accepted {} ({:.1f}% now) | E/atom {:.5f} | "
                           "P4 {:.3f} P5 {:.3f} P6 {:.3f} P7 {:.3f} P8 {:.3f} | {:.0f} s, ETA {:.0f} s",
                           std::min<std::size_t>(k.stage + 1, plan.size()), plan.size(),
                           plan[std::min<std::size_t>(k.stage, plan.size() - 1)].kT, k.attempts,
                           k.accepts, window_attempts ? 100.0 * window_accepts / window_attempts : 0.0, energy / atoms(),
                           p(4), p(5), p(6), p(7), p(8), t, std::max(eta, 0.0)));
  window_attempts = window_accepts = 0;
}

// The periodic global relaxation, every global_every x N accepted switches.
void Generation::relax_if_due() {
  const auto every = std::max<std::int64_t>(1, std::llround(options.global_relax_every * static_cast<double>(atoms())));
  if (++k.since_global < every) return;
  const double before = process_cpu_seconds();
  energy = mc.relax_globally();
  global_cpu += process_cpu_seconds() - before;
  k.since_global = 0;
  ++k.global_relaxations;
}

// Randomisation, cooling and T = 0 quench: the Metropolis stages of the plan, with progress
// lines and checkpoints on wall-time intervals.
void Generation::anneal() {
  const auto n = static_cast<std::uint64_t>(atoms());
  double next_progress = run.progress_seconds, next_checkpoint = run.checkpoint_seconds;
  for (; k.stage < static_cast<std::int64_t>(plan.size()); ++k.stage, k.stage_attempts = k.stage_accepts = 0) {
    const Stage& st = plan[k.stage];
    while (k.stage_attempts < st.attempt_limit && (st.accept_target < 0 || k.stage_accepts < st.accept_target)) {
      const std::uint64_t pick = rng(), draw = rng();
      const auto atom = static_cast<std::int32_t>(((pick >> 32) * n) >> 32);
      const int slot = static_cast<int>((pick & 0xffff) % 3);
      const bool left = ((pick >> 16) & 1) != 0;
      const double u = static_cast<double>((draw >> 11) + 1) * 0x1.0p-53;
      const SwitchAttempt a = mc.attempt(atom, slot, left, st.kT, u);
      ++k.attempts;
      ++k.stage_attempts;
      ++window_attempts;
      ++k.verdicts[static_cast<std::size_t>(a.verdict)];
      k.relaxed += a.relaxed;
      k.gave_up += a.gave_up;
      k.crossing += a.crossing;
      k.relax_steps += a.steps;
      if (a.accepted) {
        ++k.accepts;
        ++k.stage_accepts;
        ++window_accepts;
        energy += a.delta_energy;
        relax_if_due();
      }
      if ((k.attempts & 255) == 0) {
        const double t = clocks.seconds();
        if (t >= next_progress) {
          report();
          next_progress = t + run.progress_seconds;
        }
        if (!run.checkpoint.empty() && t >= next_checkpoint) {
          write_checkpoint(run.checkpoint, print, net, rng, k);
          next_checkpoint = t + run.checkpoint_seconds;
        }
      }
    }
  }
  report();
}

struct LongBondPass {
  std::int64_t rounds = 0, targets = 0, attempts = 0, accepted = 0, lengthened = 0, more_hexagons = 0;
  double longest_before = 0.0;  // longest bond / a when the pass began
};

// Bonds i < j of the network longer than `length`, longest first (ties by atom ids).
std::vector<std::pair<double, std::array<std::int32_t, 2>>> long_bonds(const SwitchNetwork& net, double length) {
  std::vector<std::pair<double, std::array<std::int32_t, 2>>> out;
  const auto n = static_cast<std::int32_t>(net.atom_count());
  for (std::int32_t i = 0; i < n; ++i)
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

// The targeted T = 0 pass (CrnSchedule::long_bond_rounds): for each long bond, longest first,
// the switches of the bond and of the 12 bonds within two bonds of it (both trans pairs) are tried in a
// fixed order until one lowers the energy and shortens the longest bond of its region.
// Deterministic (no random numbers), so a resumed run repeats it exactly.
LongBondPass shorten_long_bonds(SwitchNetwork& net, SwitchMonteCarlo& mc, const CrnOptions& o, double a) {
  LongBondPass pass;
  const double length = o.schedule.long_bond_length * a;
  const Acceptance acceptance = o.schedule.long_bond_keep_hexagons ? Acceptance::shortening_keeping_hexagons : Acceptance::shortening;
  for (; pass.rounds < o.schedule.long_bond_rounds; ++pass.rounds) {
    mc.relax_globally();
    const auto targets = long_bonds(net, length);
    if (pass.rounds == 0) pass.longest_before = targets.empty() ? 0.0 : targets.front().first / a;
    std::int64_t accepted = 0;
    for (const auto& [r0, bond] : targets) {
      const auto [i, j] = bond;
      const int slot = net.slot_of(i, j);
      if (slot < 0 || norm(net.box().minimum_image(net.positions()[j] - net.positions()[i])) <= length) continue;
      ++pass.targets;
      const auto candidates = nearby_bonds(net, i, j);
      for (const auto& [u, v] : candidates) {
        bool done = false;
        for (bool left : {true, false}) {
          const SwitchAttempt t = mc.attempt(u, net.slot_of(u, v), left, 0.0, 1.0, acceptance);
          pass.attempts += t.relaxed;
          pass.more_hexagons += t.more_hexagons;
          pass.lengthened += t.lengthened;
          if ((done = t.accepted)) break;
        }
        if (done) {
          ++accepted;
          break;
        }
      }
    }
    pass.accepted += accepted;
    if (accepted == 0) break;
  }
  return pass;
}

double longest_bond_over_a(const Network& net, double a) {
  double longest = 0.0;
  for (const Bond& b : net.bonds) longest = std::max(longest, norm(net.box.minimum_image(net.position[b[1]] - net.position[b[0]])));
  return longest / a;
}

Parameters figures(const Counters& k, const LongBondPass& pass, const RelaxResult& final_relax, const Network& torus, double a) {
  const char* verdict_names[6] = {"ok", "small_ring", "large_ring", "duplicate_bond", "adjacent_far_rings", "degenerate"};
  Parameters f;
  f["attempts"] = k.attempts;
  f["accepted"] = k.accepts;
  for (std::size_t v = 1; v < 6; ++v) f[fmt::format("rejected_{}", verdict_names[v])] = k.verdicts[v];
  f["relaxed_attempts"] = k.relaxed;
  f["rejected_early"] = k.gave_up;
  f["rejected_crossing"] = k.crossing;
  f["mean_local_relax_steps"] = k.relaxed ? static_cast<double>(k.relax_steps) / k.relaxed : 0.0;
  f["global_relaxations"] = k.global_relaxations;
  f["long_bond_pass_rounds"] = pass.rounds;
  f["long_bond_pass_targets"] = pass.targets;
  f["long_bond_pass_attempts"] = pass.attempts;
  f["long_bond_pass_accepted"] = pass.accepted;
  f["long_bond_pass_rejected_lengthened"] = pass.lengthened;
  f["long_bond_pass_rejected_more_hexagons"] = pass.more_hexagons;
  f["longest_bond_before_pass"] = pass.longest_before;
  f["longest_bond"] = longest_bond_over_a(torus, a);
  f["final_relax_steps"] = std::int64_t{final_relax.steps};
  f["final_relax_converged"] = std::int64_t{final_relax.converged};
  f["final_max_force"] = final_relax.max_force;
  return f;
}

}  // namespace

CrnResult generate_crn(const CrnOptions& options, const Model& model, const CrnRun& run) {
  validate(options, model);
  Generation g(options, model, run);
  g.anneal();
  const double mc_seconds = g.clocks.seconds(), mc_cpu_seconds = g.clocks.cpu_seconds();
  const LongBondPass pass = shorten_long_bonds(g.net, g.mc, options, model.a);
  if (run.progress && options.schedule.long_bond_rounds > 0)
    run.progress(fmt::format("generate: long-bond pass: {} rounds, {} targets, {} of {} switches kept (longest bond {:.4f} a before)",
                             pass.rounds, pass.targets, pass.accepted, pass.attempts, pass.longest_before));

  // Closing relaxation: positions at fixed box, then positions and box to zero stress.
  if (run.progress) run.progress("generate: Monte Carlo done; relaxing the network and its box to zero stress");
  g.mc.relax_globally();
  CrnResult result;
  result.torus = g.net.network();
  const RelaxResult final_relax = relax(result.torus, derive_angles(result.torus), model,
                                        {.force_tolerance = options.final_force_tolerance, .relax_box = true});
  for (Vec2& x : result.torus.position)
    x = {wrap(x.x, result.torus.box.length.x), wrap(x.y, result.torus.box.length.y)};
  result.figures = figures(g.k, pass, final_relax, result.torus, model.a);
  result.mc_seconds = mc_seconds;
  result.mc_cpu_seconds = mc_cpu_seconds;
  result.global_relax_cpu_seconds = g.global_cpu;
  result.seconds = g.clocks.seconds();
  result.cpu_seconds = g.clocks.cpu_seconds();
  return result;
}

// ---------------------------------------------------------------------------------------------
// Torus -> fracture strip

std::int64_t cut_to_strip(Network& net) {
  const double ly = net.box.length.y;
  // A bond crosses the line y = seam iff its ends land more than ly/2 apart once y - seam is
  // wrapped into [0, ly): the same rule that cuts it below.
  auto crosses = [&](const Bond& b, double seam) {
    return std::abs(wrap(net.position[b[1]].y - seam, ly) - wrap(net.position[b[0]].y - seam, ly)) > 0.5 * ly;
  };
  // The seam: the first of 512 evenly spaced lines (offset from the box edge) crossed by the fewest bonds.
  constexpr int kLines = 512;
  double seam = 0.0;
  std::int64_t fewest = -1;
  for (int k = 0; k < kLines; ++k) {
    const double y = ly * (k + 0.5) / kLines;
    std::int64_t crossing = 0;
    for (const Bond& b : net.bonds) crossing += crosses(b, y);
    if (fewest < 0 || crossing < fewest) { fewest = crossing; seam = y; }
  }
  for (Vec2& p : net.position) p.y = wrap(p.y - seam, ly);
  std::vector<Bond> kept;
  std::int64_t cut = 0;
  for (const Bond& b : net.bonds) {
    const double y0 = net.position[b[0]].y, y1 = net.position[b[1]].y;
    if (std::abs(y1 - y0) > 0.5 * ly) {  // the minimum image crosses the seam
      ++cut;
      net.grip[b[0]] = y0 < y1 ? Grip::bottom : Grip::top;
      net.grip[b[1]] = y0 < y1 ? Grip::top : Grip::bottom;
    } else {
      kept.push_back(b);
    }
  }
  net.bonds = std::move(kept);
  double lo = 1e300, hi = -1e300;
  for (const Vec2& p : net.position) { lo = std::min(lo, p.y); hi = std::max(hi, p.y); }
  for (Vec2& p : net.position) p.y -= lo;
  net.box.periodic[1] = false;
  net.box.length.y = hi - lo;
  return cut;
}

}  // namespace crnfrac
