#include "speclink/cloud/kd_tree.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "speclink/core/parallel.h"

namespace speclink {
namespace {

constexpr double kInfD = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<glm::dvec3> random_points(std::size_t n, double lo, double hi, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  std::vector<glm::dvec3> p(n);
  for (glm::dvec3& x : p) x = {u(rng), u(rng), u(rng)};
  return p;
}

// Integer grid: many exactly equal distances.
std::vector<glm::dvec3> grid_points(int side) {
  std::vector<glm::dvec3> p;
  for (int x = 0; x < side; ++x)
    for (int y = 0; y < side; ++y)
      for (int z = 0; z < side; ++z) p.push_back({x, y, z});
  return p;
}

// The reference: every point scored with the tree's own float distance, sorted by
// (dist2, index), those with dist2 <= float(r * r) kept, at most k.
std::vector<Neighbour> brute_force(const KdTree& tree, const glm::dvec3& q, std::size_t k,
                                   double r = kInfD, std::uint32_t exclude = kNoNeighbour) {
  const float r2 = static_cast<float>(r * r);
  std::vector<Neighbour> all;
  for (std::uint32_t i = 0; i < tree.size(); ++i) {
    const float d = tree.dist2(q, i);
    if (d <= r2 && i != exclude) all.push_back({i, d});
  }
  std::sort(all.begin(), all.end(), [](const Neighbour& a, const Neighbour& b) {
    return a.dist2 < b.dist2 || (a.dist2 == b.dist2 && a.index < b.index);
  });
  if (all.size() > k) all.resize(k);
  return all;
}

std::vector<Neighbour> row_of(const NeighbourTable& t, std::size_t row) {
  std::vector<Neighbour> v;
  for (std::size_t j = 0; j < t.count[row]; ++j)
    v.push_back({t.index[row * t.k + j], t.dist2[row * t.k + j]});
  return v;
}

std::vector<Neighbour> row_of(const NeighbourLists& t, std::size_t row) {
  std::vector<Neighbour> v;
  for (std::size_t j = t.offset[row]; j < t.offset[row + 1]; ++j)
    v.push_back({t.index[j], t.dist2[j]});
  return v;
}

// Queries inside, on and around the cloud, including the points themselves.
std::vector<glm::dvec3> queries_for(const std::vector<glm::dvec3>& points, double lo, double hi,
                                    std::uint32_t seed) {
  std::vector<glm::dvec3> q = random_points(150, lo - 0.3 * (hi - lo), hi + 0.3 * (hi - lo), seed);
  for (std::size_t i = 0; i < points.size(); i += std::max<std::size_t>(1, points.size() / 50))
    q.push_back(points[i]);
  return q;
}

TEST(KdTree, EmptyTree) {
  for (const KdTree& tree : {KdTree(), KdTree(std::span<const glm::dvec3>())}) {
    EXPECT_EQ(tree.size(), 0u);
    EXPECT_TRUE(tree.empty());
    std::vector<Neighbour> out{{1, 2.0f}};
    tree.knn({0, 0, 0}, 5, out);
    EXPECT_TRUE(out.empty());
    out.push_back({1, 2.0f});
    tree.radius({0, 0, 0}, 1e9, out);
    EXPECT_TRUE(out.empty());
    tree.hybrid({0, 0, 0}, 5, 1e9, out);
    EXPECT_TRUE(out.empty());
    EXPECT_TRUE(std::isnan(tree.dist2({0, 0, 0}, 0)));

    const std::vector<glm::dvec3> queries = {{0, 0, 0}, {1, 2, 3}};
    NeighbourTable table;
    tree.knn_batch(queries, 4, table);
    EXPECT_EQ(table.rows(), 2u);
    EXPECT_EQ(table.count, (std::vector<std::uint32_t>{0, 0}));
    tree.knn_self(4, SelfMatch::kExclude, table);
    EXPECT_EQ(table.rows(), 0u);
    NeighbourLists lists;
    tree.radius_batch(queries, 1.0, lists);
    EXPECT_EQ(lists.rows(), 2u);
    EXPECT_EQ(lists.count(1), 0u);
    tree.radius_self(1.0, SelfMatch::kInclude, lists);
    EXPECT_EQ(lists.rows(), 0u);
  }
}

TEST(KdTree, OnePoint) {
  const std::vector<glm::dvec3> points = {{1.5, -2.0, 3.0}};
  const KdTree tree(points);
  EXPECT_EQ(tree.size(), 1u);
  EXPECT_EQ(tree.centre(), points[0]);
  std::vector<Neighbour> out;
  tree.knn({1.5, -2.0, 4.0}, 3, out);
  EXPECT_EQ(out, (std::vector<Neighbour>{{0, 1.0f}}));
  tree.radius({1.5, -2.0, 4.0}, 0.999, out);
  EXPECT_TRUE(out.empty());
  tree.radius({1.5, -2.0, 4.0}, 1.0, out);  // the radius is inclusive
  EXPECT_EQ(out, (std::vector<Neighbour>{{0, 1.0f}}));
  tree.hybrid({1.5, -2.0, 4.0}, 1, 2.0, out);
  EXPECT_EQ(out, (std::vector<Neighbour>{{0, 1.0f}}));

  NeighbourTable table;
  tree.knn_self(2, SelfMatch::kInclude, table);
  EXPECT_EQ(table.k, 1u);
  EXPECT_EQ(row_of(table, 0), (std::vector<Neighbour>{{0, 0.0f}}));
  tree.knn_self(2, SelfMatch::kExclude, table);
  EXPECT_EQ(table.rows(), 1u);
  EXPECT_EQ(table.k, 0u);
  EXPECT_EQ(table.count[0], 0u);
  NeighbourLists lists;
  tree.radius_self(10.0, SelfMatch::kExclude, lists);
  EXPECT_EQ(lists.rows(), 1u);
  EXPECT_EQ(lists.count(0), 0u);
}

TEST(KdTree, KnnMatchesBruteForce) {
  const auto points = random_points(3000, -5.0, 5.0, 1);
  const KdTree tree(points);
  std::vector<Neighbour> out;
  for (const glm::dvec3& q : queries_for(points, -5.0, 5.0, 2)) {
    for (int k : {1, 2, 7, 16, 64}) {
      tree.knn(q, k, out);
      ASSERT_EQ(out, brute_force(tree, q, k)) << "k=" << k;
    }
  }
}

TEST(KdTree, RadiusAndHybridMatchBruteForce) {
  const auto points = random_points(3000, 0.0, 10.0, 3);
  const KdTree tree(points);
  std::vector<Neighbour> out;
  for (const glm::dvec3& q : queries_for(points, 0.0, 10.0, 4)) {
    for (double r : {0.0, 0.3, 1.0, 2.5, 30.0}) {
      tree.radius(q, r, out);
      ASSERT_EQ(out, brute_force(tree, q, points.size(), r)) << "r=" << r;
      std::vector<Neighbour> any;
      tree.radius_unordered(q, r, any);  // the same points, in any order
      std::sort(any.begin(), any.end(), [](const Neighbour& a, const Neighbour& b) {
        return a.dist2 < b.dist2 || (a.dist2 == b.dist2 && a.index < b.index);
      });
      ASSERT_EQ(any, out) << "r=" << r;
      for (int k : {1, 10, 50}) {
        tree.hybrid(q, k, r, out);
        ASSERT_EQ(out, brute_force(tree, q, k, r)) << "k=" << k << " r=" << r;
      }
    }
  }
}

TEST(KdTree, DistancesAreWorldSquaredDistances) {
  const auto points = random_points(500, 100.0, 120.0, 5);
  const KdTree tree(points);
  std::vector<Neighbour> out;
  const glm::dvec3 q(110.3, 107.0, 115.5);
  tree.knn(q, 20, out);
  ASSERT_EQ(out.size(), 20u);
  for (const Neighbour& n : out) {
    const glm::dvec3 d = points[n.index] - q;
    const double exact = d.x * d.x + d.y * d.y + d.z * d.z;
    EXPECT_NEAR(n.dist2, exact, 1e-5 * exact + 1e-9);
  }
}

TEST(KdTree, TiesBrokenByIndex) {
  const auto points = grid_points(9);  // 729 points, exact float distances
  for (int leaf : {1, 3, 10, 50}) {
    const KdTree tree(points, leaf);
    std::vector<Neighbour> out;
    for (const glm::dvec3& q : std::vector<glm::dvec3>{
             {4, 4, 4}, {4.5, 4.5, 4.5}, {0, 0, 0}, {4.5, 4, 4}, {8.5, 8.5, 0}, {-3, 4, 4}}) {
      for (int k : {1, 6, 7, 8, 19, 27, 100}) {
        tree.knn(q, k, out);
        ASSERT_EQ(out, brute_force(tree, q, k)) << "leaf=" << leaf << " k=" << k;
      }
      for (double r : {1.0, std::sqrt(2.0), 2.0}) {
        tree.radius(q, r, out);
        ASSERT_EQ(out, brute_force(tree, q, points.size(), r));
        tree.hybrid(q, 5, r, out);
        ASSERT_EQ(out, brute_force(tree, q, 5, r));
      }
    }
  }
  // An inner grid point, then its 6 face neighbours in index order.
  const KdTree tree(points);
  std::vector<Neighbour> out;
  tree.knn({4, 4, 4}, 7, out);
  ASSERT_EQ(out.size(), 7u);
  EXPECT_EQ(out[0], (Neighbour{4 * 81 + 4 * 9 + 4, 0.0f}));
  const std::uint32_t faces[] = {283, 355, 363, 365, 373, 445};  // x*81 + y*9 + z
  for (int j = 1; j < 7; ++j) EXPECT_EQ(out[j], (Neighbour{faces[j - 1], 1.0f}));
}

TEST(KdTree, DuplicatePoints) {
  std::vector<glm::dvec3> points(600, glm::dvec3(1.0, 2.0, 3.0));
  const auto extra = random_points(200, 0.0, 4.0, 6);
  // 300 duplicates, 200 others, 300 duplicates.
  points.insert(points.begin() + 300, extra.begin(), extra.end());
  const KdTree tree(points, 4);
  std::vector<Neighbour> out;
  tree.knn({1.0, 2.0, 3.0}, 10, out);
  ASSERT_EQ(out.size(), 10u);
  for (std::uint32_t j = 0; j < 10; ++j) EXPECT_EQ(out[j], (Neighbour{j, 0.0f}));
  tree.radius({1.0, 2.0, 3.0}, 0.0, out);
  EXPECT_EQ(out.size(), 600u);
  EXPECT_EQ(out, brute_force(tree, {1.0, 2.0, 3.0}, points.size(), 0.0));
  tree.knn({1.0, 2.0, 3.0}, 700, out);
  EXPECT_EQ(out, brute_force(tree, {1.0, 2.0, 3.0}, 700));
  for (const glm::dvec3& q : queries_for(points, 0.0, 4.0, 7)) {
    tree.knn(q, 650, out);
    ASSERT_EQ(out, brute_force(tree, q, 650));
  }

  NeighbourTable table;
  tree.knn_self(5, SelfMatch::kExclude, table);
  EXPECT_EQ(row_of(table, 0), (std::vector<Neighbour>{{1, 0}, {2, 0}, {3, 0}, {4, 0}, {5, 0}}));
  EXPECT_EQ(row_of(table, 2), (std::vector<Neighbour>{{0, 0}, {1, 0}, {3, 0}, {4, 0}, {5, 0}}));
  for (std::uint32_t i = 0; i < points.size(); ++i)
    ASSERT_EQ(row_of(table, i), brute_force(tree, points[i], 5, kInfD, i)) << i;

  // All points identical.
  const std::vector<glm::dvec3> same(100, glm::dvec3(-7.0));
  const KdTree flat(same, 1);
  flat.knn(glm::dvec3(-7.0), 3, out);
  EXPECT_EQ(out, (std::vector<Neighbour>{{0, 0}, {1, 0}, {2, 0}}));
  flat.knn(glm::dvec3(0.0), 200, out);
  EXPECT_EQ(out.size(), 100u);
  EXPECT_EQ(out, brute_force(flat, glm::dvec3(0.0), 200));
}

// Copies of grid points in shuffled order: groups of coincident points whose indices interleave,
// tied with other groups at equal distances, against brute force for every query type.
TEST(KdTree, CopiesTiedAcrossGroupsMatchBruteForce) {
  std::mt19937 rng(21);
  std::vector<glm::dvec3> points;
  for (const glm::dvec3& p : grid_points(6))
    for (int c = 0, copies = 1 + int(rng() % 4); c < copies; ++c) points.push_back(p);
  for (int c = 0; c < 200; ++c) points.push_back({2, 3, 1});  // one heavy group
  std::shuffle(points.begin(), points.end(), rng);
  std::vector<glm::dvec3> queries = {
      {2, 3, 1}, {2.5, 2.5, 2.5}, {0, 0, 0}, {2.5, 3, 1}, {-1, 2, 2}};
  for (std::size_t i = 0; i < points.size(); i += 37) queries.push_back(points[i]);
  for (int leaf : {1, 4, 32}) {
    const KdTree tree(points, leaf);
    std::vector<Neighbour> out;
    for (const glm::dvec3& q : queries) {
      for (int k : {1, 2, 5, 13, 40, 250, 2000}) {
        tree.knn(q, k, out);
        ASSERT_EQ(out, brute_force(tree, q, std::size_t(k))) << "leaf " << leaf << " k " << k;
        tree.hybrid(q, k, 1.5, out);
        ASSERT_EQ(out, brute_force(tree, q, std::size_t(k), 1.5)) << "leaf " << leaf;
      }
      for (double r : {0.0, 1.0, std::sqrt(2.0)}) {
        tree.radius(q, r, out);
        ASSERT_EQ(out, brute_force(tree, q, points.size(), r));
      }
    }
    NeighbourTable table;
    NeighbourLists lists;
    for (int k : {1, 3, 9}) {
      tree.knn_self(k, SelfMatch::kExclude, table);
      for (std::uint32_t i = 0; i < points.size(); ++i)
        ASSERT_EQ(row_of(table, i), brute_force(tree, points[i], std::size_t(k), kInfD, i)) << i;
      tree.knn_self(k, SelfMatch::kInclude, table);
      for (std::uint32_t i = 0; i < points.size(); i += 7)
        ASSERT_EQ(row_of(table, i), brute_force(tree, points[i], std::size_t(k))) << i;
    }
    tree.radius_self(1.0, SelfMatch::kExclude, lists);
    for (std::uint32_t i = 0; i < points.size(); i += 5)
      ASSERT_EQ(row_of(lists, i), brute_force(tree, points[i], points.size(), 1.0, i)) << i;
  }
  // A point alone at its position, excluded: its own group gives nothing.
  std::vector<glm::dvec3> pair = {{0, 0, 0}, {0, 0, 0}, {1, 0, 0}};
  const KdTree small(pair);
  NeighbourTable table;
  small.knn_self(2, SelfMatch::kExclude, table);
  EXPECT_EQ(row_of(table, 2), (std::vector<Neighbour>{{0, 1.0f}, {1, 1.0f}}));
  EXPECT_EQ(row_of(table, 1), (std::vector<Neighbour>{{0, 0.0f}, {2, 1.0f}}));
  // -0 and +0 are one position.
  const KdTree zeros(std::vector<glm::dvec3>{{0, 0, 0}, {-0.0, 0, -0.0}, {0, 1, 0}});
  std::vector<Neighbour> out;
  zeros.knn({0, 0, 0}, 3, out);
  EXPECT_EQ(out, (std::vector<Neighbour>{{0, 0.0f}, {1, 0.0f}, {2, 1.0f}}));
}

TEST(KdTree, KLargerThanSize) {
  const auto points = random_points(7, 0.0, 1.0, 8);
  const KdTree tree(points);
  std::vector<Neighbour> out;
  tree.knn({0.5, 0.5, 0.5}, 20, out);
  EXPECT_EQ(out.size(), 7u);
  EXPECT_EQ(out, brute_force(tree, {0.5, 0.5, 0.5}, 20));
  tree.knn({0.5, 0.5, 0.5}, std::numeric_limits<int>::max(), out);
  EXPECT_EQ(out.size(), 7u);
  NeighbourTable table;
  tree.knn_self(20, SelfMatch::kInclude, table);
  EXPECT_EQ(table.k, 7u);
  EXPECT_EQ(table.index.size(), 49u);
  tree.knn_self(20, SelfMatch::kExclude, table);
  EXPECT_EQ(table.k, 6u);
  for (std::uint32_t i = 0; i < 7; ++i)
    EXPECT_EQ(row_of(table, i), brute_force(tree, points[i], 20, kInfD, i));
}

TEST(KdTree, InvalidQueriesGiveNothing) {
  const auto points = random_points(100, 0.0, 1.0, 9);
  const KdTree tree(points);
  std::vector<Neighbour> out;
  const glm::dvec3 q(0.5);
  const glm::dvec3 bad_queries[] = {{kNaN, 0, 0}, {0, kInfD, 0}, {0, 0, -kInfD}, {1e300, 0, 0}};
  for (const glm::dvec3& bad : bad_queries) {
    out.assign(3, {});
    tree.knn(bad, 5, out);
    EXPECT_TRUE(out.empty());
    out.assign(3, {});
    tree.radius(bad, 1.0, out);
    EXPECT_TRUE(out.empty());
    out.assign(3, {});
    tree.hybrid(bad, 5, 1.0, out);
    EXPECT_TRUE(out.empty());
  }
  for (int k : {0, -1, std::numeric_limits<int>::min()}) {
    out.assign(3, {});
    tree.knn(q, k, out);
    EXPECT_TRUE(out.empty());
    tree.hybrid(q, k, 1.0, out);
    EXPECT_TRUE(out.empty());
  }
  for (double r : {-1.0, -kInfD, kNaN}) {
    out.assign(3, {});
    tree.radius(q, r, out);
    EXPECT_TRUE(out.empty());
    tree.hybrid(q, 5, r, out);
    EXPECT_TRUE(out.empty());
  }
  tree.radius(q, kInfD, out);  // an infinite radius takes everything
  EXPECT_EQ(out.size(), 100u);

  // Batches: invalid rows are empty, valid rows are answered.
  const std::vector<glm::dvec3> queries = {q, {kNaN, 0, 0}, q};
  NeighbourTable table;
  tree.knn_batch(queries, 4, table);
  EXPECT_EQ(table.count, (std::vector<std::uint32_t>{4, 0, 4}));
  EXPECT_EQ(table.index[4], kNoNeighbour);
  EXPECT_TRUE(std::isinf(table.dist2[4]));
  tree.knn_batch(queries, -3, table);
  EXPECT_EQ(table.count, (std::vector<std::uint32_t>{0, 0, 0}));
  tree.hybrid_batch(queries, 4, kNaN, table);
  EXPECT_EQ(table.count, (std::vector<std::uint32_t>{0, 0, 0}));
  NeighbourLists lists;
  tree.radius_batch(queries, 0.2, lists);
  EXPECT_EQ(lists.count(1), 0u);
  EXPECT_EQ(lists.count(0), lists.count(2));
  tree.radius_batch(queries, -0.2, lists);
  EXPECT_EQ(lists.offset, (std::vector<std::size_t>{0, 0, 0, 0}));
}

TEST(KdTree, ConstructorRejectsBadInput) {
  std::vector<glm::dvec3> points = random_points(10, 0.0, 1.0, 10);
  EXPECT_THROW(KdTree(points, 0), std::invalid_argument);
  points[4].y = kNaN;
  EXPECT_THROW(KdTree{points}, std::invalid_argument);
  points[4].y = kInfD;
  EXPECT_THROW(KdTree{points}, std::invalid_argument);
  points[4].y = 1e300;  // finite, but its offset from the centre overflows float
  points[5].y = -1e300;
  EXPECT_THROW(KdTree{points}, std::invalid_argument);
}

// Float squared distances hold spans of 1e-15 .. 1e18: beyond, they overflow (a cloud 1e20 wide
// lost a third of its neighbourhoods) or flush to 0 between neighbours (1e-30 wide: every
// neighbour at distance 0). Refused with the span named; within the range the neighbours are the
// same as at unit scale; coincident points (span 0) are a tree too.
TEST(KdTree, SpansBeyondFloatDistancesAreRefused) {
  const std::vector<glm::dvec3> unit = random_points(500, 0.0, 1.0, 12);
  auto scaled = [&](double s) {
    std::vector<glm::dvec3> p = unit;
    for (glm::dvec3& x : p) x *= s;
    return p;
  };
  for (const double s : {1e20, 1e-30}) {
    SCOPED_TRACE(s);
    try {
      KdTree t(scaled(s));
      ADD_FAILURE() << "accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("its float distances need a span within 1e-15 .. 1e+18"),
                std::string::npos)
          << e.what();
    }
  }
  std::vector<Neighbour> want, got;
  KdTree(unit).knn(unit[7], 12, want);
  for (const double s : {1e17, 1e-14}) {
    SCOPED_TRACE(s);
    const std::vector<glm::dvec3> p = scaled(s);
    KdTree(p).knn(p[7], 12, got);
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].index, want[i].index);
  }
  EXPECT_EQ(KdTree(std::vector<glm::dvec3>(5, glm::dvec3(1.0, 2.0, 3.0))).size(), 5u);
}

