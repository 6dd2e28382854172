#pragma once
// The fixed tiling of the CRN torus that parallel bond switching works on (docs/crn.md,
// Parallel generation): nx x ny equal tiles (each count 1 or even), coloured like a 2 x 2
// checkerboard. A tile's switches and relaxations may touch atoms only within its zone, the tile
// widened by `margin` on every side; same-coloured tiles are a whole tile apart and the tile side
// is more than twice the margin, so the zones of same-coloured tiles never share an atom and
// their work is independent. The grid depends only on the box, the margin, the seed and the
// sweep (a random origin per sweep moves the tile edges), never on the number of ranks.
#include <mpi.h>

#include <cstdint>
#include <vector>

#include "crnfrac/bond_switch.hpp"
#include "crnfrac/network.hpp"

namespace crnfrac {

class TileGrid {
public:
  // Tiles of side at least 2 margin + guard along each periodic axis of the (untilted) box.
  TileGrid(const Box& box, double margin, double guard, std::uint64_t seed, std::int64_t sweep);

  int count() const { return nx_ * ny_; }
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  int tile_of(Vec2 p) const;
  int colour(int tile) const { return (tile % nx_) % 2 + 2 * ((tile / nx_) % 2); }
  bool in_zone(int tile, Vec2 p) const;
  // Atoms of every tile by position, each list in increasing atom order.
  std::vector<std::vector<std::int32_t>> members(const std::vector<Vec2>& positions) const;

private:
  Box box_;
  int nx_ = 1, ny_ = 1;
  double sx_ = 0.0, sy_ = 0.0, margin_ = 0.0;
  Vec2 origin_{};
};

// What one tile's work in one colour phase changed, for the ranks that did not do it.
struct TileChanges {
  int tile = 0;
  std::vector<std::int64_t> tally;                      // counters, summed over the tiles in tile order
  std::vector<Switch> switches;                         // accepted, in the order they were applied
  std::vector<std::pair<std::int32_t, Vec2>> moved;     // final positions of the atoms that moved
};

// Collective over comm: every rank's changes (tiles assigned to it) reach every rank; returned
// in increasing tile order.
std::vector<TileChanges> share_tile_changes(MPI_Comm comm, const std::vector<TileChanges>& mine);

// Stream of random numbers for one tile in one sweep, seeded by (seed, sweep, tile) only.
std::uint64_t tile_stream_seed(std::uint64_t seed, std::int64_t sweep, int tile);

}  // namespace crnfrac
