#include "core/model/bundle.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <set>
#include <string_view>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "core/model/bundle.pb.h"
#include "core/util/compression.h"
#include "core/util/crc32.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

namespace pb = ::facetune::bundle::v1;

constexpr char kMagic[8] = {'F', 'T', 'B', 'U', 'N', 'D', 'L', 'E'};
constexpr size_t kHeaderBytes = 8 + 4 + 8;
constexpr size_t kTrailerBytes = 4;
// protobuf refuses messages of 2 GiB or more.
constexpr uint64_t kMaxPayloadBytes = (uint64_t{1} << 31) - 1;

void PutLe(uint64_t v, int n, std::string* out) {
  for (int k = 0; k < n; ++k) out->push_back(static_cast<char>(v >> (8 * k)));
}

uint64_t GetLe(const char* p, int n) {
  uint64_t v = 0;
  for (int k = 0; k < n; ++k) {
    v |= static_cast<uint64_t>(static_cast<unsigned char>(p[k])) << (8 * k);
  }
  return v;
}

// ---- contents <-> protobuf --------------------------------------------------

void ToProto(const Positions& p, pb::Positions* out) {
  auto* xyz = out->mutable_xyz();
  xyz->Resize(static_cast<int>(p.size()), 0.0f);
  std::copy(p.data(), p.data() + p.size(), xyz->mutable_data());
}

absl::Status FromProto(const pb::Positions& p, const char* what,
                       Positions* out) {
  if (p.xyz_size() % 3 != 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        what, ": ", p.xyz_size(), " floats is not a multiple of 3"));
  }
  out->resize(p.xyz_size() / 3, 3);
  std::copy(p.xyz().begin(), p.xyz().end(), out->data());
  return absl::OkStatus();
}

void ToProto(const BundleContents& c, pb::ModelBundle* b) {
  b->set_name(c.name);
  b->set_version(c.version);
  const BundleArchitecture& a = c.architecture;
  pb::Architecture* pa = b->mutable_architecture();
  for (int64_t ch : a.channels) pa->add_channels(ch);
  pa->set_content_dim(a.content_dim);
  pa->set_style_dim(a.style_dim);
  pa->set_hidden(a.hidden);
  for (int64_t m : a.mapping) pa->add_mapping(m);
  pa->set_spiral_length(a.spiral_length);
  pa->set_spiral_dilation(a.spiral_dilation);
  pa->set_hierarchy_levels(a.hierarchy_levels);
  pa->set_hierarchy_factor(a.hierarchy_factor);
  pa->set_linear_path(a.linear_path);
  pa->set_identity_frames(a.identity_frames);
  pa->set_identity_frames_level(a.identity_frames_level);
  pa->set_residual(a.residual);
  ToProto(c.template_mesh.positions,
          b->mutable_template_mesh()->mutable_positions());
  const Triangles& t = c.template_mesh.triangles;
  auto* tri = b->mutable_template_mesh()->mutable_triangles();
  tri->Resize(static_cast<int>(t.size()), 0);
  std::copy(t.data(), t.data() + t.size(), tri->mutable_data());
  b->set_hierarchy(c.hierarchy);
  for (const std::string& s : c.level_spirals) b->add_level_spirals(s);
  ToProto(c.mean, b->mutable_mean());
  ToProto(c.std, b->mutable_std());
  for (const std::string& e : c.expressions) b->add_expressions(e);
  b->set_neutral_expression(c.neutral_expression);
  for (const std::vector<float>& s : c.class_styles) {
    b->add_class_styles()->mutable_values()->Add(s.begin(), s.end());
  }
  b->set_generator_weights(c.generator_weights);
  for (const std::string& t : c.float16_tensors) b->add_float16_tensors(t);
  b->set_class_support(
      std::string(c.class_support.begin(), c.class_support.end()));
  b->set_training_config_json(c.training_config_json);
  b->set_evaluation_json(c.evaluation_json);
  if (c.split) {
    const BundleSplit& s = *c.split;
    pb::DataSplit* ps = b->mutable_split();
    ps->set_test_fraction(s.test_fraction);
    ps->set_val_fraction(s.val_fraction);
    ps->set_seed(s.seed);
    for (const std::string& id : s.train_subjects) ps->add_train_subjects(id);
    for (const std::string& id : s.val_subjects) ps->add_val_subjects(id);
    for (const std::string& id : s.test_subjects) ps->add_test_subjects(id);
    ps->set_dataset_fingerprint(s.dataset_fingerprint);
  }
}

