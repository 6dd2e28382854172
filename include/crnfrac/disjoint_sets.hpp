#pragma once
// Union-find (disjoint sets) with path halving. The root of a set is its smallest member, so
// the result depends only on the partition, never on the order of the unions: the crack's
// linked damage, the resistor grid's islands and the crystallites of the ring analysis use it.
#include <cstddef>
#include <numeric>
#include <utility>
#include <vector>

namespace crnfrac {

template <typename Index>
class DisjointSets {
public:
  explicit DisjointSets(std::size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), Index{0}); }

  Index find(Index v) {
    while (parent_[v] != v) v = parent_[v] = parent_[parent_[v]];
    return v;
  }

  // Joins the sets of a and b. Returns {root, absorbed}: the smaller root, which the joined set
  // keeps, and the larger one, which it absorbed (equal when a and b were already one set).
  std::pair<Index, Index> unite(Index a, Index b) {
    a = find(a), b = find(b);
    if (a > b) std::swap(a, b);
    parent_[b] = a;
    return {a, b};
  }

private:
  std::vector<Index> parent_;
};

}  // namespace crnfrac
