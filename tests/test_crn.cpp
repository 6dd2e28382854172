// WWW bond switching: topology invariants, the Stone-Wales defect energy, Metropolis limits,
// the local relaxation against the reference forces, determinism and checkpoint/resume.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <set>

#include "crnfrac/crn.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/forces.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/relax.hpp"
#include "crnfrac/rings.hpp"

using namespace crnfrac;

namespace {

// Degree 3 with distinct, mutual neighbours; N/2 rings of total size 3N (<n> = 6, Euler); the
// incrementally kept rings agree with rings traced from scratch.
void expect_valid_torus_map(const SwitchNetwork& net) {
  const auto n = static_cast<std::int32_t>(net.atom_count());
  for (std::int32_t i = 0; i < n; ++i) {
    const auto& nb = net.neighbours(i);
    ASSERT_TRUE(nb[0] != nb[1] && nb[0] != nb[2] && nb[1] != nb[2]) << "atom " << i;
    for (std::int32_t j : nb) ASSERT_GE(net.slot_of(j, i), 0) << "bond " << i << "-" << j << " is one-sided";
  }
  ASSERT_EQ(net.ring_count(), net.atom_count() / 2);
  std::int64_t total = 0, rings = 0;
  const auto& h = net.histogram();
  for (std::size_t s = 0; s < h.size(); ++s) { total += h[s] * static_cast<std::int64_t>(s); rings += h[s]; }
  EXPECT_EQ(rings, n / 2);
  EXPECT_EQ(total, 3 * n);
  const SwitchNetwork fresh(net.box(), net.positions(), net.all_neighbours());
  std::vector<std::int64_t> a = h, b = fresh.histogram();
  a.resize(std::max(a.size(), b.size()));
  b.resize(a.size());
  EXPECT_EQ(a, b);
}

std::set<std::pair<int, int>> bond_set(const SwitchNetwork& net) {
  std::set<std::pair<int, int>> s;
  for (const Bond& b : net.network().bonds) s.insert({b[0], b[1]});
  return s;
}

std::string scratch(const std::string& name) { return name + ".rank" + std::to_string(mpi_rank()); }

CrnOptions small_options() {
  CrnOptions o;
  o.width = 32;
  o.length = 20;
  o.local_radius = 4;
  o.schedule = {.kT_randomise = 0.73, .randomise_switches = 0.5, .randomise_attempt_limit = 20, .kT_final = 0.05,
                .cooling_stages = 3, .stage_attempts = 0.3, .quench_attempts = 0.3};
  o.final_force_tolerance = 1e-6;
  return o;
}

// Crystalline hexagons and crystallite rings of the whole network (bond_switch.hpp), counted
// over every ring afresh.
CrystalliteCount crystallites_of(const SwitchNetwork& net) {
  const auto n = static_cast<std::int32_t>(net.ring_count());
  std::vector<std::vector<std::int32_t>> across(n);
  for (std::int32_t r = 0; r < n; ++r) net.ring_neighbours(r, across[r]);
  auto hexagon = [&](std::int32_t r) { return net.ring(r).size() == 6; };
  std::vector<char> crystalline(n);
  for (std::int32_t r = 0; r < n; ++r) crystalline[r] = hexagon(r) && std::all_of(across[r].begin(), across[r].end(), hexagon);
  CrystalliteCount count;
  for (std::int32_t r = 0; r < n; ++r) {
    count.crystalline += crystalline[r];
    count.rings += hexagon(r) && (crystalline[r] || std::any_of(across[r].begin(), across[r].end(),
                                                                [&](std::int32_t q) { return crystalline[q] != 0; }));
  }
  return count;
}

// An annealed network with many hexagons and some crystallites (no long-bond pass).
CrnOptions hexagon_rich_options() {
  CrnOptions o = small_options();
  o.schedule.randomise_switches = 0.2;
  o.schedule.long_bond_rounds = 0;
  return o;
}

}  // namespace

