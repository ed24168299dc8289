#include "core/mesh/validate.h"

#include <limits>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

using ::testing::HasSubstr;

Mesh Triangle() {
  Mesh m;
  m.positions.resize(3, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.triangles.resize(1, 3);
  m.triangles << 0, 1, 2;
  return m;
}

TEST(ValidateTest, AcceptsIct) {
  EXPECT_TRUE(ValidateMesh(testing::IctNeutral()).ok());
}

TEST(ValidateTest, RejectsNonFinite) {
  Mesh m = Triangle();
  m.positions(1, 2) = std::numeric_limits<float>::quiet_NaN();
  const absl::Status s = ValidateMesh(m);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("vertex 1 has a non-finite"));
  m.positions(1, 2) = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(ValidateMesh(m).ok());
}

TEST(ValidateTest, RejectsIndexOutOfRange) {
  Mesh m = Triangle();
  m.triangles(0, 2) = 3;
  EXPECT_THAT(
      ValidateMesh(m).message(),
      HasSubstr("face 0 (0, 1, 3) references vertex 3, outside [0, 3)"));
  m.triangles(0, 2) = -1;
  EXPECT_FALSE(ValidateMesh(m).ok());
}

TEST(ValidateTest, DegenerateFacesAreOptional) {
  Mesh m = Triangle();
  m.triangles(0, 2) = 1;
  EXPECT_THAT(ValidateMesh(m).message(), HasSubstr("degenerate"));
  ValidateOptions lax;
  lax.reject_degenerate_faces = false;
  EXPECT_TRUE(ValidateMesh(m, lax).ok());
}

TEST(ValidateTest, EmptyMesh) {
  EXPECT_THAT(ValidateMesh(Mesh{}).message(), HasSubstr("mesh is empty"));
  ValidateOptions points;
  points.require_faces = false;
  EXPECT_TRUE(ValidateMesh(Mesh{}, points).ok());
}

TEST(ValidateTest, SameTopologyNamesFirstDifference) {
  const Mesh& ict = testing::IctNeutral();
  Mesh other = ict;
  other.positions.array() += 1.0f;  // geometry may differ
  EXPECT_TRUE(CheckSameTopology(other, ict).ok());

  std::swap(other.triangles(12, 1), other.triangles(12, 2));
  const absl::Status s = CheckSameTopology(other, ict);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("face 12 is ("));
  EXPECT_THAT(s.message(), HasSubstr("the template has ("));

  Mesh fewer;
  fewer.positions = ict.positions.topRows(100);
  EXPECT_THAT(CheckSameTopology(fewer, ict).message(),
              HasSubstr("mesh has 100 vertices, the template has 6706"));
}

}  // namespace
}  // namespace facetune
