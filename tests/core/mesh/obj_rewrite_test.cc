// core/mesh/obj_rewrite.h: new positions in an OBJ file with UVs, normals,
// groups, materials, colours and CRLF endings; everything but the
// coordinates byte for byte as it was; count mismatches refused.
#include "core/mesh/obj_rewrite.h"

#include <string>

#include "core/mesh/obj_reader.h"
#include "gtest/gtest.h"

namespace facetune {
namespace {

constexpr char kHead[] =
    "# a head\n"
    "mtllib head.mtl\n"
    "o head\n"
    "v 0 0 0\n"
    "v 1.5 0 0 0.2 0.3 0.4\r\n"
    "  v\t0 2 0\n"
    "vt 0.1 0.2\n"
    "vt 0.3 0.4\n"
    "vt 0.5 0.6\n"
    "vn 0 0 1\n"
    "usemtl skin\n"
    "s 1\n"
    "f 1/1/1 2/2/1 3/3/1";

TEST(ObjRewriteTest, OnlyTheCoordinatesChange) {
  Positions p(3, 3);
  p << 10, 11, 12, 0.25f, -1e-3f, 3e7f, 7, 8, 9;
  auto out = ReplaceObjPositions(kHead, p);
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ(*out,
            "# a head\n"
            "mtllib head.mtl\n"
            "o head\n"
            "v 10 11 12\n"
            "v 0.25 -0.001 3e+07 0.2 0.3 0.4\r\n"
            "  v\t7 8 9\n"
            "vt 0.1 0.2\n"
            "vt 0.3 0.4\n"
            "vt 0.5 0.6\n"
            "vn 0 0 1\n"
            "usemtl skin\n"
            "s 1\n"
            "f 1/1/1 2/2/1 3/3/1");
  auto back = ParseObj(*out, "rewritten");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->positions, p);  // shortest round-trip form: exact
}

TEST(ObjRewriteTest, CountsMustMatch) {
  const Positions two = Positions::Zero(2, 3);
  auto r = ReplaceObjPositions(kHead, two);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("3 vertex records, the mesh 2"),
            std::string::npos)
      << r.status();
  auto bad = ReplaceObjPositions("v 1 2\n", Positions::Zero(1, 3));
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("line 1"), std::string::npos)
      << bad.status();
}

}  // namespace
}  // namespace facetune