TEST(BondSwitch, HoneycombMapHasOnlyHexagons) {
  const SwitchNetwork net(make_honeycomb({.width = 16, .length = 12, .periodic_y = true}));
  expect_valid_torus_map(net);
  EXPECT_EQ(net.histogram().at(6), 16 * 12 / 2);
}

TEST(BondSwitch, InvariantsHoldAfterEveryMove) {
  SwitchNetwork net(make_honeycomb({.width = 24, .length = 16, .periodic_y = true}));
  CrnOptions o;
  o.local_radius = 3;
  o.rules.min_ring = 4;
  SwitchMonteCarlo mc(net, Model{}, o);
  std::mt19937_64 rng(7);
  int accepted = 0;
  for (int t = 0; t < 300; ++t) {
    const auto atom = static_cast<std::int32_t>(rng() % net.atom_count());
    const SwitchAttempt a = mc.attempt(atom, static_cast<int>(rng() % 3), rng() % 2 == 0, 2.0, 0.5);
    accepted += a.accepted;
    expect_valid_torus_map(net);
    if (HasFatalFailure()) return;
  }
  EXPECT_GT(accepted, 20);
  const auto& h = net.histogram();
  for (std::size_t s = 0; s < std::min<std::size_t>(4, h.size()); ++s) EXPECT_EQ(h[s], 0) << s << "-rings";
  const RingStatistics rs = ring_statistics(net.network(), Model{});
  EXPECT_EQ(rs.crossing_bonds, 0);
  EXPECT_DOUBLE_EQ(rs.mean, 6.0);
}

TEST(BondSwitch, OppositeSwitchAndUndoRestoreTheNetwork) {
  SwitchNetwork net(make_honeycomb({.width = 16, .length = 12, .periodic_y = true}));
  const auto neighbours = net.all_neighbours();
  const auto bonds = bond_set(net);
  Switch s;
  ASSERT_EQ(net.check(40, 1, true, {}, s), SwitchVerdict::ok);
  net.apply(s);
  EXPECT_NE(bond_set(net), bonds);
  net.undo();
  EXPECT_EQ(net.all_neighbours(), neighbours);
  expect_valid_torus_map(net);

  net.apply(s);
  EXPECT_EQ(net.histogram().at(5), 2);
  EXPECT_EQ(net.histogram().at(7), 2);
  Switch back;
  ASSERT_EQ(net.check(s.b, net.slot_of(s.b, s.c), false, {}, back), SwitchVerdict::ok);
  net.apply(back);
  EXPECT_EQ(bond_set(net), bonds);
  EXPECT_EQ(net.histogram().at(6), 16 * 12 / 2);
  expect_valid_torus_map(net);
}

TEST(BondSwitch, TopologicalRejections) {
  SwitchNetwork net(make_honeycomb({.width = 16, .length = 12, .periodic_y = true}));
  Switch s;
  EXPECT_EQ(net.check(40, 1, true, {.min_ring = 6}, s), SwitchVerdict::small_ring);
  EXPECT_EQ(net.check(40, 1, true, {.min_ring = 5, .max_ring = 6}, s), SwitchVerdict::large_ring);
  ASSERT_EQ(net.check(40, 1, true, {}, s), SwitchVerdict::ok);
  net.apply(s);
  // On the 5-7-7-5 defect: every verdict is what the ring sizes and adjacencies say.
  std::array<int, 6> seen{};
  for (std::int32_t atom = 0; atom < static_cast<std::int32_t>(net.atom_count()); ++atom)
    for (int slot = 0; slot < 3; ++slot)
      for (bool left : {true, false}) {
        Switch t;
        const SwitchVerdict v = net.check(atom, slot, left, {.min_ring = 5, .max_ring = 7}, t);
        ++seen[static_cast<std::size_t>(v)];
        const int sb = net.slot_of(t.b, t.c), sc = net.slot_of(t.c, t.b);
        const auto size = [&](std::int32_t r) { return static_cast<int>(net.ring(r).size()); };
        const int p = size(net.ring_left_of(t.b, sb)), q = size(net.ring_left_of(t.c, sc));
        const std::int32_t rb = net.ring_left_of(t.b, (sb + 1) % 3), rc = net.ring_left_of(t.c, (sc + 1) % 3);
        if (v == SwitchVerdict::ok) {
          EXPECT_TRUE(p > 5 && q > 5 && size(rb) < 7 && size(rc) < 7 && !net.rings_adjacent(rb, rc));
        } else if (v == SwitchVerdict::small_ring) {
          EXPECT_TRUE(p == 5 || q == 5);
        } else if (v == SwitchVerdict::large_ring) {
          EXPECT_TRUE(size(rb) == 7 || size(rc) == 7);
        } else if (v == SwitchVerdict::adjacent_far_rings) {
          EXPECT_TRUE(net.rings_adjacent(rb, rc));
        }
      }
  EXPECT_GT(seen[static_cast<std::size_t>(SwitchVerdict::ok)], 0);
  EXPECT_GT(seen[static_cast<std::size_t>(SwitchVerdict::small_ring)], 0);
  EXPECT_GT(seen[static_cast<std::size_t>(SwitchVerdict::large_ring)], 0);
}

