#pragma once
// 2D Wooten-Winer-Weaire continuous random networks: Stone-Wales bond switching on a honeycomb
// torus with local relaxation, Metropolis acceptance and an annealing schedule (docs/crn.md,
// Algorithm). Sweeps over a fixed tiling (crn_tiling.hpp) whose same-coloured tiles switch
// independently, so ranks share the work and the network is bitwise the same at any rank count.
#include <cstdint>
#include <functional>
#include <string>
#include <utility>

#include <mpi.h>

#include "crnfrac/bond_switch.hpp"
#include "crnfrac/local_relax.hpp"
#include "crnfrac/model.hpp"
#include "crnfrac/network.hpp"
#include "crnfrac/relax.hpp"
#include "crnfrac/newton_relax.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac {

// Defaults = input/crn_default.toml (E_SW ~ 0.73 for k_r = k_theta = 1, a = 4).
struct CrnSchedule {
  double kT_randomise = 0.8;       // randomisation temperature
  double randomise_switches = 3.0; // accepted switches per atom at kT_randomise
  double randomise_attempt_limit = 100.0;  // attempts per atom after which randomisation stops anyway
  double kT_final = 0.3;           // last cooling temperature
  int cooling_stages = 1;          // geometric steps from kT_randomise (exclusive) to kT_final
  double stage_attempts = 0.05;    // attempted switches per atom per cooling stage
  double quench_attempts = 0.05;   // attempted switches per atom at T = 0
  // Targeted T = 0 pass after the quench: rounds over the bonds longer than long_bond_length x a,
  // longest first, trying the switches of each bond and of the 12 bonds within two bonds of it; a switch is
  // kept only if it lowers the energy and shortens the longest bond of its region. 0 rounds: off.
  int long_bond_rounds = 20;
  double long_bond_length = 1.06;
  // 1: the pass rejects switches that add 6-rings (keeps P6); 2: it tries those first, then any.
  int long_bond_keep_hexagons = 2;
  // true: the pass also refuses every switch that adds crystalline hexagons (6-rings whose
  // neighbours are all 6-rings) or crystallite rings (crystalline, or a 6-ring beside one), so it
  // cannot grow crystallites (docs/crn.md, Ring analysis).
  bool long_bond_keep_crystallites = true;
};

struct CrnOptions {
  int width = 160;   // atom levels across y of the starting honeycomb (zigzag, multiple of 4)
  int length = 272;  // atoms per level along x
  std::uint64_t seed = 1;
  SwitchRules rules{.min_ring = 5, .max_ring = 7};
  int local_radius = 5;           // free atoms: within this many bonds of the switched bond
  FireOptions local_fire{.force_tolerance = 1e-3, .max_steps = 2000};
  double sweep_attempts = 0.5;  // attempted switches per atom per sweep; each tile relaxes after its share
  FireOptions global_fire{.force_tolerance = 1e-5, .max_steps = 20000};  // tile and closing fixed-box relaxations
  double final_force_tolerance = 1e-8;  // closing relaxation with the box, to zero stress
  // Closing relaxation: FIRE (a fixed-box pass at global_fire, then with the box), or Newton with
  // the box from the Monte Carlo state (newton_relax.hpp); automatic: Newton above
  // kNewtonAboveAtoms atoms. Both stop at final_force_tolerance.
  Minimiser closing_minimiser = Minimiser::automatic;
  CrnSchedule schedule;
};

// Throws InputError naming the option for sizes, rules or schedules that cannot run.
void validate(const CrnOptions& options, const Model& model);

struct CrnRun {
  std::string checkpoint;            // file for periodic checkpoints; empty: none
  double checkpoint_seconds = 300.0; // wall time between checkpoints
  bool resume = false;               // continue from `checkpoint`
  double progress_seconds = 10.0;    // wall time between progress lines
  std::function<void(const std::string&)> progress;  // receives progress lines (rank 0); may be empty
  MPI_Comm comm = MPI_COMM_SELF;     // ranks that share the tiles (collective over it); rank 0 writes checkpoints
};

struct CrnResult {
  Network torus;         // relaxed with its box at zero stress
  Parameters figures;    // counters, for /parameters (no timings: the file must not depend on them)
  RelaxResult final_relax;  // of the closing relaxation
  double mc_seconds = 0.0, mc_cpu_seconds = 0.0;  // Monte Carlo part: wall and CPU time
  double tile_relax_cpu_seconds = 0.0;            // of which tile relaxations (this rank)
  double pass_seconds = 0.0, pass_cpu_seconds = 0.0;  // up to the end of the long-bond pass
  double seconds = 0.0, cpu_seconds = 0.0;        // including the final relaxation
};

