#include "crnfrac/crn_tiling.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <stdexcept>

namespace crnfrac {

namespace {

// 1 tile if the axis is too short for two, else the largest even count of tiles >= side long.
int tiles_along(double length, double side) {
  const auto pairs = static_cast<int>(std::floor(length / (2.0 * side)));
  return pairs < 1 ? 1 : 2 * pairs;
}

// Distance-free zone test along one axis: tile k of n spans [origin + k s, origin + (k+1) s).
bool within(double x, double origin, int k, int n, double s, double length, double margin) {
  if (n == 1) return true;
  const double d = wrap(x - origin - k * s, length);
  return d < s + margin || d >= length - margin;
}

}  // namespace

std::uint64_t tile_stream_seed(std::uint64_t seed, std::int64_t sweep, int tile) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(sweep), static_cast<std::uint32_t>(static_cast<std::uint64_t>(sweep) >> 32),
                    static_cast<std::uint32_t>(tile + 1)};
  std::array<std::uint32_t, 2> out{};
  seq.generate(out.begin(), out.end());
  return (static_cast<std::uint64_t>(out[0]) << 32) | out[1];
}

TileGrid::TileGrid(const Box& box, double margin, double guard, std::uint64_t seed, std::int64_t sweep)
    : box_(box), margin_(margin) {
  if (box.tilt != 0.0 || !box.periodic[0] || !box.periodic[1])
    throw std::invalid_argument("TileGrid: needs an untilted torus");
  const double side = 2.0 * margin + guard;
  nx_ = tiles_along(box.length.x, side);
  ny_ = tiles_along(box.length.y, side);
  sx_ = box.length.x / nx_;
  sy_ = box.length.y / ny_;
  // The origin of the grid (tile 0's corner) moves by a random fraction of a tile every sweep,
  // so no tile edge stays where it was (tile -1: the grid's own stream).
  std::mt19937_64 rng(tile_stream_seed(seed, sweep, -1));
  origin_ = {sx_ * static_cast<double>(rng() >> 11) * 0x1.0p-53, sy_ * static_cast<double>(rng() >> 11) * 0x1.0p-53};
}

int TileGrid::tile_of(Vec2 p) const {
  const int ix = std::min(nx_ - 1, static_cast<int>(wrap(p.x - origin_.x, box_.length.x) / sx_));
  const int iy = std::min(ny_ - 1, static_cast<int>(wrap(p.y - origin_.y, box_.length.y) / sy_));
  return ix + nx_ * iy;
}

bool TileGrid::in_zone(int tile, Vec2 p) const {
  return within(p.x, origin_.x, tile % nx_, nx_, sx_, box_.length.x, margin_) &&
         within(p.y, origin_.y, tile / nx_, ny_, sy_, box_.length.y, margin_);
}

std::vector<std::vector<std::int32_t>> TileGrid::members(const std::vector<Vec2>& positions) const {
  std::vector<std::vector<std::int32_t>> out(count());
  for (std::size_t i = 0; i < positions.size(); ++i) out[tile_of(positions[i])].push_back(static_cast<std::int32_t>(i));
  return out;
}

namespace {

template <typename T>
void put(std::vector<char>& out, const T& value) {
  const auto* bytes = reinterpret_cast<const char*>(&value);
  out.insert(out.end(), bytes, bytes + sizeof(T));
}
template <typename T>
T take(const char*& in) {
  T value;
  std::memcpy(&value, in, sizeof(T));
  in += sizeof(T);
  return value;
}

}  // namespace

std::vector<TileChanges> share_tile_changes(MPI_Comm comm, const std::vector<TileChanges>& mine) {
  std::vector<char> bytes;
  for (const TileChanges& c : mine) {
    put(bytes, c.tile);
    put(bytes, static_cast<std::uint64_t>(c.tally.size()));
    for (std::int64_t v : c.tally) put(bytes, v);
    put(bytes, static_cast<std::uint64_t>(c.switches.size()));
    for (const Switch& s : c.switches) {
      for (std::int32_t atom : {s.a, s.b, s.c, s.d}) put(bytes, atom);
      put(bytes, static_cast<std::int32_t>(s.left));
    }
    put(bytes, static_cast<std::uint64_t>(c.moved.size()));
    for (const auto& [atom, p] : c.moved) {
      put(bytes, atom);
      put(bytes, p);
    }
  }
  int ranks = 1;
  MPI_Comm_size(comm, &ranks);
  const int size = static_cast<int>(bytes.size());
  std::vector<int> sizes(ranks), offsets(ranks, 0);
  MPI_Allgather(&size, 1, MPI_INT, sizes.data(), 1, MPI_INT, comm);
  for (int r = 1; r < ranks; ++r) offsets[r] = offsets[r - 1] + sizes[r - 1];
  std::vector<char> all(static_cast<std::size_t>(offsets.back() + sizes.back()));
  MPI_Allgatherv(bytes.data(), size, MPI_CHAR, all.data(), sizes.data(), offsets.data(), MPI_CHAR, comm);

  std::vector<TileChanges> out;
  for (const char *in = all.data(), *end = all.data() + all.size(); in < end;) {
    TileChanges& c = out.emplace_back();
    c.tile = take<int>(in);
    c.tally.resize(take<std::uint64_t>(in));
    for (std::int64_t& v : c.tally) v = take<std::int64_t>(in);
    c.switches.resize(take<std::uint64_t>(in));
    for (Switch& s : c.switches) {
      s.a = take<std::int32_t>(in);
      s.b = take<std::int32_t>(in);
      s.c = take<std::int32_t>(in);
      s.d = take<std::int32_t>(in);
      s.left = take<std::int32_t>(in) != 0;
    }
    c.moved.resize(take<std::uint64_t>(in));
    for (auto& [atom, p] : c.moved) {
      atom = take<std::int32_t>(in);
      p = take<Vec2>(in);
    }
  }
  std::sort(out.begin(), out.end(), [](const TileChanges& x, const TileChanges& y) { return x.tile < y.tile; });
  return out;
}

}  // namespace crnfrac
