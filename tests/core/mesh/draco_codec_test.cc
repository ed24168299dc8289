#include "core/mesh/draco_codec.h"

#include <algorithm>
#include <array>
#include <vector>

#include "draco/compression/decode.h"
#include "draco/compression/encode.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

using ::testing::HasSubstr;

int64_t RawBytes(const Mesh& m) {
  return m.num_vertices() * 12 + m.num_faces() * 12;
}

Triangles Canonical(Triangles t) {
  std::vector<std::array<int32_t, 3>> f(static_cast<size_t>(t.rows()));
  for (int64_t i = 0; i < t.rows(); ++i) {
    std::array<int32_t, 3> a = {t(i, 0), t(i, 1), t(i, 2)};
    std::rotate(a.begin(), std::min_element(a.begin(), a.end()), a.end());
    f[i] = a;
  }
  std::sort(f.begin(), f.end());
  for (int64_t i = 0; i < t.rows(); ++i) t.row(i) << f[i][0], f[i][1], f[i][2];
  return t;
}

TEST(DracoCodecTest, IctDefaultMeetsTheWireTargets) {
  const Mesh& ict = testing::IctNeutral();
  auto bytes = EncodeDraco(ict);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  const double ratio = static_cast<double>(RawBytes(ict)) / bytes->size();
  EXPECT_GE(ratio, 6.0) << bytes->size() << " bytes";
  auto back = DecodeDraco(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->num_vertices(), ict.num_vertices());
  ASSERT_EQ(back->num_faces(), ict.num_faces());
  // Vertex order: every vertex is back in its row, within quantization.
  const double err = MaxVertexDistance(ict.positions, back->positions);
  EXPECT_LE(err, 0.01) << "max error mm";
  // Faces: the same triangles, orientation kept, in canonical order.
  EXPECT_EQ(back->triangles, Canonical(ict.triangles));
  RecordProperty("bytes", static_cast<int>(bytes->size()));
}

TEST(DracoCodecTest, EveryVertexLandsInItsRow) {
  // Distinct, recognisable positions: vertex i at x = i mm.
  Mesh m = testing::IctNeutral();
  for (int64_t v = 0; v < m.num_vertices(); ++v) m.positions(v, 0) = v * 0.01f;
  auto back = DecodeDraco(*EncodeDraco(m));
  ASSERT_TRUE(back.ok());
  for (int64_t v = 0; v < m.num_vertices(); ++v) {
    ASSERT_NEAR(back->positions(v, 0), v * 0.01f, 0.005) << v;
  }
}

TEST(DracoCodecTest, SubdividedFaceScapeSizeRoundTrip) {
  const Mesh& big = testing::IctSubdivided();
  auto bytes = EncodeDraco(big);
  ASSERT_TRUE(bytes.ok());
  EXPECT_GE(static_cast<double>(RawBytes(big)) / bytes->size(), 6.0);
  auto back = DecodeDraco(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_LE(MaxVertexDistance(big.positions, back->positions), 0.01);
  EXPECT_EQ(back->triangles, Canonical(big.triangles));
}

TEST(DracoCodecTest, SequentialKeepsFaceOrderExactly) {
  const Mesh& ict = testing::IctNeutral();
  DracoEncodeOptions opt;
  opt.method = DracoMethod::kSequential;
  auto back = DecodeDraco(*EncodeDraco(ict, opt));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->triangles, ict.triangles);
  EXPECT_LE(MaxVertexDistance(ict.positions, back->positions), 0.01);
  // Lossless: no quantization, bit-exact floats.
  opt.position_bits = 0;
  back = DecodeDraco(*EncodeDraco(ict, opt));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_TRUE(MeshesEqual(ict, *back));
}

TEST(DracoCodecTest, PositionsOnlyForAKnownTemplate) {
  const Mesh& ict = testing::IctNeutral();
  DracoEncodeOptions opt;
  opt.method = DracoMethod::kPositionsOnly;
  auto bytes = EncodeDraco(ict, opt);
  ASSERT_TRUE(bytes.ok());
  DracoDecodeOptions dopt;
  dopt.expected_vertices = ict.num_vertices();
  auto back = DecodeDraco(*bytes, dopt);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->num_faces(), 0);
  EXPECT_LE(MaxVertexDistance(ict.positions, back->positions), 0.01);
  // A receiver expecting another template rejects it from the header.
  dopt.expected_vertices = 5000;
  auto wrong = DecodeDraco(*bytes, dopt);
  EXPECT_EQ(wrong.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(wrong.status().message(), HasSubstr("expected 5000"));
}