// Runs the whole schedule: randomisation, cooling, T = 0 quench and the final relaxation.
CrnResult generate_crn(const CrnOptions& options, const Model& model, const CrnRun& run = {});

// One Monte Carlo attempt at temperature kT on `net` with the switch of bond
// atom -> neighbours(atom)[slot] and uniform variate u in (0, 1]; for tests and the generator.
struct SwitchAttempt {
  SwitchVerdict verdict = SwitchVerdict::ok;
  bool relaxed = false;      // passed the topology checks and was relaxed
  bool accepted = false;
  bool gave_up = false;      // early rejection during relaxation
  bool crossing = false;     // rejected as non-planar after relaxing
  double delta_energy = 0.0; // relaxed local energy change (when relaxed and not given up)
  bool lengthened = false;   // rejected: the region's longest bond did not get shorter (shortening only)
  bool more_hexagons = false;  // rejected before relaxing: the switch adds 6-rings (keeping hexagons only)
  bool more_crystallite = false;  // rejected before relaxing: it adds crystallite rings (long_bond_keep_crystallites)
  bool outside = false;      // rejected: the region reaches (or relaxed into) atoms outside the zone
  int steps = 0;
};

// metropolis: the WWW rule. shortening: T = 0, and the longest bond of the relaxed region must
// also be shorter than before (the targeted long-bond pass); keeping hexagons: and the switch
// must not add 6-rings.
enum class Acceptance { metropolis, shortening, shortening_keeping_hexagons };

class SwitchMonteCarlo {
public:
  SwitchMonteCarlo(SwitchNetwork& net, const Model& model, const CrnOptions& options);
  SwitchAttempt attempt(std::int32_t atom, int slot, bool left, double kT, double u,
                        Acceptance acceptance = Acceptance::metropolis);
  // FIRE on every atom at fixed box; returns the total energy.
  double relax_globally();
  // FIRE (global_fire) on `atoms` with the atoms their terms reach held fixed; returns the steps,
  // or -1 (nothing moved) if the region is not inside the zone.
  int relax_region(std::span<const std::int32_t> atoms);
  double energy();  // total energy of the current network
  // Switches and relaxations may read and move only atoms at positions where `zone` is true
  // (a tile's zone); an empty function: anywhere.
  void restrict_to(std::function<bool(Vec2)> zone) { zone_ = std::move(zone); }
  // The accepted switches and the atoms moved since the last call (for the other ranks).
  std::vector<Switch> take_switches() { return std::exchange(switches_, {}); }
  std::vector<std::int32_t> take_moved() { return std::exchange(moved_, {}); }

private:
  bool inside(std::span<const Vec2> x, std::size_t count) const;
  void collect_free(std::int32_t b, std::int32_t c);
  void collect_terms(LocalTerms& terms);
  std::int32_t local_id(LocalTerms& terms, std::int32_t atom);
  bool planar(const LocalTerms& terms, std::span<const Vec2> x) const;
  double longest_bond(const LocalTerms& terms, std::span<const Vec2> x) const;

  SwitchNetwork& net_;
  Model model_;
  CrnOptions options_;
  std::vector<std::int32_t> local_of_;  // global -> local id scratch, -1 outside the region
  std::vector<std::int32_t> free_;
  LocalTerms before_, after_;
  std::vector<Vec2> x_before_, x_after_;
  std::function<bool(Vec2)> zone_;
  std::vector<Switch> switches_;
  std::vector<std::int32_t> moved_;
};

// The fracture strip from a torus: removes the bonds crossing the horizontal line where the
// fewest bonds cross, shifts that line to the bottom (y from 0 up, contiguous), and marks the
// atoms that lost a bond there as Grip::bottom or Grip::top. Returns the number of bonds cut.
std::int64_t cut_to_strip(Network& net);

}  // namespace crnfrac

namespace crnfrac {

// Reads a TOML deck (sections lattice, run, switch, relax, schedule, model; docs/crn.md) over
// `options` and `model`. Unknown sections or keys and wrongly typed values throw InputError
// naming the file and listing the allowed keys.
void read_crn_deck(const std::string& path, CrnOptions& options, Model& model);

}  // namespace crnfrac