TEST(KdTree, FarFromOriginSameAsAtOrigin) {
  // Dyadic coordinates, so that the offset points and their centre are exact in double: the
  // stored float offsets, and hence all results, must be identical.
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> u(0, 1 << 14);
  std::vector<glm::dvec3> near, far;
  const glm::dvec3 offset(1e6, -2.5e6, 4e5);
  for (int i = 0; i < 4000; ++i) {
    near.push_back(glm::dvec3(u(rng), u(rng), u(rng)) * 0x1p-10);  // [0, 16], 1/1024 steps
    far.push_back(near.back() + offset);
  }
  const KdTree a(near), b(far);
  std::vector<Neighbour> out_a, out_b;
  for (const glm::dvec3& q : queries_for(near, 0.0, 16.0, 12)) {
    a.knn(q, 16, out_a);
    b.knn(q + offset, 16, out_b);
    ASSERT_EQ(out_a, out_b);
    a.radius(q, 0.7, out_a);
    b.radius(q + offset, 0.7, out_b);
    ASSERT_EQ(out_a, out_b);
  }

  // Points 1 mm apart at 1e6 (float spacing there is 6 cm): still told apart, world distances.
  std::vector<glm::dvec3> fine;
  for (int i = 0; i < 1000; ++i)
    fine.push_back(glm::dvec3(1e6 + 1e-3 * i, 3e6, 2e5 + 1e-3 * (i % 7)));
  const KdTree c(fine);
  for (int i : {0, 1, 500, 998, 999}) {
    c.knn(fine[i], 3, out_a);
    ASSERT_EQ(out_a.size(), 3u);
    EXPECT_EQ(out_a[0].index, std::uint32_t(i));
    for (const Neighbour& n : out_a) {
      const glm::dvec3 d = fine[n.index] - fine[i];
      EXPECT_NEAR(n.dist2, glm::dot(d, d), 1e-9);
    }
    EXPECT_EQ(out_a, brute_force(c, fine[i], 3));
  }
}