TEST(DracoCodecTest, WireFormWithTemplateMeetsTheTargets) {
  // The service's wire form: positions only, faces from the model template.
  const Mesh& ict = testing::IctNeutral();
  DracoEncodeOptions opt;
  opt.method = DracoMethod::kPositionsOnly;
  Mesh face = ict;
  face.positions.col(2).array() += 1.5f;  // another face, same topology
  auto bytes = EncodeDraco(face, opt);
  ASSERT_TRUE(bytes.ok());
  EXPECT_GE(static_cast<double>(RawBytes(ict)) / bytes->size(), 6.0);
  auto back = DecodeDracoWithTopology(*bytes, ict);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->triangles, ict.triangles);  // template order, exactly
  EXPECT_LE(MaxVertexDistance(face.positions, back->positions), 0.01);
  // A full edgebreaker mesh of the same topology is accepted too.
  back = DecodeDracoWithTopology(*EncodeDraco(face), ict);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->triangles, ict.triangles);
  // Another topology is refused with a message naming the template.
  auto wrong =
      DecodeDracoWithTopology(*EncodeDraco(testing::IctSubdivided(), opt), ict);
  EXPECT_EQ(wrong.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(wrong.status().message()),
              HasSubstr("; the input must be a mesh of the template: 6706 "
                        "vertices, 13120 triangles"));
  Mesh flipped = ict;
  std::swap(flipped.triangles(5, 1), flipped.triangles(5, 2));  // orientation
  wrong = DecodeDracoWithTopology(*EncodeDraco(flipped), ict);
  EXPECT_THAT(std::string(wrong.status().message()),
              HasSubstr("wrong topology"));
}

TEST(DracoCodecTest, PositionsAgainstTheTemplateMatchTheFullDecode) {
  const Mesh& ict = testing::IctNeutral();
  DracoEncodeOptions opt;
  opt.method = DracoMethod::kPositionsOnly;
  Mesh face = ict;
  face.positions.col(0).array() -= 2.0f;
  for (const absl::StatusOr<std::string>& bytes :
       {EncodeDraco(face, opt), EncodeDraco(face)}) {
    ASSERT_TRUE(bytes.ok()) << bytes.status();
    auto full = DecodeDracoWithTopology(*bytes, ict);
    auto positions = DecodeDracoPositionsWithTopology(*bytes, ict);
    ASSERT_TRUE(full.ok()) << full.status();
    ASSERT_TRUE(positions.ok()) << positions.status();
    EXPECT_EQ(*positions, full->positions);  // bit for bit, template order
  }
  // The same refusals and messages.
  auto wrong = DecodeDracoPositionsWithTopology(
      *EncodeDraco(testing::IctSubdivided(), opt), ict);
  EXPECT_EQ(wrong.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(wrong.status().message()),
              HasSubstr("; the input must be a mesh of the template: 6706 "
                        "vertices, 13120 triangles"));
  Mesh flipped = ict;
  std::swap(flipped.triangles(7, 0), flipped.triangles(7, 1));
  wrong = DecodeDracoPositionsWithTopology(*EncodeDraco(flipped), ict);
  EXPECT_EQ(wrong.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(wrong.status().message()),
              HasSubstr("wrong topology"));
  std::string corrupt = *EncodeDraco(face, opt);
  corrupt[corrupt.size() / 2] ^= 0x5a;
  EXPECT_FALSE(DecodeDracoPositionsWithTopology(corrupt, ict).ok());
}

TEST(DracoCodecTest, ExactFallbackForUnreferencedAndDegenerate) {
  Mesh m;
  m.positions.resize(6, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 5, 5, 5, 2, 2, 2;
  m.triangles.resize(3, 3);
  m.triangles << 0, 1, 2, 0, 2, 3, 3, 3, 1;  // vertices 4, 5 unused; degenerate
  auto bytes = EncodeDraco(m);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  DracoDecodeOptions dopt;
  dopt.validate.reject_degenerate_faces = false;
  auto back = DecodeDraco(*bytes, dopt);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->triangles, m.triangles);
  EXPECT_LE(MaxVertexDistance(m.positions, back->positions), 1e-3);
}

TEST(DracoCodecTest, QuantizationBitsTradeSizeForError) {
  const Mesh& ict = testing::IctNeutral();
  size_t last_size = 0;
  double last_err = 1e9;
  for (int bits : {10, 12, 14, 15, 16}) {
    DracoEncodeOptions opt;
    opt.position_bits = bits;
    auto bytes = EncodeDraco(ict, opt);
    ASSERT_TRUE(bytes.ok());
    auto back = DecodeDraco(*bytes);
    ASSERT_TRUE(back.ok());
    const double err = MaxVertexDistance(ict.positions, back->positions);
    EXPECT_GT(bytes->size(), last_size) << bits;
    EXPECT_LT(err, last_err) << bits;
    // Half a quantization step per axis over the 198.8 mm cube.
    EXPECT_LE(err, std::sqrt(3.0) * 198.9 / ((1 << bits) - 1) / 2) << bits;
    last_size = bytes->size();
    last_err = err;
  }
}