// What a switch of b-c does to the crystallite counts near b and c is what it does to the whole
// network's, for every allowed switch of an annealed network (the pass's rule relies on it).
TEST(BondSwitch, CrystalliteCountNearASwitchIsTheNetworksChange) {
  SwitchNetwork net(generate_crn(hexagon_rich_options(), Model{}).torus);
  const CrystalliteCount start = crystallites_of(net);
  ASSERT_GT(start.crystalline, 0);
  int changed = 0;
  for (std::int32_t atom = 0; atom < static_cast<std::int32_t>(net.atom_count()); ++atom)
    for (int slot = 0; slot < 3; ++slot)
      for (bool left : {true, false}) {
        Switch s;
        if (net.check(atom, slot, left, SwitchRules{.min_ring = 4, .max_ring = 9}, s) != SwitchVerdict::ok) continue;
        const CrystalliteCount near = net.crystallites_near(s.b, s.c);
        net.apply(s);
        const CrystalliteCount near_after = net.crystallites_near(s.b, s.c), all_after = crystallites_of(net);
        net.undo();
        ASSERT_EQ(all_after.crystalline - start.crystalline, near_after.crystalline - near.crystalline) << "switch at atom " << atom;
        ASSERT_EQ(all_after.rings - start.rings, near_after.rings - near.rings) << "switch at atom " << atom;
        changed += all_after.rings != start.rings;
      }
  EXPECT_GT(changed, 100);
}

TEST(StoneWales, SingleSwitchEnergyMatchesEsw) {
  // 24 x 24 primitive cells: 48 levels of 24 atoms. docs/crn.md: E_SW = 0.726 at full relaxation.
  const Model model;
  SwitchNetwork net(make_honeycomb({.width = 48, .length = 24, .periodic_y = true}));
  CrnOptions o;
  o.local_fire.force_tolerance = 1e-6;
  SwitchMonteCarlo mc(net, model, o);
  const SwitchAttempt a = mc.attempt(500, 0, true, 1e9, 0.5);
  ASSERT_TRUE(a.accepted);
  EXPECT_EQ(net.histogram().at(5), 2);
  EXPECT_EQ(net.histogram().at(7), 2);
  // Local relaxation (radius 5, fixed shell beyond) is constrained: above the full value, by
  // ~16% for this isolated defect, and closer for a larger region.
  const double full = mc.relax_globally();
  EXPECT_NEAR(full, 0.726, 0.004);
  EXPECT_GT(a.delta_energy, full);
  EXPECT_LT(a.delta_energy, full * 1.2);
  SwitchNetwork wide(make_honeycomb({.width = 48, .length = 24, .periodic_y = true}));
  o.local_radius = 10;
  const SwitchAttempt b = SwitchMonteCarlo(wide, model, o).attempt(500, 0, true, 1e9, 0.5);
  EXPECT_GT(b.delta_energy, full);
  EXPECT_LT(b.delta_energy, a.delta_energy - 0.05);
  // The reference forces agree with the local kernel on the whole network.
  const Network out = net.network();
  EXPECT_NEAR(evaluate(out, derive_angles(out), model, {}).energy.total(), full, 1e-9);
  EXPECT_EQ(count_crossing_bonds(out), 0);
}