TEST(KdTree, BatchMatchesSingleQueries) {
  const auto points = random_points(5000, -1.0, 1.0, 13);
  const KdTree tree(points, 7);
  auto queries = queries_for(points, -1.0, 1.0, 14);
  const auto more = random_points(700, -1.2, 1.2, 15);
  queries.insert(queries.end(), more.begin(), more.end());  // > several parallel blocks
  for (std::size_t i = 5; i < queries.size(); i += 97) queries[i].y = kNaN;  // invalid rows
  std::vector<Neighbour> single;

  NeighbourTable table;
  tree.knn_batch(queries, 12, table);
  ASSERT_EQ(table.rows(), queries.size());
  EXPECT_EQ(table.k, 12u);
  for (std::size_t i = 0; i < queries.size(); ++i) {
    tree.knn(queries[i], 12, single);
    ASSERT_EQ(row_of(table, i), single) << i;
    ASSERT_EQ(table.indices(i).size(), single.size());
    for (std::size_t j = 0; j < single.size(); ++j) {
      ASSERT_EQ(table.indices(i)[j], single[j].index);
      ASSERT_EQ(table.dist2s(i)[j], single[j].dist2);
    }
  }
  tree.hybrid_batch(queries, 12, 0.1, table);
  for (std::size_t i = 0; i < queries.size(); ++i) {
    tree.hybrid(queries[i], 12, 0.1, single);
    ASSERT_EQ(row_of(table, i), single) << i;
    for (std::size_t j = table.count[i]; j < table.k; ++j)
      ASSERT_EQ(table.index[i * table.k + j], kNoNeighbour);
  }
  NeighbourLists lists;
  tree.radius_batch(queries, 0.12, lists);
  ASSERT_EQ(lists.rows(), queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) {
    tree.radius(queries[i], 0.12, single);
    ASSERT_EQ(row_of(lists, i), single) << i;
  }

  tree.knn_self(9, SelfMatch::kInclude, table);
  ASSERT_EQ(table.rows(), points.size());
  for (std::uint32_t i = 0; i < points.size(); ++i) {
    tree.knn(points[i], 9, single);
    ASSERT_EQ(row_of(table, i), single) << i;
  }
  const NeighbourTable excluded = knn_all(tree, 8);
  tree.hybrid_self(8, 0.09, SelfMatch::kExclude, table);
  tree.radius_self(0.09, SelfMatch::kExclude, lists);
  for (std::uint32_t i = 0; i < points.size(); ++i) {
    ASSERT_EQ(row_of(excluded, i), brute_force(tree, points[i], 8, kInfD, i)) << i;
    ASSERT_EQ(row_of(table, i), brute_force(tree, points[i], 8, 0.09, i)) << i;
    ASSERT_EQ(row_of(lists, i), brute_force(tree, points[i], points.size(), 0.09, i)) << i;
  }

  // Buffers are reused: a smaller batch into the same table.
  const std::size_t capacity = table.index.capacity();
  tree.knn_batch(std::span(queries).first(10), 8, table);
  EXPECT_EQ(table.rows(), 10u);
  EXPECT_EQ(table.index.capacity(), capacity);
}

