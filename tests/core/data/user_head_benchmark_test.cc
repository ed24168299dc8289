// core/data/user_head_benchmark.h on ICT's neutral: the head's face
// vertices are exactly where their template weights put them, the parts
// beyond the face are separate, the crop and the frame are as asked.
#include "core/data/user_head_benchmark.h"

#include <numeric>

#include "core/data/ict_synth.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

const IctModel& Ict() {
  static const IctModel* m = [] {
    auto model = LoadIctModel(::facetune::testing::IctDataDir(), 2);
    EXPECT_TRUE(model.ok()) << model.status();
    return new IctModel(*std::move(model));
  }();
  return *m;
}

int Components(const Mesh& m) {
  std::vector<int> parent(m.num_vertices());
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (int64_t f = 0; f < m.num_faces(); ++f) {
    for (int k = 1; k < 3; ++k) {
      parent[find(m.triangles(f, k))] = find(m.triangles(f, 0));
    }
  }
  int n = 0;
  for (int64_t v = 0; v < m.num_vertices(); ++v) n += find(v) == v;
  return n;
}

TEST(UserHeadBenchmarkTest, FaceVerticesSitOnTheOriginalSurface) {
  const Positions& face = Ict().neutral.positions;
  UserHeadOptions o;
  o.subdivisions = 1;
  o.target_vertices = 10000;
  auto head = MakeUserHead(face, Ict().neutral.triangles, Ict().landmarks, o);
  ASSERT_TRUE(head.ok()) << head.status();
  EXPECT_GT(head->face_vertices, 9000);
  EXPECT_LE(head->face_vertices, 10000);
  EXPECT_EQ(Components(head->mesh), 4);  // face, back of head, two eyes
  EXPECT_EQ(head->to_user.scale, 0.001);
  // Exact: the face rebuilt from the weights is the head.
  const Positions again = OnUserHead(*head, face);
  EXPECT_LT((again - head->mesh.positions).cwiseAbs().maxCoeff(), 1e-6f);
  // Another face moves the face vertices only.
  const Positions moved = OnUserHead(*head, face + Ict().blendshapes[0]);
  int64_t changed = 0;
  for (int64_t j = 0; j < moved.rows(); ++j) {
    const bool on_face = !head->on_template[j].empty();
    const bool differs =
        (moved.row(j) - head->mesh.positions.row(j)).norm() > 0;
    if (!on_face) {
      EXPECT_FALSE(differs);
    }
    changed += differs;
  }
  EXPECT_GT(changed, 100);
  int64_t cropped = 0;
  for (const bool c : head->cropped) cropped += c;
  EXPECT_GT(cropped, 50);
  EXPECT_LT(cropped, face.rows() / 5);
}

TEST(UserHeadBenchmarkTest, SmoothDetailHasTheAmplitudeAsked) {
  const Positions d = SmoothDetail(Ict().neutral, 1.5, 12, 3);
  EXPECT_NEAR(d.rowwise().norm().maxCoeff(), 1.5, 1e-4);
  EXPECT_GT(d.rowwise().norm().mean(), 0.1);
}

}  // namespace
}  // namespace facetune
