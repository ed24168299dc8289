#include "core/mesh/gltf_rig.h"

#include <cstdint>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/data/arkit_names.h"
#include "core/mesh/mesh_io.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

// ICT's own shapes: a rig as offset copy makes one, with real supports.
std::vector<RigShape> IctShapes(const std::vector<std::string>& names) {
  std::vector<RigShape> shapes;
  for (const std::string& n : names) {
    auto m = ReadMesh(testing::IctDataDir() + "/expression/" + n + ".obj");
    EXPECT_TRUE(m.ok()) << m.status();
    shapes.push_back({n, m->positions});
  }
  return shapes;
}

const std::vector<std::string> kNames = {"eyeBlink_L", "jawOpen",
                                         "mouthSmile_R"};

void ExpectSameRig(const DecodedRig& rig, const Mesh& base,
                   const std::vector<RigShape>& shapes, double tol_mm) {
  ASSERT_EQ(rig.shapes.size(), shapes.size());
  EXPECT_LE(MaxVertexDistance(rig.base.positions, base.positions), tol_mm);
  EXPECT_EQ(rig.base.triangles, base.triangles);
  for (size_t i = 0; i < shapes.size(); ++i) {
    EXPECT_EQ(rig.shapes[i].name, shapes[i].name);
    EXPECT_LE(MaxVertexDistance(rig.shapes[i].positions, shapes[i].positions),
              tol_mm)
        << shapes[i].name;
  }
}

TEST(GltfRigTest, RoundTripsInFloat) {
  const Mesh& base = testing::IctNeutral();
  const std::vector<RigShape> shapes = IctShapes(kNames);
  auto glb = EncodeRigGlb(base, shapes);
  ASSERT_TRUE(glb.ok()) << glb.status();
  EXPECT_EQ(glb->substr(0, 4), "glTF");
  auto rig = DecodeRigGlb(*glb);
  ASSERT_TRUE(rig.ok()) << rig.status();
  // Deltas under 1 um are written as 0; float metres add ~1e-5 mm.
  ExpectSameRig(*rig, base, shapes, 0.0011);
  EXPECT_TRUE(rig->extensions_required.empty());
  ASSERT_EQ(rig->base_normals.rows(), base.num_vertices());
  EXPECT_NEAR(rig->base_normals.row(100).norm(), 1.0, 1e-5);
}