TEST(LocalRelax, LocalEnergyDifferencesMatchReference) {
  const Model model;
  Network net = make_honeycomb({.width = 16, .length = 12, .periodic_y = true});
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  for (Vec2& p : net.position) p += Vec2{jitter(rng), jitter(rng)};
  SwitchNetwork sw(net);
  // A region with free atoms {0, its neighbours}: move a free atom, compare energy changes.
  LocalTerms t;
  t.atoms = {0, sw.neighbours(0)[0], sw.neighbours(0)[1], sw.neighbours(0)[2]};
  t.free_count = 4;
  std::set<std::int32_t> in(t.atoms.begin(), t.atoms.end());
  auto lid = [&](std::int32_t g) {
    auto it = std::find(t.atoms.begin(), t.atoms.end(), g);
    if (it != t.atoms.end()) return static_cast<std::int32_t>(it - t.atoms.begin());
    t.atoms.push_back(g);
    return static_cast<std::int32_t>(t.atoms.size() - 1);
  };
  auto is_free = [&](std::int32_t g) { auto it = std::find(t.atoms.begin(), t.atoms.begin() + 4, g); return it != t.atoms.begin() + 4; };
  const auto bonds = net.bonds;
  for (const Bond& b : bonds)
    if (is_free(b[0]) || is_free(b[1])) t.bonds.push_back({lid(b[0]), lid(b[1])});
  for (const Angle& a : derive_angles(net))
    if (is_free(a.vertex) || is_free(a.end1) || is_free(a.end2)) t.angles.push_back({lid(a.vertex), lid(a.end1), lid(a.end2)});
  std::vector<Vec2> x(t.atoms.size()), f(t.atoms.size());
  for (std::size_t k = 0; k < x.size(); ++k) x[k] = net.position[t.atoms[k]];
  const auto angles = derive_angles(net);
  std::vector<Vec2> ref(net.atom_count());
  const double e0 = local_energy(t, x, net.box, model, f);
  const double r0 = evaluate(net, angles, model, ref).energy.total();
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_NEAR(f[k].x, ref[t.atoms[k]].x, 1e-12);
    EXPECT_NEAR(f[k].y, ref[t.atoms[k]].y, 1e-12);
  }
  x[2] += Vec2{0.2, -0.1};
  net.position[t.atoms[2]] += Vec2{0.2, -0.1};
  const double e1 = local_energy(t, x, net.box, model, {});
  const double r1 = evaluate(net, angles, model, {}).energy.total();
  EXPECT_NEAR(e1 - e0, r1 - r0, 1e-12);
  // FIRE on the free atoms reaches zero force on them.
  const FireResult r = fire_minimise(t, x, net.box, model, {.force_tolerance = 1e-9, .max_steps = 20000});
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.energy, e1);
}

TEST(Metropolis, AcceptanceTendsToOneAtHighTemperature) {
  SwitchNetwork net(make_honeycomb({.width = 32, .length = 20, .periodic_y = true}));
  CrnOptions o;
  o.local_radius = 3;
  SwitchMonteCarlo mc(net, Model{}, o);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> uniform(1e-12, 1.0);
  auto acceptance = [&](double kT) {
    int relaxed = 0, accepted = 0;
    for (int t = 0; t < 150; ++t) {
      const SwitchAttempt a = mc.attempt(static_cast<std::int32_t>(rng() % net.atom_count()), static_cast<int>(rng() % 3),
                                         rng() % 2 == 0, kT, uniform(rng));
      relaxed += a.relaxed && !a.crossing;
      accepted += a.accepted;
    }
    return static_cast<double>(accepted) / relaxed;
  };
  const double cold = acceptance(0.05), hot = acceptance(1e6);
  EXPECT_LT(cold, 0.5);
  EXPECT_EQ(hot, 1.0);
}