TEST(KdTree, ThreadCountDoesNotChangeResults) {
  const auto points = random_points(20000, 0.0, 1.0, 16);
  const auto queries = random_points(3000, -0.1, 1.1, 17);
  const KdTree tree(points);
  NeighbourTable knn1, knn2, hyb1, hyb2;
  NeighbourLists rad1, rad2, qrad1, qrad2;
  {
    ThreadLimit limit(1);
    EXPECT_EQ(max_threads(), 1);
    tree.knn_self(16, SelfMatch::kExclude, knn1);
    tree.hybrid_batch(queries, 10, 0.03, hyb1);
    tree.radius_self(0.02, SelfMatch::kInclude, rad1);
    tree.radius_batch(queries, 0.025, qrad1);
  }
  {
    ThreadLimit limit(2);
    tree.knn_self(16, SelfMatch::kExclude, knn2);
    tree.hybrid_batch(queries, 10, 0.03, hyb2);
    tree.radius_self(0.02, SelfMatch::kInclude, rad2);
    tree.radius_batch(queries, 0.025, qrad2);
  }
  EXPECT_TRUE(knn1 == knn2);
  EXPECT_TRUE(hyb1 == hyb2);
  EXPECT_TRUE(rad1 == rad2);
  EXPECT_TRUE(qrad1 == qrad2);
  EXPECT_GT(rad1.index.size(), points.size());  // not trivially empty
}