TEST(DracoCodecTest, FixedWidthKeepsTheQuantizedValuesOfEntropyCoding) {
  // Without entropy coding the same quantized values travel as 2-byte
  // integers: identical positions after decoding, a known size, and a
  // standard Draco point cloud.
  Mesh face = testing::IctNeutral();
  face.positions.col(1).array() += 0.75f;
  DracoEncodeOptions coded;
  coded.method = DracoMethod::kPositionsOnly;
  DracoEncodeOptions fixed = coded;
  fixed.entropy_coding = false;
  auto a = EncodeDraco(face, coded);
  auto b = EncodeDraco(face, fixed);
  ASSERT_TRUE(a.ok() && b.ok());
  const int64_t values = face.num_vertices() * 3;
  EXPECT_GE(static_cast<int64_t>(b->size()), 2 * values);
  EXPECT_LE(static_cast<int64_t>(b->size()), 2 * values + 200);
  EXPECT_LT(a->size(), b->size());
  DracoDecodeOptions dopt;
  dopt.expected_vertices = face.num_vertices();
  dopt.require_checksum = true;
  auto da = DecodeDraco(*a, dopt);
  auto db = DecodeDraco(*b, dopt);
  ASSERT_TRUE(da.ok() && db.ok()) << db.status();
  EXPECT_EQ(da->positions, db->positions);
  EXPECT_LE(MaxVertexDistance(face.positions, db->positions), 0.0051);
  draco::DecoderBuffer buffer;
  buffer.Init(b->data(), b->size());
  draco::Decoder decoder;
  auto pc = decoder.DecodePointCloudFromBuffer(&buffer);
  ASSERT_TRUE(pc.ok()) << pc.status().error_msg();
  EXPECT_EQ(pc.value()->num_points(),
            static_cast<uint32_t>(face.num_vertices()));
  // A flipped byte in the fixed-width payload is caught by the trailer.
  std::string bad = *b;
  bad[bad.size() / 2] ^= 0x10;
  EXPECT_EQ(DecodeDraco(bad, dopt).status().code(),
            absl::StatusCode::kDataLoss);
}

TEST(DracoCodecTest, StandardDracoDecoderReadsOurBytes) {
  const Mesh& ict = testing::IctNeutral();
  auto bytes = EncodeDraco(ict);
  ASSERT_TRUE(bytes.ok());
  draco::DecoderBuffer buffer;
  buffer.Init(bytes->data(), bytes->size());
  draco::Decoder decoder;
  auto mesh = decoder.DecodeMeshFromBuffer(&buffer);
  ASSERT_TRUE(mesh.ok()) << mesh.status().error_msg();
  EXPECT_EQ(mesh.value()->num_faces(), 13120u);
}

// A position attribute Draco stores as bool (which its conversion would
// load byte by byte as bool) is refused, naming the type.
TEST(DracoCodecTest, BoolPositionsAreRefused) {
  draco::Mesh dm;
  dm.set_num_points(3);
  draco::GeometryAttribute ga;
  ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_BOOL, false,
          3, 0);
  const int id = dm.AddAttribute(ga, /*identity_mapping=*/true, 3);
  for (uint32_t i = 0; i < 3; ++i) {
    const bool v[3] = {true, false, i == 1};
    dm.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(i), v);
  }
  draco::Mesh::Face f;
  f[0] = 0;
  f[1] = 1;
  f[2] = 2;
  dm.AddFace(f);
  draco::Encoder encoder;
  encoder.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);
  draco::EncoderBuffer buffer;
  ASSERT_TRUE(encoder.EncodeMeshToBuffer(dm, &buffer).ok());
  const std::string bytes(buffer.data(), buffer.size());
  auto m = DecodeDraco(bytes);
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(m.status().message().find("data type"), std::string::npos)
      << m.status();
}

TEST(DracoCodecTest, InspectReportsTheHeader) {
  auto bytes = EncodeDraco(testing::IctNeutral());
  ASSERT_TRUE(bytes.ok());
  auto info = InspectDraco(*bytes);
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_TRUE(info->is_mesh);
  EXPECT_EQ(info->version_major, 2);
  EXPECT_EQ(info->version_minor, 2);
  EXPECT_EQ(info->method, 1);  // edgebreaker
  EXPECT_EQ(info->declared_faces, 13120);
  EXPECT_EQ(info->declared_vertices, 6706);
  EXPECT_TRUE(info->has_trailer);
  EXPECT_EQ(info->payload_bytes, static_cast<int64_t>(bytes->size()) - 16);
}

TEST(DracoCodecTest, BadEncodeOptionsAndMeshes) {
  const Mesh& ict = testing::IctNeutral();
  DracoEncodeOptions opt;
  opt.position_bits = 31;
  EXPECT_EQ(EncodeDraco(ict, opt).status().code(),
            absl::StatusCode::kInvalidArgument);
  opt = {};
  opt.position_bits = 0;  // edgebreaker needs quantization
  EXPECT_FALSE(EncodeDraco(ict, opt).ok());
  opt = {};
  opt.speed = 11;
  EXPECT_FALSE(EncodeDraco(ict, opt).ok());
  Mesh nan = ict;
  nan.positions(3, 1) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THAT(EncodeDraco(nan).status().message(), HasSubstr("vertex 3"));
  EXPECT_FALSE(EncodeDraco(Mesh{}).ok());
}

}  // namespace
}  // namespace facetune