std::optional<BundleSplit> FromProto(const pb::ModelBundle& b) {
  if (!b.has_split()) return std::nullopt;
  const pb::DataSplit& ps = b.split();
  BundleSplit s;
  s.test_fraction = ps.test_fraction();
  s.val_fraction = ps.val_fraction();
  s.seed = ps.seed();
  s.train_subjects.assign(ps.train_subjects().begin(),
                          ps.train_subjects().end());
  s.val_subjects.assign(ps.val_subjects().begin(), ps.val_subjects().end());
  s.test_subjects.assign(ps.test_subjects().begin(), ps.test_subjects().end());
  s.dataset_fingerprint = ps.dataset_fingerprint();
  return s;
}

absl::Status FromProto(pb::ModelBundle* b, BundleContents* c) {
  c->name = std::move(*b->mutable_name());
  c->version = b->version();
  const pb::Architecture& pa = b->architecture();
  BundleArchitecture& a = c->architecture;
  a.channels.assign(pa.channels().begin(), pa.channels().end());
  a.content_dim = pa.content_dim();
  a.style_dim = pa.style_dim();
  a.hidden = pa.hidden();
  a.mapping.assign(pa.mapping().begin(), pa.mapping().end());
  a.spiral_length = pa.spiral_length();
  a.spiral_dilation = pa.spiral_dilation();
  a.hierarchy_levels = pa.hierarchy_levels();
  a.hierarchy_factor = pa.hierarchy_factor();
  a.linear_path = pa.linear_path();
  a.identity_frames = pa.identity_frames();
  a.identity_frames_level = pa.identity_frames_level();
  a.residual = pa.residual();
  RETURN_IF_ERROR(FromProto(b->template_mesh().positions(),
                            "template positions", &c->template_mesh.positions));
  const auto& tri = b->template_mesh().triangles();
  if (tri.size() % 3 != 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "template triangles: ", tri.size(), " indices is not a multiple of 3"));
  }
  c->template_mesh.triangles.resize(tri.size() / 3, 3);
  std::copy(tri.begin(), tri.end(), c->template_mesh.triangles.data());
  c->hierarchy = std::move(*b->mutable_hierarchy());
  c->level_spirals.clear();
  for (std::string& s : *b->mutable_level_spirals()) {
    c->level_spirals.push_back(std::move(s));
  }
  RETURN_IF_ERROR(FromProto(b->mean(), "mean", &c->mean));
  RETURN_IF_ERROR(FromProto(b->std(), "std", &c->std));
  c->expressions.clear();
  for (std::string& e : *b->mutable_expressions()) {
    c->expressions.push_back(std::move(e));
  }
  c->neutral_expression = b->neutral_expression();
  c->class_styles.clear();
  for (const pb::StyleCode& s : b->class_styles()) {
    c->class_styles.emplace_back(s.values().begin(), s.values().end());
  }
  c->generator_weights = std::move(*b->mutable_generator_weights());
  c->float16_tensors.assign(b->float16_tensors().begin(),
                            b->float16_tensors().end());
  c->class_support.assign(b->class_support().begin(), b->class_support().end());
  c->training_config_json = std::move(*b->mutable_training_config_json());
  c->evaluation_json = std::move(*b->mutable_evaluation_json());
  c->split = FromProto(*b);
  return absl::OkStatus();
}

// ---- consistency ------------------------------------------------------------

absl::Status Inconsistent(absl::string_view what) {
  return absl::InvalidArgumentError(
      absl::StrCat("inconsistent bundle contents: ", what));
}

