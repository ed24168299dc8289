// Small meshes shared by the core/topology tests.
#ifndef FACETUNE_TESTS_CORE_TOPOLOGY_TEST_MESHES_H_
#define FACETUNE_TESTS_CORE_TOPOLOGY_TEST_MESHES_H_

#include "core/mesh/mesh.h"
#include "gtest/gtest.h"

namespace facetune::testing {

// An n x n grid in the z = 0 plane, vertex r * n + c at (c, r, 0); square
// (r, c) is split along its diagonal (r, c)-(r+1, c+1) into two
// counter-clockwise triangles (a, b, e) and (a, e, d).
inline Mesh Grid(int n) {
  Mesh m;
  m.positions.resize(n * n, 3);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) m.positions.row(r * n + c) << c, r, 0;
  }
  m.triangles.resize(2 * (n - 1) * (n - 1), 3);
  int f = 0;
  for (int r = 0; r + 1 < n; ++r) {
    for (int c = 0; c + 1 < n; ++c) {
      const int a = r * n + c, b = a + 1, d = a + n, e = d + 1;
      m.triangles.row(f++) << a, b, e;
      m.triangles.row(f++) << a, e, d;
    }
  }
  return m;
}

// Three triangles on the edge (0, 1): the third makes it non-manifold.
inline Mesh NonManifoldFin() {
  Mesh m;
  m.positions.resize(5, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1;
  m.triangles.resize(3, 3);
  m.triangles << 0, 1, 2, 1, 0, 3, 0, 1, 4;
  return m;
}

}  // namespace facetune::testing

// ASSERT_OK_AND_ASSIGN(name, expr): `const auto name` = value of a
// StatusOr, failing the test with the status otherwise.
#define FACETUNE_TOPO_CONCAT_INNER_(a, b) a##b
#define FACETUNE_TOPO_CONCAT_(a, b) FACETUNE_TOPO_CONCAT_INNER_(a, b)
#define ASSERT_OK_AND_ASSIGN_IMPL_(tmp, name, expr) \
  auto tmp = (expr);                                \
  ASSERT_TRUE(tmp.ok()) << tmp.status();            \
  const auto& name = *tmp
#define ASSERT_OK_AND_ASSIGN(name, expr) \
  ASSERT_OK_AND_ASSIGN_IMPL_(FACETUNE_TOPO_CONCAT_(_so_, __LINE__), name, expr)

#define ASSERT_OK(expr)               \
  do {                                \
    const ::absl::Status _s = (expr); \
    ASSERT_TRUE(_s.ok()) << _s;       \
  } while (0)

#endif  // FACETUNE_TESTS_CORE_TOPOLOGY_TEST_MESHES_H_
