#include "core/data/arkit_names.h"

#include <filesystem>
#include <set>
#include <string>

#include "core/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

namespace fs = std::filesystem;

std::vector<RigShape> IctRig() {
  std::vector<RigShape> shapes;
  for (const std::string& n : IctExpressionNames()) {
    auto m = ReadMesh(testing::IctDataDir() + "/expression/" + n + ".obj");
    EXPECT_TRUE(m.ok()) << m.status();
    shapes.push_back({n, m->positions});
  }
  return shapes;
}

// Mean x of the vertices a shape moves by more than 0.1 mm, weighted by how
// far they move (+x is the subject's left in ICT's frame).
double MotionCentreX(const Positions& neutral, const Positions& shape) {
  double sum = 0, weight = 0;
  for (int64_t i = 0; i < neutral.rows(); ++i) {
    const double d = (shape.row(i) - neutral.row(i)).norm();
    if (d > 0.1) {
      sum += neutral(i, 0) * d;
      weight += d;
    }
  }
  return sum / weight;
}

TEST(ArkitNamesTest, NamesAreArkitsAndIctsOwn) {
  const auto& arkit = ArkitBlendshapeNames();
  EXPECT_EQ(arkit.size(), 52u);
  EXPECT_EQ(std::set<std::string>(arkit.begin(), arkit.end()).size(), 52u);
  std::set<std::string> files;
  for (const auto& e :
       fs::directory_iterator(testing::IctDataDir() + "/expression")) {
    files.insert(e.path().stem().string());
  }
  const auto& ict = IctExpressionNames();
  EXPECT_EQ(std::set<std::string>(ict.begin(), ict.end()), files);
  EXPECT_EQ(ict.size(), 53u);
}

TEST(ArkitNamesTest, MapsIctsRigTo51ShapesWithSidesFromTheSubject) {
  const Positions& neutral = testing::IctNeutral().positions;
  const std::vector<RigShape> ict = IctRig();
  auto arkit = IctRigToArkit(neutral, ict);
  ASSERT_TRUE(arkit.ok()) << arkit.status();
  ASSERT_EQ(arkit->size(), 51u);
  std::map<std::string, const Positions*> a, i;
  for (const RigShape& s : *arkit) a[s.name] = &s.positions;
  for (const RigShape& s : ict) i[s.name] = &s.positions;
  EXPECT_EQ(a.count("tongueOut"), 0u);
  EXPECT_LT(MaxVertexDistance(*a["eyeBlinkLeft"], *i["eyeBlink_L"]), 1e-4);
  EXPECT_LT(MaxVertexDistance(*a["jawLeft"], *i["jawLeft"]), 1e-4);
  EXPECT_LT(MaxVertexDistance(*a["mouthClose"], *i["mouthClose"]), 1e-4);
  const Positions sum = *i["browInnerUp_L"] + *i["browInnerUp_R"] - neutral;
  EXPECT_LT(MaxVertexDistance(*a["browInnerUp"], sum), 1e-4);
  // Left shapes move the subject's left side (+x), right shapes the right.
  for (const char* n : {"eyeBlink", "mouthSmile", "browDown", "cheekSquint",
                        "noseSneer", "eyeWide"}) {
    EXPECT_GT(MotionCentreX(neutral, *a[std::string(n) + "Left"]), 10) << n;
    EXPECT_LT(MotionCentreX(neutral, *a[std::string(n) + "Right"]), -10) << n;
  }
}

TEST(ArkitNamesTest, EachIctShapeHasItsArkitName) {
  EXPECT_EQ(ArkitNameOfIct("eyeBlink_L"), "eyeBlinkLeft");
  EXPECT_EQ(ArkitNameOfIct("mouthSmile_R"), "mouthSmileRight");
  EXPECT_EQ(ArkitNameOfIct("browInnerUp_R"), "browInnerUp");
  EXPECT_EQ(ArkitNameOfIct("jawLeft"), "jawLeft");
  EXPECT_EQ(ArkitNameOfIct("tongueOut"), "");
  EXPECT_EQ(ArkitNameOfIct("smile"), "");
  for (const std::string& ict : IctExpressionNames()) {
    EXPECT_NE(ArkitNameOfIct(ict), "") << ict;
  }
}

TEST(ArkitNamesTest, NamesWhatIsMissing) {
  std::vector<RigShape> ict = IctRig();
  ict.erase(ict.begin() + 3);
  auto arkit = IctRigToArkit(testing::IctNeutral().positions, ict);
  EXPECT_EQ(arkit.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(arkit.status().message().find(IctExpressionNames()[3]),
            std::string::npos)
      << arkit.status();
}

}  // namespace
}  // namespace facetune