absl::Status ValidateArchitecture(const BundleArchitecture& a) {
  if (a.channels.empty()) return Inconsistent("architecture has no channels");
  for (int64_t ch : a.channels) {
    if (ch <= 0) {
      return Inconsistent(absl::StrCat("architecture channel width ", ch));
    }
  }
  for (int64_t m : a.mapping) {
    if (m <= 0) {
      return Inconsistent(absl::StrCat("architecture mapping width ", m));
    }
  }
  if (a.content_dim <= 0 || a.style_dim <= 0 || a.hidden <= 0) {
    return Inconsistent(absl::StrCat("architecture content_dim ", a.content_dim,
                                     ", style_dim ", a.style_dim, ", hidden ",
                                     a.hidden, " (all must be > 0)"));
  }
  if (a.spiral_length < 1 || a.spiral_dilation < 1) {
    return Inconsistent(absl::StrCat("spiral length ", a.spiral_length,
                                     ", dilation ", a.spiral_dilation,
                                     " (both must be >= 1)"));
  }
  if (a.hierarchy_factor < 1 ||
      a.hierarchy_levels < static_cast<int32_t>(a.channels.size())) {
    return Inconsistent(absl::StrCat(
        "hierarchy of ", a.hierarchy_levels, " levels (factor ",
        a.hierarchy_factor, ") for ", a.channels.size(), " channel levels"));
  }
  if (a.identity_frames && (!a.linear_path || a.identity_frames_level < 0 ||
                            a.identity_frames_level > a.hierarchy_levels)) {
    return Inconsistent(absl::StrCat(
        "identity frames on level ", a.identity_frames_level,
        " need the linear path and a level in [0, ", a.hierarchy_levels, "]"));
  }
  return absl::OkStatus();
}

absl::Status ValidateStats(const Positions& p, const char* what, int64_t v,
                           bool positive) {
  if (p.rows() != v) {
    return Inconsistent(absl::StrCat(
        what, " has ", p.rows(), " rows, the template has ", v, " vertices"));
  }
  for (int64_t i = 0; i < p.size(); ++i) {
    const float x = p.data()[i];
    if (!std::isfinite(x) || (positive && !(x > 0.0f))) {
      return Inconsistent(absl::StrCat(
          what, " of vertex ", i / 3, " is ", x,
          positive ? " (must be finite and > 0)" : " (must be finite)"));
    }
  }
  return absl::OkStatus();
}

absl::Status ValidateSplit(const BundleSplit& s) {
  for (const double f : {s.test_fraction, s.val_fraction}) {
    if (!(f >= 0 && f <= 1)) {
      return Inconsistent(
          absl::StrCat("split fraction ", f, " outside [0, 1]"));
    }
  }
  std::set<absl::string_view> ids;
  for (const auto* part :
       {&s.train_subjects, &s.val_subjects, &s.test_subjects}) {
    for (const std::string& id : *part) {
      if (id.empty()) return Inconsistent("empty subject id in the split");
      if (!ids.insert(id).second) {
        return Inconsistent(
            absl::StrCat("subject \"", id, "\" twice in the split"));
      }
    }
  }
  if (s.dataset_fingerprint.empty()) {
    return Inconsistent("split without a dataset fingerprint");
  }
  return absl::OkStatus();
}

absl::Status ValidateContents(const BundleContents& c) {
  if (c.name.empty()) return Inconsistent("empty model name");
  if (c.version < 1) {
    return Inconsistent(absl::StrCat("model version ", c.version, " (< 1)"));
  }
  RETURN_IF_ERROR(ValidateArchitecture(c.architecture));
  const int64_t v = c.template_mesh.num_vertices();
  if (v == 0 || c.template_mesh.num_faces() == 0) {
    return Inconsistent("empty template mesh");
  }
  RETURN_IF_ERROR(ValidateStats(c.mean, "mean", v, /*positive=*/false));
  RETURN_IF_ERROR(ValidateStats(c.std, "std", v, /*positive=*/true));
  for (int64_t i = 0; i < c.template_mesh.triangles.size(); ++i) {
    const int32_t k = c.template_mesh.triangles.data()[i];
    if (k < 0 || k >= v) {
      return Inconsistent(absl::StrCat("template triangle ", i / 3,
                                       " has vertex ", k, " outside [0, ", v,
                                       ")"));
    }
  }
  if (c.hierarchy.empty()) return Inconsistent("empty hierarchy");
  const size_t levels = static_cast<size_t>(c.architecture.hierarchy_levels);
  if (c.level_spirals.size() != levels + 1) {
    return Inconsistent(absl::StrCat(c.level_spirals.size(),
                                     " spiral sets for a hierarchy of ", levels,
                                     " levels (need ", levels + 1, ")"));
  }
  if (c.expressions.empty()) return Inconsistent("no expression classes");
  std::set<absl::string_view> names;
  for (const std::string& e : c.expressions) {
    if (e.empty()) return Inconsistent("empty expression name");
    if (!names.insert(e).second) {
      return Inconsistent(absl::StrCat("duplicate expression \"", e, "\""));
    }
  }
  if (c.class_styles.size() != c.expressions.size()) {
    return Inconsistent(absl::StrCat(c.class_styles.size(),
                                     " class styles for ", c.expressions.size(),
                                     " expressions"));
  }
  for (size_t i = 0; i < c.class_styles.size(); ++i) {
    const auto& s = c.class_styles[i];
    if (static_cast<int64_t>(s.size()) != c.architecture.style_dim) {
      return Inconsistent(absl::StrCat(
          "class style of \"", c.expressions[i], "\" has ", s.size(),
          " values, style_dim is ", c.architecture.style_dim));
    }
    for (float x : s) {
      if (!std::isfinite(x)) {
        return Inconsistent(absl::StrCat("class style of \"", c.expressions[i],
                                         "\" is not finite"));
      }
    }
  }
  if (!c.class_support.empty() &&
      c.class_support.size() !=
          c.expressions.size() *
              static_cast<size_t>(c.template_mesh.num_vertices())) {
    return Inconsistent(
        absl::StrCat("class_support holds ", c.class_support.size(),
                     " weights for ", c.expressions.size(), " classes x ",
                     c.template_mesh.num_vertices(), " vertices"));
  }
  if (c.neutral_expression < 0 ||
      c.neutral_expression >= static_cast<int32_t>(c.expressions.size())) {
    return Inconsistent(absl::StrCat("neutral expression index ",
                                     c.neutral_expression, " outside [0, ",
                                     c.expressions.size(), ")"));
  }
  if (c.generator_weights.empty())
    return Inconsistent("empty generator weights");
  return c.split ? ValidateSplit(*c.split) : absl::OkStatus();
}

