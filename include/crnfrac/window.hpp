#pragma once
// The moving window of a fracture run (docs/window.md): a periodic strip whose seam (the x where
// its periodic bonds are open, a free left and right end) moves along with the crack. When the tip
// is within `ahead` of the right end, the slab [seam, seam + slab) at the left end, far behind the
// tip, is recycled as the periodic image at the right end: its atoms take the fresh pre-strained
// state plus one box length, at rest, their bonds are restored intact and the bonds across the new
// seam are opened. The last slab at the right end is a buffer held in the fresh state (frozen like
// the grips): the right end is not a free surface, which would contract along x and leave a gap
// the next slab could not be bonded across; a shift releases the buffer, at rest in the state
// the strip would have there, and the recycled slab becomes the new buffer. Atoms keep their indices and the bond list never changes (only broken flags do),
// so the decomposition and the frames stay as they are. Measurements use the unwrapped x: an atom
// of generation g (recycled g times) sits at reference x + g Lx.
#include <mpi.h>

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "crnfrac/integrator.hpp"

namespace crnfrac {

// What a bond held while it was live in one generation, kept when the shift that ended it retired it.
struct RetiredBond {
  std::int32_t bond = 0;
  std::int32_t generation = 0;  // of the bond's first atom in that lifetime
  std::int64_t break_step = -1;  // -1: intact
};

// Everything a restart needs beyond the GlobalState (written into the checkpoints).
struct WindowState {
  std::int64_t shifts = 0;
  double exchanged_energy = 0.0;  // total energy taken out by the shifts (removed slab minus fresh slab)
  double exchanged_momentum_x = 0.0, exchanged_momentum_y = 0.0;
  std::vector<RetiredBond> retired;
};

struct WindowGeometry {
  double ahead = 0.0;  // shift when the tip is this close to the right end
  double slab = 0.0;   // length recycled per shift
  double end = 0.0;    // unwrapped x of the right end when shifting stops; end - slab: length of the virtual strip
};

// The crack history of a window run laid out as one long fixed strip: every generation of every
// atom in its unstrained reference place, each bond's lifetimes as separate bonds. The buffer at
// the end, held in the fresh state, is left out: the strip ends where it starts.
struct UnrolledHistory {
  Network reference;
  std::vector<double> break_time;  // +inf: intact
  std::vector<std::uint8_t> seed;
};

// A window run starts from wrapped_into_box(sample) (strip.hpp), every bond kept; the seam bonds at
// x = 0 are opened by broken flags.
// One flag per bond of such a strip: 1 for the bonds across x = 0, the seam at the start.
std::vector<std::uint8_t> seam_bonds(const Network& strip);

class MovingWindow {
public:
  // `strip` from wrapped_into_box(sample); `fresh` the state recycled material takes (the uniformly strained
  // strip: affine, or relaxed periodic without a seam). Until set_start, the start is `fresh`.
  MovingWindow(const Network& strip, std::span<const Vec2> fresh, const WindowGeometry& geometry, WindowState state = {});
  void set_start(std::span<const Vec2> start);  // the run's t = 0 positions (the buffer's in the fresh state)

  // One flag per atom: the grips and the buffer, which the Dynamics holds still.
  std::span<const std::uint8_t> frozen() const { return frozen_; }
  // One flag per bond: 1 for the bonds across the current seam.
  std::vector<std::uint8_t> open_bonds() const;
  // The positions the Dynamics is built on (they fix the periodic images and the bond midpoints
  // the tip is measured at): start + g Lx for generation 0, fresh + g Lx after; a pure function
  // of the shift count.
  const Network& reference() const { return reference_; }
  double tip_origin() const;  // the Dynamics' tip wrap origin: just left of the seam
  double seam() const { return static_cast<double>(state_.shifts) * geometry_.slab; }
  const WindowState& state() const { return state_; }

  // Collective, between steps: shifts once if the tip (observed now) calls for it and material is
  // left to add; `dyn` is then rebuilt on the same partition. True if it shifted.
  bool apply(std::unique_ptr<Dynamics>& dyn, const std::vector<Angle>& angles, const StripPartition& partition,
             DynamicsParams params, MPI_Comm comm);
  // The Dynamics' observables made continuous across the shifts: broken bonds without the open
  // seam and with the retired breaks, the exchanged energy in the total.
  Observables observe(Dynamics& dyn) const;
  // The whole run as one fixed strip; `final` is the gathered state at the end.
  UnrolledHistory unrolled(const GlobalState& final, std::span<const std::uint8_t> seed, double dt) const;

private:
  void shift(GlobalState& g);
  std::vector<std::int32_t> generations(std::int64_t shifts) const;
  bool live(std::span<const std::int32_t> gen, std::size_t b) const;
  void place_reference();

  Network strip_;                 // unstrained reference, x in [0, Lx)
  std::vector<Vec2> start_, fresh_;
  std::vector<std::int8_t> image_;  // per bond: the generation step from its first to its second atom
  WindowGeometry geometry_;
  WindowState state_;
  std::vector<std::int32_t> gen_;
  Network reference_;
  std::vector<std::uint8_t> frozen_;  // (its size never changes: the Dynamics and the balancer hold a span)
};

}  // namespace crnfrac