TEST(KdTree, MoveLeavesAnEmptyTree) {
  const auto points = random_points(50, 0.0, 1.0, 18);
  KdTree a(points);
  KdTree b(std::move(a));
  EXPECT_EQ(b.size(), 50u);
  EXPECT_EQ(a.size(), 0u);  // NOLINT(bugprone-use-after-move): documented state
  std::vector<Neighbour> out;
  a.knn({0, 0, 0}, 3, out);
  EXPECT_TRUE(out.empty());
  a = std::move(b);
  a.knn({0, 0, 0}, 3, out);
  EXPECT_EQ(out, brute_force(a, {0, 0, 0}, 3));
}

TEST(KdTreeParallelFor, CoversTheRangeOnceInFixedBlocks) {
  for (std::size_t n : {0, 1, 5, 256, 257, 10000}) {
    std::vector<std::atomic<int>> hits(n);
    std::atomic<int> bad_blocks{0};
    parallel_for(n, 256, [&](std::size_t begin, std::size_t end) {
      if (begin % 256 != 0 || end != std::min(n, begin + 256)) ++bad_blocks;
      for (std::size_t i = begin; i < end; ++i) ++hits[i];
    });
    EXPECT_EQ(bad_blocks, 0);
    for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(hits[i], 1) << i;
  }
  std::atomic<int> blocks{0};
  parallel_for(3, 0, [&](std::size_t begin, std::size_t end) { blocks += end - begin == 1; });
  EXPECT_EQ(blocks, 3);  // grain 0 counts as 1
}

}  // namespace
}  // namespace speclink