absl::Status WithPath(const std::string& path, const absl::Status& s) {
  if (s.ok()) return s;
  return absl::Status(s.code(), absl::StrCat(path, ": ", s.message()));
}

// The frame's format version of `c`.
uint32_t FormatVersion(const BundleContents& c) {
  if (c.compressed) return kBundleFormatVersionCompressed;
  return c.float16_tensors.empty() ? kBundleFormatVersion
                                   : kBundleFormatVersionHalfWeights;
}

// Format 3's weights: 4-byte planes (float32 and pairs of float16 values;
// the torch archive aligns every tensor's data to 64 bytes).
constexpr int kWeightPlaneWidth = 4;

// The payload bytes of `message` in format `format`.
absl::StatusOr<std::string> EncodePayload(pb::ModelBundle& message,
                                          uint32_t format) {
  if (format == kBundleFormatVersionCompressed) {
    message.set_generator_weights(
        SplitBytePlanes(message.generator_weights(), kWeightPlaneWidth));
  }
  const size_t size = message.ByteSizeLong();
  if (size > kMaxPayloadBytes) {
    return absl::InvalidArgumentError(absl::StrCat(
        "bundle payload of ", size, " bytes exceeds the 2 GiB limit"));
  }
  std::string bytes(size, '\0');
  if (!message.SerializeToArray(bytes.data(), static_cast<int>(size))) {
    return absl::InternalError("protobuf serialization of the bundle failed");
  }
  if (format != kBundleFormatVersionCompressed) return bytes;
  return XzCompress(bytes);
}