TEST(Generate, SameSeedSameNetworkOtherSeedDifferent) {
  const CrnOptions o = small_options();
  const CrnResult a = generate_crn(o, Model{}), b = generate_crn(o, Model{});
  EXPECT_EQ(a.torus.bonds, b.torus.bonds);
  EXPECT_TRUE(a.torus.position == b.torus.position);
  EXPECT_EQ(a.torus.box.length, b.torus.box.length);
  CrnOptions other = o;
  other.seed = 2;
  EXPECT_NE(generate_crn(other, Model{}).torus.bonds, a.torus.bonds);
  const RingStatistics s = ring_statistics(a.torus, Model{});
  EXPECT_DOUBLE_EQ(s.mean, 6.0);
  EXPECT_EQ(s.coordination[3], static_cast<std::int64_t>(a.torus.atom_count()));
  EXPECT_EQ(s.crossing_bonds, 0);
  EXPECT_EQ(s.count.count(3), 0u);
  EXPECT_LT(s.fraction(6), 1.0);
}

TEST(Generate, ResumeFromCheckpointIsBitwiseIdentical) {
  const CrnOptions o = small_options();
  const std::string file = scratch("resume.checkpoint");
  CrnRun run;
  run.checkpoint = file;
  run.checkpoint_seconds = 1e-9;  // a checkpoint every 256 attempts: the last one is late in the run
  const CrnResult whole = generate_crn(o, Model{}, run);
  ASSERT_TRUE(std::ifstream(file).good());
  CrnRun resume = run;
  resume.checkpoint_seconds = 1e9;
  resume.resume = true;
  const CrnResult resumed = generate_crn(o, Model{}, resume);
  std::remove(file.c_str());
  EXPECT_EQ(resumed.torus.bonds, whole.torus.bonds);
  EXPECT_TRUE(resumed.torus.position == whole.torus.position);
  CrnOptions other = o;
  other.seed = 9;
  generate_crn(o, Model{}, run);
  EXPECT_THROW(generate_crn(other, Model{}, resume), InputError);
  std::remove(file.c_str());
}

// The targeted T = 0 pass after the same anneal (it draws no random numbers): the longest bond
// gets shorter, the energy lower, and the network stays a valid planar 3-coordinated map.
TEST(Generate, LongBondPassShortensTheLongestBond) {
  CrnOptions off = small_options();
  off.schedule.long_bond_rounds = 0;
  CrnOptions on = off;
  on.schedule.long_bond_rounds = 10;
  on.schedule.long_bond_length = 1.02;
  on.schedule.long_bond_keep_hexagons = 0;
  const CrnResult plain = generate_crn(off, Model{}), passed = generate_crn(on, Model{});
  EXPECT_GT(std::get<std::int64_t>(passed.figures.at("long_bond_pass_accepted")), 0);
  EXPECT_EQ(std::get<std::int64_t>(plain.figures.at("long_bond_pass_accepted")), 0);
  EXPECT_LT(std::get<double>(passed.figures.at("longest_bond")), std::get<double>(plain.figures.at("longest_bond")) - 0.01);
  const RingStatistics a = ring_statistics(plain.torus, Model{}), b = ring_statistics(passed.torus, Model{});
  EXPECT_LT(b.energy_per_atom, a.energy_per_atom);
  EXPECT_DOUBLE_EQ(b.mean, 6.0);
  EXPECT_EQ(b.coordination[3], static_cast<std::int64_t>(passed.torus.atom_count()));
  EXPECT_EQ(b.crossing_bonds, 0);
  // Preferring switches that add no 6-ring (keep_hexagons 2) tries those first and falls back to
  // the others: it still shortens the longest bond.
  CrnOptions prefer = on;
  prefer.schedule.long_bond_keep_hexagons = 2;
  const CrnResult preferred = generate_crn(prefer, Model{});
  EXPECT_GT(std::get<std::int64_t>(preferred.figures.at("long_bond_pass_rejected_more_hexagons")), 0);
  EXPECT_LT(std::get<double>(preferred.figures.at("longest_bond")), std::get<double>(plain.figures.at("longest_bond")) - 0.01);
}

