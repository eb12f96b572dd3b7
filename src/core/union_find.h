#pragma once
// Disjoint sets with path halving. The smaller root always wins a union, so the final partition and
// its representatives do not depend on the order of the unions (determinism across thread counts).
#include <algorithm>
#include <numeric>
#include <vector>

namespace pf {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(int a, int b) {
    a = find(a), b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

}  // namespace pf