// The message in payload bytes of format `format` (checked to be one this
// build reads).
absl::Status DecodePayload(std::string_view payload, uint32_t format,
                           pb::ModelBundle* message) {
  std::string decompressed;
  if (format == kBundleFormatVersionCompressed) {
    absl::StatusOr<std::string> d = XzDecompress(payload, kMaxPayloadBytes);
    if (!d.ok()) {
      return absl::DataLossError(absl::StrCat(
          "corrupt bundle: the compressed payload: ", d.status().message()));
    }
    decompressed = *std::move(d);
    payload = decompressed;
  }
  if (!message->ParseFromArray(payload.data(),
                               static_cast<int>(payload.size()))) {
    return absl::InvalidArgumentError(
        "bundle payload is not a valid facetune.bundle.v1.ModelBundle "
        "protobuf");
  }
  if (format == kBundleFormatVersionCompressed) {
    message->set_generator_weights(
        JoinBytePlanes(message->generator_weights(), kWeightPlaneWidth));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ValidateBundle(const BundleContents& contents) {
  return ValidateContents(contents);
}

absl::StatusOr<std::string> SerializeBundle(const BundleContents& contents) {
  RETURN_IF_ERROR(ValidateContents(contents));
  pb::ModelBundle message;
  ToProto(contents, &message);
  const uint32_t format = FormatVersion(contents);
  ASSIGN_OR_RETURN(const std::string payload, EncodePayload(message, format));
  std::string out;
  out.reserve(kHeaderBytes + payload.size() + kTrailerBytes);
  out.append(kMagic, sizeof(kMagic));
  PutLe(format, 4, &out);
  PutLe(payload.size(), 8, &out);
  out.append(payload);
  PutLe(Crc32(out.data(), out.size()), 4, &out);
  return out;
}

absl::StatusOr<BundleContents> ParseBundle(const std::string& bytes) {
  const size_t n = bytes.size();
  // Magic first: a foreign file is "not a bundle", whatever else is wrong.
  if (std::memcmp(bytes.data(), kMagic, std::min(n, sizeof(kMagic))) != 0) {
    return absl::InvalidArgumentError(
        "not a facetune model bundle (no \"FTBUNDLE\" magic)");
  }
  if (n < kHeaderBytes + kTrailerBytes) {
    return absl::DataLossError(absl::StrCat(
        "truncated bundle: ", n, " bytes, the header and checksum alone take ",
        kHeaderBytes + kTrailerBytes));
  }
  const uint32_t format = static_cast<uint32_t>(GetLe(bytes.data() + 8, 4));
  const uint64_t payload = GetLe(bytes.data() + 12, 8);
  const uint64_t have = n - kHeaderBytes - kTrailerBytes;
  if (payload != have) {
    // Compare without forming header + payload (which may overflow).
    return absl::DataLossError(
        payload > have
            ? absl::StrCat("truncated bundle: the header announces a ", payload,
                           "-byte payload, the data holds ", have,
                           " payload bytes (", n, " bytes in all)")
            : absl::StrCat("corrupt bundle: the header announces a ", payload,
                           "-byte payload, the data holds ", have,
                           " payload bytes (", n, " bytes in all)"));
  }
  const size_t body = n - kTrailerBytes;
  const uint32_t stored = static_cast<uint32_t>(GetLe(bytes.data() + body, 4));
  const uint32_t actual = Crc32(bytes.data(), body);
  if (stored != actual) {
    return absl::DataLossError(
        absl::StrCat("corrupt bundle: checksum mismatch (stored CRC-32 ",
                     stored, ", computed ", actual, ")"));
  }
  if (format != kBundleFormatVersion &&
      format != kBundleFormatVersionHalfWeights &&
      format != kBundleFormatVersionCompressed) {
    return absl::InvalidArgumentError(
        absl::StrCat("unsupported bundle format version ", format,
                     "; this build reads versions ", kBundleFormatVersion,
                     " to ", kBundleFormatVersionCompressed));
  }
  if (payload > kMaxPayloadBytes) {
    return absl::InvalidArgumentError(absl::StrCat(
        "bundle payload of ", payload, " bytes exceeds the 2 GiB limit"));
  }
  pb::ModelBundle message;
  RETURN_IF_ERROR(
      DecodePayload(std::string_view(bytes.data() + kHeaderBytes, payload),
                    format, &message));
  BundleContents contents;
  RETURN_IF_ERROR(FromProto(&message, &contents));
  contents.compressed = format == kBundleFormatVersionCompressed;
  if (FormatVersion(contents) != format) {
    return absl::InvalidArgumentError(absl::StrCat(
        "bundle format version ", format, " does not match its weights (",
        contents.float16_tensors.size(), " float16 tensors)"));
  }
  RETURN_IF_ERROR(ValidateContents(contents));
  return contents;
}

absl::Status WriteBundle(const std::string& path,
                         const BundleContents& contents) {
  ASSIGN_OR_RETURN(std::string bytes, SerializeBundle(contents));
  return WriteFileAtomically(path, bytes);
}

absl::StatusOr<BundleContents> ReadBundle(const std::string& path) {
  // File errors (NotFound, ...) already name the path.
  ASSIGN_OR_RETURN(std::string bytes, ReadFileToString(path));
  absl::StatusOr<BundleContents> contents = ParseBundle(bytes);
  if (!contents.ok()) return WithPath(path, contents.status());
  return contents;
}

}  // namespace facetune
