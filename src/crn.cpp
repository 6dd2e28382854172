#include "crnfrac/crn.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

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
  positive(o.sweep_attempts, "relax.sweep_attempts");
  per_atom(o.sweep_attempts, "relax.sweep_attempts");
  for (const FireOptions* f : {&o.local_fire, &o.global_fire}) {
    positive(f->force_tolerance, "relax force tolerance");
    if (f->max_steps < 1) throw InputError(fmt::format("relax max_steps = {}: must be >= 1", f->max_steps));
    positive(f->k_soft, "relax.reject_stiffness");
  }
  positive(o.final_force_tolerance, "relax.final_force_tolerance");
  if (s.long_bond_rounds < 0 || s.long_bond_rounds > 1000)
    throw InputError(fmt::format("schedule.long_bond_rounds = {}: must be in [0, 1000] (0: no long-bond pass)", s.long_bond_rounds));
  if (s.long_bond_keep_hexagons < 0 || s.long_bond_keep_hexagons > 2)
    throw InputError(fmt::format("schedule.long_bond_keep_hexagons = {}: must be 0, 1 or 2 (0: any switch; 1: none that adds "
                                 "6-rings; 2: those first)", s.long_bond_keep_hexagons));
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

// The first `count` atoms of a region lie in the zone (at positions x).
bool SwitchMonteCarlo::inside(std::span<const Vec2> x, std::size_t count) const {
  if (!zone_) return true;
  const Box& box = net_.box();
  for (std::size_t k = 0; k < count; ++k)
    if (!zone_({wrap(x[k].x, box.length.x), wrap(x[k].y, box.length.y)})) return false;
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
  if (!inside(x_before_, before_.atoms.size())) {
    for (std::int32_t g : free_) local_of_[g] = -1;
    out.relaxed = false;
    out.outside = true;
    return out;
  }
  const double e_before = local_energy(before_, x_before_, box, model_, {});

  // Rules of the pass on the topology alone, checked before relaxing.
  const auto hexagons = [&] { return net_.histogram().size() > 6 ? net_.histogram()[6] : 0; };
  const std::int64_t hexagons_before = hexagons();
  const bool keep_crystallites = shortening && options_.schedule.long_bond_keep_crystallites;
  const CrystalliteCount crystals_before = keep_crystallites ? net_.crystallites_near(s.b, s.c) : CrystalliteCount{};
  net_.apply(s);
  out.more_hexagons = acceptance == Acceptance::shortening_keeping_hexagons && hexagons() > hexagons_before;
  if (keep_crystallites && !out.more_hexagons) {
    const CrystalliteCount after = net_.crystallites_near(s.b, s.c);
    out.more_crystallite = after.crystalline > crystals_before.crystalline || after.rings > crystals_before.rings;
  }
  if (out.more_hexagons || out.more_crystallite) {
    net_.undo();
    for (std::int32_t g : free_) local_of_[g] = -1;
    out.relaxed = false;
    return out;
  }
  collect_terms(after_);
  x_after_.resize(after_.atoms.size());
  for (std::size_t k = 0; k < after_.atoms.size(); ++k) x_after_[k] = pos[after_.atoms[k]];
  if (!inside(x_after_, after_.atoms.size())) {
    net_.undo();
    for (std::int32_t g : after_.atoms) local_of_[g] = -1;
    out.relaxed = false;
    out.outside = true;
    return out;
  }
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
  if (out.accepted && !inside(x_after_, after_.free_count)) {
    out.accepted = false;
    out.outside = true;
  }
  if (out.accepted) {
    auto& p = net_.positions();
    for (std::size_t k = 0; k < after_.free_count; ++k) {
      p[after_.atoms[k]] = {wrap(x_after_[k].x, box.length.x), wrap(x_after_[k].y, box.length.y)};
      moved_.push_back(after_.atoms[k]);
    }
    switches_.push_back(s);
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

int SwitchMonteCarlo::relax_region(std::span<const std::int32_t> atoms) {
  free_.assign(atoms.begin(), atoms.end());
  for (std::size_t k = 0; k < free_.size(); ++k) local_of_[free_[k]] = static_cast<std::int32_t>(k);
  LocalTerms& t = before_;
  collect_terms(t);
  for (std::int32_t g : t.atoms) local_of_[g] = -1;
  auto& p = net_.positions();
  x_before_.resize(t.atoms.size());
  for (std::size_t k = 0; k < t.atoms.size(); ++k) x_before_[k] = p[t.atoms[k]];
  if (!inside(x_before_, t.atoms.size())) return -1;
  const FireResult r = fire_minimise(t, x_before_, net_.box(), model_, options_.global_fire);
  if (!inside(x_before_, t.free_count)) return -1;
  const Box& box = net_.box();
  for (std::size_t k = 0; k < t.free_count; ++k) {
    p[t.atoms[k]] = {wrap(x_before_[k].x, box.length.x), wrap(x_before_[k].y, box.length.y)};
    moved_.push_back(t.atoms[k]);
  }
  return r.steps;
}

double SwitchMonteCarlo::energy() { return local_energy(all_terms(net_), net_.positions(), net_.box(), model_, {}); }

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
