// The wire form's own writer and reader (core/mesh/draco_positions.h)
// against Draco itself: the same bytes as Draco's encoder, the same
// positions as Draco's decoder, and anything else left to Draco.
#include "core/mesh/draco_positions.h"

#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/mesh/draco_codec.h"
#include "draco/compression/decode.h"
#include "draco/compression/expert_encode.h"
#include "draco/point_cloud/point_cloud.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

// Draco's own encoding of `p` as the codec configured it before the fast
// path: positions only, sequential, quantized at `bits` (0: raw).
std::string DracoReference(const Positions& p, int bits, bool entropy,
                           int speed) {
  draco::PointCloud pc;
  pc.set_num_points(static_cast<uint32_t>(p.rows()));
  draco::GeometryAttribute ga;
  ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32,
          false, sizeof(float) * 3, 0);
  const int id = pc.AddAttribute(ga, true, pc.num_points());
  pc.attribute(id)->buffer()->Write(0, p.data(), sizeof(float) * p.size());
  draco::ExpertEncoder e(pc);
  if (bits > 0) e.SetAttributeQuantization(id, bits);
  e.SetSpeedOptions(speed, speed);
  if (!entropy) {
    e.SetUseBuiltInAttributeCompression(false);
    (void)e.SetAttributePredictionScheme(id, draco::PREDICTION_NONE);
  }
  e.SetEncodingMethod(draco::POINT_CLOUD_SEQUENTIAL_ENCODING);
  draco::EncoderBuffer buffer;
  const draco::Status s = e.EncodeToBuffer(&buffer);
  EXPECT_TRUE(s.ok()) << s.error_msg();
  return std::string(buffer.data(), buffer.size());
}

Positions DracoDecoded(const std::string& bytes) {
  draco::DecoderBuffer buffer;
  buffer.Init(bytes.data(), bytes.size());
  draco::Decoder decoder;
  auto pc = decoder.DecodePointCloudFromBuffer(&buffer);
  EXPECT_TRUE(pc.ok()) << pc.status().error_msg();
  if (!pc.ok()) return {};
  const draco::PointAttribute* a =
      pc.value()->GetNamedAttribute(draco::GeometryAttribute::POSITION);
  Positions out(pc.value()->num_points(), 3);
  for (int64_t i = 0; i < out.rows(); ++i) {
    a->GetMappedValue(draco::PointIndex(static_cast<uint32_t>(i)),
                      out.row(i).data());
  }
  return out;
}

// Faces, and the shapes that stress quantization: one point, all points
// equal (range 1), repeated points, negative and large coordinates.
std::vector<Positions> Shapes() {
  std::vector<Positions> out;
  out.push_back(testing::IctNeutral().positions);
  Positions moved = testing::IctNeutral().positions;
  moved.col(1).array() += 0.75f;
  moved.col(2).array() *= -3.0f;
  out.push_back(moved);
  Positions one(1, 3);
  one << 1.5f, -2.0f, 7.0f;
  out.push_back(one);
  out.push_back(Positions::Constant(5, 3, 4.25f));
  std::mt19937 rng(7);
  std::normal_distribution<float> g(0.0f, 1000.0f);
  Positions random(500, 3);
  for (int64_t i = 0; i < random.size(); ++i) random.data()[i] = g(rng);
  random.row(10) = random.row(3);
  out.push_back(random);
  return out;
}

TEST(DracoPositionsTest, WritesDracosBytes) {
  for (const Positions& p : Shapes()) {
    for (int bits : {0, 1, 7, 8, 11, 14, 15, 16, 20, 30}) {
      const std::string ours = EncodeDracoPositions(p, bits);
      for (bool entropy : {false, true}) {
        if (bits > 0 && entropy) continue;  // Draco's rANS: not ours
        for (int speed : {0, 7, 10}) {
          EXPECT_EQ(ours, DracoReference(p, bits, entropy, speed))
              << p.rows() << " points, " << bits << " bits, speed " << speed;
        }
      }
    }
  }
}