// The pass's crystallite rule (long_bond_keep_crystallites): every bond switch of an annealed
// network tried with the pass's acceptance; with the rule no accepted switch adds a crystalline
// hexagon or a crystallite ring (counted afresh over the whole torus), without it some do.
TEST(Generate, PassKeepingCrystallitesGrowsNoCrystallite) {
  const CrnOptions o = hexagon_rich_options();
  const CrnResult annealed = generate_crn(o, Model{});
  struct Outcome {
    int accepted = 0, grew = 0, refused = 0;
  };
  auto try_every_switch = [&](bool keep) {
    CrnOptions rule = o;
    rule.schedule.long_bond_keep_crystallites = keep;
    SwitchNetwork net(annealed.torus);
    SwitchMonteCarlo mc(net, Model{}, rule);
    Outcome out;
    CrystalliteCount before = crystallites_of(net);
    for (std::int32_t atom = 0; atom < static_cast<std::int32_t>(net.atom_count()); ++atom)
      for (int slot = 0; slot < 3; ++slot)
        for (bool left : {true, false}) {
          const SwitchAttempt a = mc.attempt(atom, slot, left, 0.0, 1.0, Acceptance::shortening);
          out.refused += a.more_crystallite;
          if (!a.accepted) continue;
          const CrystalliteCount after = crystallites_of(net);
          ++out.accepted;
          out.grew += after.crystalline > before.crystalline || after.rings > before.rings;
          before = after;
        }
    return out;
  };
  const Outcome kept = try_every_switch(true), free = try_every_switch(false);
  EXPECT_GT(free.grew, 0);
  EXPECT_EQ(free.refused, 0);
  EXPECT_GT(kept.accepted, 0);
  EXPECT_GT(kept.refused, 0);
  EXPECT_EQ(kept.grew, 0);
}

TEST(Strip, HoneycombSeamCutMakesGripRows) {
  Network net = make_honeycomb({.width = 16, .length = 10, .periodic_y = true});
  const std::size_t bonds = net.bond_count();
  EXPECT_EQ(cut_to_strip(net), 10);  // one vertical bond per column crosses the best line
  EXPECT_EQ(net.bond_count(), bonds - 10);
  EXPECT_FALSE(net.box.periodic[1]);
  const Adjacency adj = build_adjacency(net);
  int top = 0, bottom = 0;
  for (std::int32_t i = 0; i < static_cast<std::int32_t>(net.atom_count()); ++i) {
    top += net.grip[i] == Grip::top;
    bottom += net.grip[i] == Grip::bottom;
    EXPECT_EQ(adj.degree(i), net.grip[i] == Grip::none ? 3 : 2);
    EXPECT_GE(net.position[i].y, 0.0);
    EXPECT_LE(net.position[i].y, net.box.length.y);
  }
  EXPECT_EQ(top, 10);
  EXPECT_EQ(bottom, 10);
  for (std::size_t b = 0; b < net.bond_count(); ++b) EXPECT_NEAR(norm(net.bond_vector(b)), 4.0, 1e-9);  // contiguous in y
}

TEST(Options, ImpossibleInputIsRejected) {
  const Model m;
  auto bad = [&](auto change) {
    CrnOptions o = small_options();
    change(o);
    EXPECT_THROW(validate(o, m), InputError);
  };
  EXPECT_NO_THROW(validate(small_options(), m));
  bad([](CrnOptions& o) { o.width = 30; });            // not a multiple of 4 on a torus
  bad([](CrnOptions& o) { o.width = 8; o.length = 6; });  // smaller than the relaxation region
  bad([](CrnOptions& o) { o.rules.min_ring = 3; });
  bad([](CrnOptions& o) { o.rules.max_ring = 6; });
  bad([](CrnOptions& o) { o.schedule.kT_final = 0.0; });
  bad([](CrnOptions& o) { o.schedule.kT_final = 1.0; });  // "cooling" upwards never reaches kT_final
  bad([](CrnOptions& o) { o.schedule.cooling_stages = 0; });
  bad([](CrnOptions& o) { o.schedule.kT_randomise = -1.0; });
  bad([](CrnOptions& o) { o.schedule.long_bond_rounds = -1; });
  bad([](CrnOptions& o) { o.schedule.long_bond_length = 0.9; });   // shorter than a: every bond
  bad([](CrnOptions& o) { o.schedule.long_bond_length = 1.25; });  // a bond that long is broken
  bad([](CrnOptions& o) { o.schedule.long_bond_keep_hexagons = 3; });
  bad([](CrnOptions& o) { o.sweep_attempts = 0.0; });
}