TEST(GltfRigTest, CornerUvsBecomeTexcoordsSplitAtSeams) {
  const Mesh& base = testing::IctNeutral();
  const std::vector<RigShape> shapes = IctShapes(kNames);
  // Two charts: the left half of the triangles (by first vertex's x) in
  // [0, 0.5), the rest in [0.5, 1); the vertices between them are seams.
  GlbRigOptions o;
  o.corner_uvs.resize(3 * base.num_faces(), 2);
  for (int64_t t = 0; t < base.num_faces(); ++t) {
    const bool left = base.positions(base.triangles(t, 0), 0) < 0;
    for (int c = 0; c < 3; ++c) {
      const int32_t v = base.triangles(t, c);
      o.corner_uvs.row(3 * t + c) << (left ? 0.0f : 0.5f) + v * 1e-5f,
          v * 1e-4f;
    }
  }
  absl::StatusOr<std::string> glb = EncodeRigGlb(base, shapes, o);
  ASSERT_TRUE(glb.ok()) << glb.status();
  auto rig = DecodeRigGlb(*glb);
  ASSERT_TRUE(rig.ok()) << rig.status();
  const int64_t v = base.num_vertices();
  ASSERT_GT(rig->base.num_vertices(), v);  // the seam's copies
  ASSERT_EQ(rig->uvs.rows(), rig->base.num_vertices());
  double uv_err = 0, pos_err = 0;
  for (int64_t k = 0; k < 3 * base.num_faces(); ++k) {
    const int32_t g = rig->base.triangles.data()[k];
    const int32_t src = base.triangles.data()[k];
    uv_err = std::max<double>(
        uv_err, (rig->uvs.row(g) - o.corner_uvs.row(k)).cwiseAbs().maxCoeff());
    // Every copy carries its vertex's position, normal and deltas.
    for (size_t i = 0; i < shapes.size(); ++i) {
      pos_err = std::max<double>(pos_err, (rig->shapes[i].positions.row(g) -
                                           shapes[i].positions.row(src))
                                              .norm());
    }
    pos_err = std::max<double>(
        pos_err,
        (rig->base_normals.row(g) - rig->base_normals.row(src)).norm());
  }
  EXPECT_LT(uv_err, 1e-6);
  EXPECT_LT(pos_err, 0.0011);
  // The first V vertices are the base's own, in order.
  EXPECT_LE(MaxVertexDistance(rig->base.positions.topRows(v), base.positions),
            0.0011);

  o.corner_uvs.conservativeResize(5, 2);
  EXPECT_EQ(EncodeRigGlb(base, shapes, o).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// The glTF JSON chunk of a .glb (the 12-byte header, then the chunk).
nlohmann::json GlbJson(const std::string& glb) {
  uint32_t n = 0;
  std::memcpy(&n, glb.data() + 12, 4);
  return nlohmann::json::parse(glb.substr(20, n));
}

TEST(GltfRigTest, WritesAMorphWeightAnimation) {
  const Mesh& base = testing::IctNeutral();
  const std::vector<RigShape> shapes = IctShapes(kNames);
  GlbRigOptions o;
  o.animation.times = {0.0f, 0.5f, 1.0f};
  o.animation.weights = {0, 0, 0, 1, 0.5f, 0, 0, 1, 1};
  auto glb = EncodeRigGlb(base, shapes, o);
  ASSERT_TRUE(glb.ok()) << glb.status();
  const nlohmann::json j = GlbJson(*glb);
  ASSERT_EQ(j["animations"].size(), 1u);
  const nlohmann::json& a = j["animations"][0];
  EXPECT_EQ(a["channels"][0]["target"]["path"], "weights");
  EXPECT_EQ(a["channels"][0]["target"]["node"], 0);
  EXPECT_EQ(a["samplers"][0]["interpolation"], "LINEAR");
  const nlohmann::json& times =
      j["accessors"][a["samplers"][0]["input"].get<int>()];
  EXPECT_EQ(times["count"], 3);
  EXPECT_EQ(times["max"][0], 1.0);
  EXPECT_EQ(j["accessors"][a["samplers"][0]["output"].get<int>()]["count"], 9);
  // The rig itself is unchanged.
  auto rig = DecodeRigGlb(*glb);
  ASSERT_TRUE(rig.ok()) << rig.status();
  ExpectSameRig(*rig, base, shapes, 0.0011);

  o.animation.weights.pop_back();
  EXPECT_THAT(EncodeRigGlb(base, shapes, o).status().message(),
              ::testing::HasSubstr("3 frames x 3 targets need 9"));
  o.animation.weights.push_back(1);
  o.animation.times = {0.0f, 0.5f, 0.5f};
  EXPECT_THAT(EncodeRigGlb(base, shapes, o).status().message(),
              ::testing::HasSubstr("animation frame 2: times must"));
}

// `glb` with its JSON chunk replaced by `j` (the BIN chunk kept).
std::string WithJson(const std::string& glb, const nlohmann::json& j) {
  uint32_t n = 0;
  std::memcpy(&n, glb.data() + 12, 4);
  std::string text = j.dump();
  text.resize((text.size() + 3) / 4 * 4, ' ');
  const std::string bin = glb.substr(20 + n);
  std::string out = glb.substr(0, 12);
  const uint32_t length = static_cast<uint32_t>(20 + text.size() + bin.size());
  const uint32_t text_size = static_cast<uint32_t>(text.size());
  std::memcpy(out.data() + 8, &length, 4);
  out.append(reinterpret_cast<const char*>(&text_size), 4);
  out.append(glb, 16, 4);  // "JSON"
  return out + text + bin;
}

TEST(GltfRigTest, QuantizedStaysWithinAHundredthOfAMillimetre) {
  const Mesh& base = testing::IctNeutral();
  const std::vector<RigShape> shapes = IctShapes(kNames);
  GlbRigOptions o;
  o.quantize = true;
  auto glb = EncodeRigGlb(base, shapes, o);
  ASSERT_TRUE(glb.ok()) << glb.status();
  auto rig = DecodeRigGlb(*glb);
  ASSERT_TRUE(rig.ok()) << rig.status();
  ExpectSameRig(*rig, base, shapes, 0.01);
  EXPECT_EQ(rig->extensions_required,
            std::vector<std::string>{"KHR_mesh_quantization"});
  auto plain = EncodeRigGlb(base, shapes);
  ASSERT_TRUE(plain.ok());
  EXPECT_LT(glb->size(), plain->size());
}

TEST(GltfRigTest, SparseTargetsAreSmallerForLocalShapes) {
  const Mesh& base = testing::IctNeutral();
  // An eye blink moves ~15% of the face: sparse pays.
  const std::vector<RigShape> shapes = IctShapes({"eyeBlink_L"});
  GlbRigOptions dense;
  dense.sparse = false;
  auto a = EncodeRigGlb(base, shapes);
  auto b = EncodeRigGlb(base, shapes, dense);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_LT(a->size(), b->size() * 0.8) << a->size() << " vs " << b->size();
  auto rig = DecodeRigGlb(*a);
  ASSERT_TRUE(rig.ok()) << rig.status();
  ExpectSameRig(*rig, base, shapes, 0.0011);
}

TEST(GltfRigTest, KeepsOmittedNamesAndAShapeThatMovesNothing) {
  const Mesh& base = testing::IctNeutral();
  std::vector<RigShape> shapes = {{"still", base.positions}};
  GlbRigOptions o;
  o.omitted_names = {"tongueOut"};
  auto glb = EncodeRigGlb(base, shapes, o);
  ASSERT_TRUE(glb.ok()) << glb.status();
  auto rig = DecodeRigGlb(*glb);
  ASSERT_TRUE(rig.ok()) << rig.status();
  EXPECT_EQ(rig->omitted_names, std::vector<std::string>{"tongueOut"});
  ExpectSameRig(*rig, base, shapes, 1e-4);
}

// ICT's 53 shapes as ARKit's 51 over 6,706 vertices, the size an avatar
// platform downloads: within 4 MB quantized and sparse, normals included.
TEST(GltfRigTest, ArkitRigOfIctsShapesFitsInFourMegabytes) {
  const Mesh& base = testing::IctNeutral();
  auto arkit = IctRigToArkit(base.positions, IctShapes(IctExpressionNames()));
  ASSERT_TRUE(arkit.ok()) << arkit.status();
  GlbRigOptions o;
  o.quantize = true;
  auto glb = EncodeRigGlb(base, *arkit, o);
  ASSERT_TRUE(glb.ok()) << glb.status();
  EXPECT_LE(glb->size(), 4u << 20);
  auto rig = DecodeRigGlb(*glb);
  ASSERT_TRUE(rig.ok()) << rig.status();
  ExpectSameRig(*rig, base, *arkit, 0.01);
}

// EXT_meshopt_compression: lossless (the same rig as without it, to the
// bit; the index codec may rotate a triangle's corners, keeping its
// winding), listed as required, every view compressed into one buffer beside a
// fallback without data; smaller than sparse for ICT's ARKit rig.
TEST(GltfRigTest, MeshoptIsLosslessAndSmaller) {
  const Mesh& base = testing::IctNeutral();
  auto arkit = IctRigToArkit(base.positions, IctShapes(IctExpressionNames()));
  ASSERT_TRUE(arkit.ok()) << arkit.status();
  for (const bool quantize : {false, true}) {
    GlbRigOptions plain;
    plain.quantize = quantize;
    GlbRigOptions packed = plain;
    packed.meshopt = true;
    auto a = EncodeRigGlb(base, *arkit, plain);
    auto b = EncodeRigGlb(base, *arkit, packed);
    ASSERT_TRUE(a.ok() && b.ok()) << b.status();
    EXPECT_LT(b->size(), a->size() * 0.85) << b->size() << " vs " << a->size();
    const nlohmann::json j = GlbJson(*b);
    EXPECT_THAT(j["extensionsRequired"].get<std::vector<std::string>>(),
                ::testing::Contains("EXT_meshopt_compression"));
    ASSERT_EQ(j["buffers"].size(), 2u);
    EXPECT_TRUE(
        j["buffers"][1]["extensions"]["EXT_meshopt_compression"]["fallback"]
            .get<bool>());
    for (const auto& view : j["bufferViews"]) {
      EXPECT_TRUE(view["extensions"].contains("EXT_meshopt_compression"))
          << view.dump();
    }
    auto ra = DecodeRigGlb(*a);
    auto rb = DecodeRigGlb(*b);
    ASSERT_TRUE(ra.ok() && rb.ok()) << rb.status();
    EXPECT_EQ(rb->base.positions, ra->base.positions);
    EXPECT_TRUE(SameTriangles(rb->base.triangles, ra->base.triangles));
    ASSERT_EQ(rb->shapes.size(), ra->shapes.size());
    for (size_t i = 0; i < ra->shapes.size(); ++i) {
      EXPECT_EQ(rb->shapes[i].name, ra->shapes[i].name);
      EXPECT_EQ(rb->shapes[i].positions, ra->shapes[i].positions);
    }
    std::cout << (quantize ? "quantized" : "float") << ": " << a->size()
              << " bytes sparse, " << b->size() << " with meshopt\n";
  }
}

TEST(GltfRigTest, CorruptMeshoptDataIsRejected) {
  GlbRigOptions o;
  o.meshopt = true;
  auto glb = EncodeRigGlb(testing::IctNeutral(), IctShapes({"jawOpen"}), o);
  ASSERT_TRUE(glb.ok()) << glb.status();
  std::string bad = *glb;
  // The BIN chunk's compressed bytes follow the JSON chunk.
  uint32_t n = 0;
  std::memcpy(&n, bad.data() + 12, 4);
  for (size_t i = 20 + n + 8; i < 20 + n + 8 + 64 && i < bad.size(); ++i) {
    bad[i] = static_cast<char>(0xff);
  }
  auto rig = DecodeRigGlb(bad);
  EXPECT_EQ(rig.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(rig.status().message().find("does not decode"), std::string::npos)
      << rig.status();
  // Counts and strides the decoders cannot take are refused before them.
  const nlohmann::json j = GlbJson(*glb);
  for (const auto& [key, value] :
       std::vector<std::pair<std::string, nlohmann::json>>{{"count", 1e12},
                                                           {"byteStride", 6},
                                                           {"byteStride", 512},
                                                           {"byteOffset", 1e15},
                                                           {"byteLength", -1},
                                                           {"mode", "NONE"}}) {
    nlohmann::json edited = j;
    edited["bufferViews"][0]["extensions"]["EXT_meshopt_compression"][key] =
        value;
    auto r = DecodeRigGlb(WithJson(*glb, edited));
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument)
        << key << " " << r.status();
  }
}

TEST(GltfRigTest, RejectsBadRigsWithReasons) {
  const Mesh& base = testing::IctNeutral();
  std::vector<RigShape> shapes = IctShapes({"jawOpen"});
  Mesh no_faces;
  no_faces.positions = base.positions;
  EXPECT_EQ(EncodeRigGlb(no_faces, shapes).status().code(),
            absl::StatusCode::kInvalidArgument);
  std::vector<RigShape> twice = {shapes[0], shapes[0]};
  auto repeated = EncodeRigGlb(base, twice);
  EXPECT_EQ(repeated.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(repeated.status().message().find("repeated"), std::string::npos);
  std::vector<RigShape> short_shape = {{"x", base.positions.topRows(10)}};
  auto count = EncodeRigGlb(base, short_shape);
  EXPECT_NE(count.status().message().find("10 vertices"), std::string::npos)
      << count.status();
  std::vector<RigShape> nan = shapes;
  nan[0].positions(3, 1) = std::nanf("");
  EXPECT_EQ(EncodeRigGlb(base, nan).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(GltfRigTest, RejectsCorruptFiles) {
  auto glb = EncodeRigGlb(testing::IctNeutral(), IctShapes({"jawOpen"}));
  ASSERT_TRUE(glb.ok());
  EXPECT_EQ(DecodeRigGlb("").status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodeRigGlb(glb->substr(0, glb->size() / 2)).status().code(),
            absl::StatusCode::kInvalidArgument);
  std::string flipped = *glb;
  flipped[0] = 'x';  // the magic
  EXPECT_EQ(DecodeRigGlb(flipped).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace facetune