TEST(DracoPositionsTest, ReadsWhatDracoReads) {
  for (const Positions& p : Shapes()) {
    for (int bits : {0, 1, 8, 11, 15, 16, 20, 30}) {
      const std::string bytes = DracoReference(p, bits, false, 7);
      const std::optional<Positions> ours =
          DecodeDracoPositions(bytes, 1 << 21);
      ASSERT_TRUE(ours.has_value()) << p.rows() << " points, " << bits;
      // Bit for bit.
      const Positions theirs = DracoDecoded(bytes);
      ASSERT_EQ(ours->rows(), theirs.rows());
      EXPECT_EQ(0, std::memcmp(ours->data(), theirs.data(),
                               sizeof(float) * theirs.size()))
          << p.rows() << " points, " << bits << " bits";
    }
  }
}

TEST(DracoPositionsTest, LeavesEveryOtherLayoutToDraco) {
  const Positions& p = testing::IctNeutral().positions;
  const std::string good = EncodeDracoPositions(p, 15);
  ASSERT_TRUE(DecodeDracoPositions(good, 1 << 21).has_value());
  // Entropy coded, or with prediction: Draco's.
  EXPECT_FALSE(DecodeDracoPositions(DracoReference(p, 15, true, 7), 1 << 21));
  // Over the caller's point limit.
  EXPECT_FALSE(DecodeDracoPositions(good, p.rows() - 1));
  // Truncated anywhere, or with a byte more.
  for (size_t n : {size_t{0}, size_t{5}, size_t{22}, size_t{30},
                   good.size() - 17, good.size() - 1}) {
    EXPECT_FALSE(DecodeDracoPositions(good.substr(0, n), 1 << 21)) << n;
  }
  EXPECT_FALSE(DecodeDracoPositions(good + '\0', 1 << 21));
  // Out-of-range parameters: bits, bytes per value, a non-finite range.
  std::string bad = good;
  bad.back() = 31;
  EXPECT_FALSE(DecodeDracoPositions(bad, 1 << 21));
  bad = good;
  bad[25] = 5;  // bytes per value
  EXPECT_FALSE(DecodeDracoPositions(bad, 1 << 21));
  bad = good;
  const float inf = std::numeric_limits<float>::infinity();
  std::memcpy(bad.data() + bad.size() - 5, &inf, 4);
  EXPECT_FALSE(DecodeDracoPositions(bad, 1 << 21));
  // Every single-byte change of a small stream: declined or decoded, never
  // a read outside the bytes (run under ASan in the asan preset).
  Positions small(4, 3);
  small << 0, 0, 0, 1, 2, 3, -1, 0.5f, 2, 4, 4, 4;
  for (int bits : {0, 15}) {
    const std::string s = EncodeDracoPositions(small, bits);
    for (size_t i = 0; i < s.size(); ++i) {
      for (int v : {0x00, 0x01, 0x7f, 0x80, 0xff}) {
        std::string m = s;
        m[i] = static_cast<char>(v);
        const auto r = DecodeDracoPositions(m, 1 << 21);
        if (r.has_value()) {
          EXPECT_LE(r->rows(), 4 * 256 * 256 * 256);
        }
      }
    }
  }
}

TEST(DracoPositionsTest, TheCodecUsesItAndStaysStandard) {
  // EncodeDraco's fixed-width positions are Draco's bytes plus the trailer,
  // and DecodeDraco reads Draco's own.
  const Mesh& face = testing::IctNeutral();
  DracoEncodeOptions o;
  o.method = DracoMethod::kPositionsOnly;
  o.entropy_coding = false;
  auto bytes = EncodeDraco(face, o);
  ASSERT_TRUE(bytes.ok());
  const std::string reference = DracoReference(face.positions, 15, false, 7);
  ASSERT_EQ(bytes->size(), reference.size() + 16);
  EXPECT_EQ(bytes->substr(0, reference.size()), reference);
  auto back = DecodeDraco(reference);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->positions, DracoDecoded(reference));
}

}  // namespace
}  // namespace facetune