// `crnfrac generate` without a deck is input/crn_default.toml: the deck sets every key, so reading
// it over the built-in defaults must change nothing.
TEST(Options, BuiltInDefaultsAreTheDefaultDeck) {
  const char* source = std::getenv("CRNFRAC_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  const CrnOptions built_in;
  CrnOptions o;
  Model m;
  read_crn_deck(std::string(source) + "/input/crn_default.toml", o, m);
  const CrnSchedule &a = built_in.schedule, &b = o.schedule;
  EXPECT_EQ(o.width, built_in.width);
  EXPECT_EQ(o.length, built_in.length);
  EXPECT_EQ(o.rules.min_ring, built_in.rules.min_ring);
  EXPECT_EQ(o.rules.max_ring, built_in.rules.max_ring);
  EXPECT_EQ(o.local_radius, built_in.local_radius);
  EXPECT_EQ(o.local_fire.k_soft, built_in.local_fire.k_soft);
  EXPECT_EQ(o.sweep_attempts, built_in.sweep_attempts);
  for (auto [x, y] : {std::pair{a.kT_randomise, b.kT_randomise}, {a.randomise_switches, b.randomise_switches},
                      {a.randomise_attempt_limit, b.randomise_attempt_limit}, {a.kT_final, b.kT_final},
                      {a.stage_attempts, b.stage_attempts}, {a.quench_attempts, b.quench_attempts},
                      {a.long_bond_length, b.long_bond_length}})
    EXPECT_EQ(x, y);
  EXPECT_EQ(a.cooling_stages, b.cooling_stages);
  EXPECT_EQ(a.long_bond_rounds, b.long_bond_rounds);
  EXPECT_EQ(a.long_bond_keep_hexagons, b.long_bond_keep_hexagons);
  EXPECT_EQ(a.long_bond_keep_crystallites, b.long_bond_keep_crystallites);
}

TEST(Options, DeckSetsKnownKeysAndRejectsUnknownOnes) {
  const std::string file = scratch("deck.toml");
  std::ofstream(file) << "[lattice]\nwidth = 40\n[schedule]\nkT_final = 0.03\ncooling_stages = 7\n[model]\nk_theta = 0.5\n";
  CrnOptions o;
  Model m;
  read_crn_deck(file, o, m);
  EXPECT_EQ(o.width, 40);
  EXPECT_EQ(o.schedule.cooling_stages, 7);
  EXPECT_DOUBLE_EQ(o.schedule.kT_final, 0.03);
  EXPECT_DOUBLE_EQ(m.k_theta, 0.5);
  std::ofstream(file) << "[schedule]\nkT_finall = 0.03\n";
  EXPECT_THROW(read_crn_deck(file, o, m), InputError);
  std::ofstream(file) << "[lattice]\nwidth = \"wide\"\n";
  EXPECT_THROW(read_crn_deck(file, o, m), InputError);
  std::ofstream(file) << "[schedule]\nlong_bond_keep_crystallites = false\n";
  read_crn_deck(file, o, m);
  EXPECT_FALSE(o.schedule.long_bond_keep_crystallites);
  std::ofstream(file) << "[schedule]\nlong_bond_keep_crystallites = 1\n";  // a switch, not a number
  EXPECT_THROW(read_crn_deck(file, o, m), InputError);
  std::remove(file.c_str());
}
