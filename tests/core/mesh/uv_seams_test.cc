// core/mesh/uv_seams.h and core/mesh/obj_uvs.h: per-corner UVs read from
// OBJ text (fan-triangulated as ReadMesh does), vertices split only where
// their corners' UVs differ, bad counts and indices refused with reasons.
#include "core/mesh/uv_seams.h"

#include <string>

#include "core/mesh/obj_uvs.h"
#include "gtest/gtest.h"

namespace facetune {
namespace {

// A quad (two triangles by the fan) and a triangle sharing the quad's edge
// 2-3 (1-based 3-4) across a UV seam: vertices 2 and 3 get a second UV.
constexpr char kObj[] =
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 2 0\n"
    "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
    "vt 0.5 0.5\nvt 0.6 0.5\nvt 0.55 0.9\n"
    "f 1/1 2/2 3/3 4/4\n"
    "f 4/5 3/6 5/-1\n";

TEST(UvSeamsTest, ReadsCornerUvsInTriangleOrder) {
  absl::StatusOr<CornerUvs> uvs = ReadObjCornerUvs(kObj, "quad.obj");
  ASSERT_TRUE(uvs.ok()) << uvs.status();
  ASSERT_EQ(uvs->rows(), 9);
  // (1,2,3) (1,3,4) (4,3,5)
  EXPECT_EQ(uvs->row(4), Eigen::RowVector2f(1, 1));         // triangle 1, 3
  EXPECT_EQ(uvs->row(5), Eigen::RowVector2f(0, 1));         // triangle 1, 4
  EXPECT_EQ(uvs->row(8), Eigen::RowVector2f(0.55f, 0.9f));  // vt -1
  EXPECT_EQ(
      ReadObjCornerUvs("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "a")->rows(), 0);
}

TEST(UvSeamsTest, BadUvRecordsAreRefused) {
  const std::string v3 = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n";
  auto some = ReadObjCornerUvs(v3 + "vt 0 0\nf 1/1 2/1 3/1\nf 2 4 3\n", "s");
  EXPECT_EQ(some.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(some.status().message().find("3 of 6 face corners"),
            std::string::npos)
      << some.status();
  auto out = ReadObjCornerUvs(v3 + "vt 0 0\nf 1/1 2/2 3/1\n", "o.obj");
  EXPECT_NE(out.status().message().find("o.obj:6: texture index \"2\""),
            std::string::npos)
      << out.status();
  auto bad = ReadObjCornerUvs(v3 + "vt 0 x\n", "b.obj");
  EXPECT_NE(bad.status().message().find("b.obj:5: bad texture vertex"),
            std::string::npos)
      << bad.status();
}

TEST(UvSeamsTest, SplitsOnlyAtSeams) {
  Triangles t(3, 3);
  t << 0, 1, 2, 0, 2, 3, 3, 2, 4;
  auto uvs = ReadObjCornerUvs(kObj, "quad.obj");
  ASSERT_TRUE(uvs.ok());
  absl::StatusOr<UvSplit> s = SplitAtUvSeams(t, 5, *uvs);
  ASSERT_TRUE(s.ok()) << s.status();
  // Vertices 3 and 2 of the third triangle are copies 5 and 6; 4 is new
  // there, so it keeps its index.
  ASSERT_EQ(s->source, (std::vector<int32_t>{0, 1, 2, 3, 4, 3, 2}));
  Triangles want(3, 3);
  want << 0, 1, 2, 0, 2, 3, 5, 6, 4;
  EXPECT_EQ(s->triangles, want);
  EXPECT_EQ(s->uvs.row(2), Eigen::RowVector2f(1, 1));
  EXPECT_EQ(s->uvs.row(6), Eigen::RowVector2f(0.6f, 0.5f));
  Positions p(5, 3);
  p.setRandom();
  const Positions g = s->Gather(p);
  EXPECT_EQ(g.row(5), p.row(3));
  EXPECT_EQ(g.row(6), p.row(2));

  // One UV everywhere: no copies, the order kept.
  auto one = SplitAtUvSeams(t, 5, CornerUvs::Constant(9, 2, 0.5f));
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one->source.size(), 5u);
  EXPECT_EQ(one->triangles, t);
}

TEST(UvSeamsTest, BadCornerUvsAreRefused) {
  Triangles t(1, 3);
  t << 0, 1, 2;
  EXPECT_NE(SplitAtUvSeams(t, 3, CornerUvs::Zero(2, 2))
                .status()
                .message()
                .find("2 UVs for 1 triangles; one per corner needs 3"),
            std::string::npos);
  CornerUvs nan = CornerUvs::Zero(3, 2);
  nan(1, 1) = NAN;
  EXPECT_EQ(SplitAtUvSeams(t, 3, nan).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(SplitAtUvSeams(t, 2, CornerUvs::Zero(3, 2)).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(SplitAtUvSeams(t, 3, CornerUvs()).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(CheckCornerUvs(1, CornerUvs()).ok());
}

}  // namespace
}  // namespace facetune
