#include "core/model/bundle.h"

#include <zlib.h>

#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "core/model/bundle.pb.h"
#include "core/util/compression.h"
#include "core/util/file.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/model/test_model.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

namespace fs = std::filesystem;
using ::facetune::testing::IctTestModel;

void ExpectContentsEqual(const BundleContents& a, const BundleContents& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.version, b.version);
  const BundleArchitecture &x = a.architecture, &y = b.architecture;
  EXPECT_EQ(x.channels, y.channels);
  EXPECT_EQ(x.content_dim, y.content_dim);
  EXPECT_EQ(x.style_dim, y.style_dim);
  EXPECT_EQ(x.hidden, y.hidden);
  EXPECT_EQ(x.mapping, y.mapping);
  EXPECT_EQ(x.spiral_length, y.spiral_length);
  EXPECT_EQ(x.spiral_dilation, y.spiral_dilation);
  EXPECT_EQ(x.hierarchy_levels, y.hierarchy_levels);
  EXPECT_EQ(x.hierarchy_factor, y.hierarchy_factor);
  EXPECT_EQ(x.linear_path, y.linear_path);
  EXPECT_EQ(x.identity_frames, y.identity_frames);
  EXPECT_EQ(x.identity_frames_level, y.identity_frames_level);
  EXPECT_EQ(x.residual, y.residual);
  EXPECT_TRUE(MeshesEqual(a.template_mesh, b.template_mesh));
  EXPECT_TRUE(a.hierarchy == b.hierarchy);
  EXPECT_TRUE(a.level_spirals == b.level_spirals);
  EXPECT_TRUE(a.mean == b.mean);
  EXPECT_TRUE(a.std == b.std);
  EXPECT_EQ(a.expressions, b.expressions);
  EXPECT_EQ(a.neutral_expression, b.neutral_expression);
  EXPECT_EQ(a.class_styles, b.class_styles);
  EXPECT_TRUE(a.generator_weights == b.generator_weights);
  EXPECT_EQ(a.training_config_json, b.training_config_json);
  EXPECT_EQ(a.evaluation_json, b.evaluation_json);
  ASSERT_EQ(a.split.has_value(), b.split.has_value());
  if (a.split) {
    EXPECT_EQ(a.split->test_fraction, b.split->test_fraction);
    EXPECT_EQ(a.split->val_fraction, b.split->val_fraction);
    EXPECT_EQ(a.split->seed, b.split->seed);
    EXPECT_EQ(a.split->train_subjects, b.split->train_subjects);
    EXPECT_EQ(a.split->val_subjects, b.split->val_subjects);
    EXPECT_EQ(a.split->test_subjects, b.split->test_subjects);
    EXPECT_EQ(a.split->dataset_fingerprint, b.split->dataset_fingerprint);
  }
}

BundleSplit ExampleSplit() {
  BundleSplit s;
  s.test_fraction = 0.25;
  s.val_fraction = 0.1;
  s.seed = 0x8000000000000007ull;  // all 64 bits travel
  s.train_subjects = {"subject_0001", "subject_0003", "subject_0004"};
  s.val_subjects = {"subject_0000", "subject_0005"};
  s.test_subjects = {"subject_0002"};
  s.dataset_fingerprint = "0123456789abcdef";
  return s;
}

std::string Serialized() {
  auto bytes = SerializeBundle(IctTestModel().contents);
  EXPECT_TRUE(bytes.ok()) << bytes.status();
  return bytes.ok() ? *bytes : std::string();
}

// The file layout, written independently of bundle.cc.
void PutLe(uint64_t v, int n, std::string* out) {
  for (int k = 0; k < n; ++k) out->push_back(static_cast<char>(v >> (8 * k)));
}
uint32_t Crc(const std::string& s) {
  return static_cast<uint32_t>(crc32(0L,
                                     reinterpret_cast<const Bytef*>(s.data()),
                                     static_cast<uInt>(s.size())));
}
std::string Frame(const std::string& payload, uint32_t format_version) {
  std::string out = "FTBUNDLE";
  PutLe(format_version, 4, &out);
  PutLe(payload.size(), 8, &out);
  out += payload;
  PutLe(Crc(out), 4, &out);
  return out;
}
uint32_t GetLe32(const char* p) {
  uint32_t v = 0;
  for (int k = 0; k < 4; ++k) {
    v |= static_cast<uint32_t>(static_cast<unsigned char>(p[k])) << (8 * k);
  }
  return v;
}
std::string PayloadOf(const std::string& bytes) {
  return bytes.substr(20, bytes.size() - 24);
}

TEST(BundleTest, LayoutIsAsDocumented) {
  const std::string bytes = Serialized();
  ASSERT_GT(bytes.size(), 24u);
  EXPECT_EQ(bytes.substr(0, 8), "FTBUNDLE");
  EXPECT_EQ(Frame(PayloadOf(bytes), kBundleFormatVersion), bytes);
  bundle::v1::ModelBundle message;
  ASSERT_TRUE(message.ParseFromString(PayloadOf(bytes)));
  EXPECT_EQ(message.name(), "test-ict");
  EXPECT_EQ(message.template_mesh().positions().xyz_size(), 6706 * 3);
}

// Bundles with float16 tensors are framed as version 2, and a frame whose
// version disagrees with its payload is refused (the weights check in
// FaceModel::Create is weight_precision_test.cc's).
TEST(BundleTest, Float16TensorsNeedFormatVersion2) {
  BundleContents c = IctTestModel().contents;
  c.float16_tensors = {"decoder.linear"};
  auto bytes = SerializeBundle(c);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  EXPECT_EQ(Frame(PayloadOf(*bytes), kBundleFormatVersionHalfWeights), *bytes);
  auto parsed = ParseBundle(*bytes);
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  EXPECT_EQ(parsed->float16_tensors, c.float16_tensors);
  auto v1 = ParseBundle(Frame(PayloadOf(*bytes), kBundleFormatVersion));
  EXPECT_EQ(v1.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(v1.status().message().find("does not match"), std::string::npos)
      << v1.status();
  auto v2 = ParseBundle(
      Frame(PayloadOf(Serialized()), kBundleFormatVersionHalfWeights));
  EXPECT_EQ(v2.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(BundleTest, RoundTripKeepsEveryField) {
  const BundleContents& c = IctTestModel().contents;
  auto parsed = ParseBundle(Serialized());
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  ExpectContentsEqual(c, *parsed);

  const std::string path = ::facetune::testing::TempDir() + "/m.ftb";
  ASSERT_TRUE(WriteBundle(path, c).ok());
  auto read = ReadBundle(path);
  ASSERT_TRUE(read.ok()) << read.status();
  ExpectContentsEqual(c, *read);

  // Our extensions' switches travel too.
  BundleContents ours = c;
  ours.architecture.linear_path = true;
  ours.architecture.identity_frames = true;
  ours.architecture.identity_frames_level = 2;
  ours.architecture.residual = true;
  auto bytes = SerializeBundle(ours);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  auto back = ParseBundle(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectContentsEqual(ours, *back);
}

TEST(BundleTest, ClassSupportRoundTripsAndIsSizeChecked) {
  BundleContents c = IctTestModel().contents;
  EXPECT_TRUE(c.class_support.empty());  // as in bundles before it
  const size_t v = static_cast<size_t>(c.template_mesh.num_vertices());
  c.class_support.resize(c.expressions.size() * v);
  for (size_t i = 0; i < c.class_support.size(); ++i) {
    c.class_support[i] = static_cast<uint8_t>(i * 7 % 256);
  }
  auto bytes = SerializeBundle(c);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  auto back = ParseBundle(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->class_support, c.class_support);
  c.class_support.pop_back();
  EXPECT_EQ(SerializeBundle(c).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(SerializeBundle(c).status().message()),
              ::testing::HasSubstr("class_support holds"));
}

TEST(BundleTest, SplitRoundTripsAndOldBundlesHaveNone) {
  // The test model, like every bundle written before the split was stored,
  // has none, and reads back without one.
  BundleContents c = IctTestModel().contents;
  ASSERT_FALSE(c.split.has_value());
  auto old = ParseBundle(Serialized());
  ASSERT_TRUE(old.ok()) << old.status();
  EXPECT_FALSE(old->split.has_value());
  bundle::v1::ModelBundle message;
  ASSERT_TRUE(message.ParseFromString(PayloadOf(Serialized())));
  EXPECT_FALSE(message.has_split());

  c.split = ExampleSplit();
  const std::string path = ::facetune::testing::TempDir() + "/split.ftb";
  ASSERT_TRUE(WriteBundle(path, c).ok());
  auto read = ReadBundle(path);
  ASSERT_TRUE(read.ok()) << read.status();
  ExpectContentsEqual(c, *read);
  ASSERT_TRUE(read->split.has_value());
  EXPECT_EQ(read->split->seed, 0x8000000000000007ull);
  EXPECT_EQ(read->split->val_subjects,
            (std::vector<std::string>{"subject_0000", "subject_0005"}));

  // An empty split (a validation fraction of 0, say) is still a split.
  c.split = BundleSplit();
  c.split->dataset_fingerprint = "00000000deadbeef";
  auto bytes = SerializeBundle(c);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  auto back = ParseBundle(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_TRUE(back->split.has_value());
  EXPECT_TRUE(back->split->val_subjects.empty());
}

TEST(BundleTest, InconsistentSplitsAreRejected) {
  const std::vector<std::pair<std::function<void(BundleSplit*)>, std::string>>
      cases = {
          {[](BundleSplit* s) { s->test_fraction = 1.5; },
           "split fraction 1.5 outside [0, 1]"},
          {[](BundleSplit* s) { s->val_fraction = -0.1; },
           "split fraction -0.1"},
          {[](BundleSplit* s) { s->test_subjects.push_back("subject_0001"); },
           "subject \"subject_0001\" twice in the split"},
          {[](BundleSplit* s) { s->val_subjects.push_back(""); },
           "empty subject id"},
          {[](BundleSplit* s) { s->dataset_fingerprint.clear(); },
           "split without a dataset fingerprint"},
      };
  for (const auto& [mutate, message] : cases) {
    BundleContents c = IctTestModel().contents;
    c.split = ExampleSplit();
    mutate(&*c.split);
    const absl::Status s = SerializeBundle(c).status();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << message;
    EXPECT_NE(s.message().find(message), std::string::npos) << s;
  }
}

TEST(BundleTest, WriteIsAtomicAndLeavesNoTemporary) {
  const std::string dir = ::facetune::testing::TempDir() + "/atomic";
  fs::create_directories(dir);
  const std::string path = dir + "/model.ftb";
  ASSERT_TRUE(WriteFileAtomically(path, "old").ok());
  ASSERT_TRUE(WriteBundle(path, IctTestModel().contents).ok());
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    names.push_back(e.path().filename().string());
  }
  EXPECT_EQ(names, std::vector<std::string>{"model.ftb"});
  EXPECT_TRUE(ReadBundle(path).ok());
  // A failed write (inconsistent contents) keeps the old file.
  BundleContents bad = IctTestModel().contents;
  bad.mean.resize(10, 3);
  EXPECT_EQ(WriteBundle(path, bad).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(ReadBundle(path).ok());
}

TEST(BundleTest, MissingFileIsNotFound) {
  auto r = ReadBundle(::facetune::testing::TempDir() + "/no-such.ftb");
  EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound) << r.status();
}

TEST(BundleTest, TruncationIsDataLoss) {
  const std::string bytes = Serialized();
  std::vector<size_t> lengths = {0, 1, 7, 8, 12, 19, 20, 23, 24, 25};
  for (size_t n = 100; n < bytes.size(); n += bytes.size() / 97) {
    lengths.push_back(n);
  }
  lengths.push_back(bytes.size() - 4);
  lengths.push_back(bytes.size() - 1);
  for (size_t n : lengths) {
    auto r = ParseBundle(bytes.substr(0, n));
    EXPECT_EQ(r.status().code(), absl::StatusCode::kDataLoss)
        << n << ": " << r.status();
  }
  auto r = ParseBundle(bytes.substr(0, bytes.size() / 2));
  EXPECT_NE(r.status().message().find("truncated"), std::string::npos)
      << r.status();
  EXPECT_NE(r.status().message().find(std::to_string(bytes.size() / 2)),
            std::string::npos)
      << r.status();
  EXPECT_EQ(ParseBundle(bytes + "x").status().code(),
            absl::StatusCode::kDataLoss);
}

TEST(BundleTest, EveryFlippedByteIsDataLoss) {
  const std::string bytes = Serialized();
  // Bytes 0..7 are the magic: flipping one makes it "not a bundle" (below).
  std::vector<size_t> positions;
  for (size_t i = 8; i < 64; ++i) positions.push_back(i);
  for (size_t i = 64; i < bytes.size(); i += bytes.size() / 301) {
    positions.push_back(i);
  }
  for (size_t i = bytes.size() - 8; i < bytes.size(); ++i) {
    positions.push_back(i);
  }
  for (size_t i : positions) {
    for (unsigned char mask : {0x01, 0x80}) {
      std::string b = bytes;
      b[i] = static_cast<char>(b[i] ^ mask);
      auto r = ParseBundle(b);
      EXPECT_EQ(r.status().code(), absl::StatusCode::kDataLoss)
          << "byte " << i << ": " << r.status();
    }
  }
  std::string b = bytes;
  b[1000] ^= 0x10;
  EXPECT_NE(ParseBundle(b).status().message().find("checksum mismatch"),
            std::string::npos);
}

TEST(BundleTest, WrongMagicIsNotABundle) {
  std::string bytes = Serialized();
  for (size_t i : {0, 3, 7}) {
    std::string b = bytes;
    b[i] ^= 0x20;
    auto r = ParseBundle(b);
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find("not a facetune model bundle"),
              std::string::npos)
        << r.status();
  }
  EXPECT_EQ(ParseBundle("# OBJ file\nv 0 0 0\n").status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(BundleTest, FutureFormatVersionIsRejected) {
  const std::string b = Frame(PayloadOf(Serialized()), 4);
  auto r = ParseBundle(b);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("format version 4"), std::string::npos)
      << r.status();
  EXPECT_NE(r.status().message().find("reads versions 1 to 3"),
            std::string::npos)
      << r.status();
}

// Format 3: the payload is one .xz stream of the message with its weights
// in 4-byte planes; it reads back to the same contents, flagged compressed.
TEST(BundleTest, CompressedBundlesAreVersion3AndRoundTrip) {
  BundleContents c = IctTestModel().contents;
  c.compressed = true;
  auto bytes = SerializeBundle(c);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  EXPECT_EQ(GetLe32(bytes->data() + 8), kBundleFormatVersionCompressed);
  const std::string payload = PayloadOf(*bytes);
  EXPECT_EQ(payload.substr(0, 6), std::string("\xfd"
                                              "7zXZ\0",
                                              6));
  auto inner = XzDecompress(payload, size_t{1} << 31);
  ASSERT_TRUE(inner.ok()) << inner.status();
  bundle::v1::ModelBundle message;
  ASSERT_TRUE(message.ParseFromString(*inner));
  EXPECT_EQ(message.generator_weights(),
            SplitBytePlanes(c.generator_weights, 4));
  EXPECT_LT(bytes->size(), Serialized().size());
  auto parsed = ParseBundle(*bytes);
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  EXPECT_TRUE(parsed->compressed);
  EXPECT_EQ(parsed->generator_weights, c.generator_weights);
  EXPECT_EQ(parsed->template_mesh.positions, c.template_mesh.positions);
  EXPECT_EQ(parsed->hierarchy, c.hierarchy);
  EXPECT_EQ(parsed->expressions, c.expressions);
  EXPECT_FALSE(ParseBundle(Serialized())->compressed);
  // Written again, the same bytes.
  EXPECT_EQ(*SerializeBundle(*parsed), *bytes);
}

// A compressed payload that does not decompress (under a valid CRC, as a
// writer's bug would make it) is DataLoss naming the compression; an
// uncompressed payload framed as version 3 is too.
TEST(BundleTest, BadCompressedPayloadsAreDataLoss) {
  BundleContents c = IctTestModel().contents;
  c.compressed = true;
  std::string payload = PayloadOf(*SerializeBundle(c));
  std::string cut = payload.substr(0, payload.size() / 2);
  for (const std::string& bad :
       {cut, PayloadOf(Serialized()), payload + "tail"}) {
    auto r = ParseBundle(Frame(bad, kBundleFormatVersionCompressed));
    EXPECT_EQ(r.status().code(), absl::StatusCode::kDataLoss) << r.status();
    EXPECT_NE(r.status().message().find("compressed payload"),
              std::string::npos)
        << r.status();
  }
}

TEST(BundleTest, GarbagePayloadUnderValidCrcIsInvalidArgument) {
  auto r = ParseBundle(Frame(std::string("\xff\xff\xff\xff\x0f", 5), 1));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("protobuf"), std::string::npos)
      << r.status();
}

struct Mutation {
  const char* name;
  std::function<void(bundle::v1::ModelBundle*)> apply;
  const char* message;  // expected in the error
};

TEST(BundleTest, InconsistentContentsUnderValidCrcAreInvalidArgument) {
  const std::string payload = PayloadOf(Serialized());
  const std::vector<Mutation> mutations = {
      {"mean rows",
       [](auto* m) { m->mutable_mean()->mutable_xyz()->Truncate(300); },
       "mean has 100 rows, the template has 6706 vertices"},
      {"std rows", [](auto* m) { m->mutable_std()->add_xyz(1.0f); },
       "not a multiple of 3"},
      {"std zero", [](auto* m) { m->mutable_std()->set_xyz(5, 0.0f); },
       "std of vertex 1"},
      {"template vertices",
       [](auto* m) {
         m->mutable_template_mesh()
             ->mutable_positions()
             ->mutable_xyz()
             ->Truncate(6000 * 3);
       },
       "mean has 6706 rows, the template has 6000 vertices"},
      {"class styles count",
       [](auto* m) { m->mutable_class_styles()->RemoveLast(); },
       "2 class styles for 3 expressions"},
      {"style_dim",
       [](auto* m) { m->mutable_class_styles(1)->add_values(0.0f); },
       "has 5 values, style_dim is 4"},
      {"architecture style_dim",
       [](auto* m) { m->mutable_architecture()->set_style_dim(5); },
       "style_dim is 5"},
      {"neutral index", [](auto* m) { m->set_neutral_expression(3); },
       "neutral expression index 3 outside [0, 3)"},
      {"negative neutral", [](auto* m) { m->set_neutral_expression(-1); },
       "neutral expression index -1"},
      {"empty weights", [](auto* m) { m->clear_generator_weights(); },
       "empty generator weights"},
      {"spiral count",
       [](auto* m) { m->mutable_level_spirals()->RemoveLast(); },
       "4 spiral sets for a hierarchy of 4 levels"},
      {"duplicate expression", [](auto* m) { m->set_expressions(2, "smile"); },
       "duplicate expression"},
      {"no name", [](auto* m) { m->clear_name(); }, "empty model name"},
      {"frames without the linear path",
       [](auto* m) { m->mutable_architecture()->set_identity_frames(true); },
       "identity frames on level 1 need the linear path"},
      {"frames level",
       [](auto* m) {
         m->mutable_architecture()->set_linear_path(true);
         m->mutable_architecture()->set_identity_frames(true);
         m->mutable_architecture()->set_identity_frames_level(5);
       },
       "level in [0, 4]"},
      {"version", [](auto* m) { m->set_version(0); }, "model version 0"},
  };
  for (const Mutation& mu : mutations) {
    bundle::v1::ModelBundle m;
    ASSERT_TRUE(m.ParseFromString(payload));
    mu.apply(&m);
    auto r = ParseBundle(Frame(m.SerializeAsString(), 1));
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument)
        << mu.name << ": " << r.status();
    EXPECT_NE(r.status().message().find(mu.message), std::string::npos)
        << mu.name << ": " << r.status();
  }
}

TEST(BundleTest, SerializeRejectsInconsistentContents) {
  BundleContents c = IctTestModel().contents;
  c.class_styles.pop_back();
  EXPECT_EQ(SerializeBundle(c).status().code(),
            absl::StatusCode::kInvalidArgument);
  c = IctTestModel().contents;
  c.generator_weights.clear();
  EXPECT_EQ(SerializeBundle(c).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(BundleTest, ReadErrorsNameThePath) {
  const std::string path = ::facetune::testing::TempDir() + "/trunc.ftb";
  const std::string bytes = Serialized();
  ASSERT_TRUE(WriteFileAtomically(path, bytes.substr(0, 500)).ok());
  auto r = ReadBundle(path);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(r.status().message().find(path), std::string::npos) << r.status();
}

}  // namespace
}  // namespace facetune
