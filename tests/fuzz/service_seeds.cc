// WriteServiceSeeds (service_fuzz.h): valid requests of every RPC over the
// tiny bundle's template, in every form the API takes (positions only or full
// meshes, quantized or raw, with and without the checksum trailer; every
// oneof case; both tiny versions), so that the fuzzer starts past the parser
// and the Draco decoder, inside the model. No libtorch here: the seeds depend
// only on the template, the faces and the codes below.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/draco_codec.h"
#include "facetune/v1/facetune.pb.h"
#include "tests/fuzz/service_fuzz.h"
#include "tests/fuzz/tiny_bundle.h"

namespace facetune::fuzzing {
namespace {

namespace fs = std::filesystem;

struct MeshForm {
  DracoMethod method = DracoMethod::kPositionsOnly;
  int bits = kDefaultPositionBits;
  bool checksum = true;
};
constexpr MeshForm kWire{};
constexpr MeshForm kRaw{DracoMethod::kPositionsOnly, 0, false};
constexpr MeshForm kFull{DracoMethod::kEdgebreaker, 11, true};
constexpr MeshForm kSequential{DracoMethod::kSequential, 14, false};

class SeedWriter {
 public:
  explicit SeedWriter(std::string dir)
      : dir_(std::move(dir)), template_(TinyTemplate()), faces_(TinyFaces()) {}

  // Face k (0 .. 3) of TinyFaces as a Mesh message.
  v1::Mesh Face(int k, MeshForm form = kWire) {
    return Encoded(faces_[k], form);
  }

  // Face k with every x at `x` and every y at -`x`.
  v1::Mesh FarFace(int k, float x) {
    Positions p = faces_[k];
    p.col(0).setConstant(x);
    p.col(1).setConstant(-x);
    return Encoded(p, kRaw);
  }

  v1::Mesh Encoded(const Positions& positions, MeshForm form) {
    Mesh mesh;
    mesh.positions = positions;
    if (form.method != DracoMethod::kPositionsOnly) {
      mesh.triangles = template_.triangles;
    }
    DracoEncodeOptions o;
    o.method = form.method;
    o.position_bits = form.bits;
    o.checksum = form.checksum;
    absl::StatusOr<std::string> bytes = EncodeDraco(mesh, o);
    if (!bytes.ok()) {
      std::fprintf(stderr, "EncodeDraco: %s\n",
                   bytes.status().ToString().c_str());
      ok_ = false;
      return {};
    }
    v1::Mesh m;
    m.set_draco(*std::move(bytes));
    return m;
  }

  void Write(int rpc, const std::string& name,
             const google::protobuf::Message& request) {
    const fs::path dir = fs::path(dir_) / kRpcNames[rpc];
    std::error_code ec;
    fs::create_directories(dir, ec);
    std::string bytes(1, static_cast<char>(rpc));
    request.AppendToString(&bytes);
    std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
    out << bytes;
    if (ec || !out.good()) {
      std::fprintf(stderr, "cannot write %s\n", (dir / name).c_str());
      ok_ = false;
    }
    ++written_;
  }

  int result() const { return ok_ ? written_ : -1; }

 private:
  std::string dir_;
  Mesh template_;
  std::vector<Positions> faces_;
  bool ok_ = true;
  int written_ = 0;
};

void SetModel(v1::ModelRef* ref, int64_t version) {
  ref->set_name(kTinyModelName);
  ref->set_version(version);
}

void SetValues(google::protobuf::RepeatedField<float>* out,
               std::initializer_list<float> values) {
  out->Add(values.begin(), values.end());
}

void SetCodes(v1::Codes* c, float shift) {
  SetValues(c->mutable_content(), {0.3f + shift, -0.1f, 0.7f, -0.4f});
  SetValues(c->mutable_style(), {1.0f, -0.5f - shift, 0.25f, 0.1f});
}

void EncodeSeeds(SeedWriter& w) {
  v1::EncodeRequest q;
  SetModel(q.mutable_model(), 0);
  *q.add_meshes() = w.Face(0);
  w.Write(0, "one-wire", q);
  q.Clear();
  SetModel(q.mutable_model(), 2);
  *q.add_meshes() = w.Face(1, kRaw);
  *q.add_meshes() = w.Face(2, kRaw);
  w.Write(0, "batch-raw-unsealed", q);
  q.Clear();
  SetModel(q.mutable_model(), 1);
  *q.add_meshes() = w.Face(3, kFull);
  *q.add_meshes() = w.Face(1, kSequential);
  w.Write(0, "full-edgebreaker-sequential", q);
}

void DecodeSeeds(SeedWriter& w) {
  v1::DecodeRequest q;
  SetModel(q.mutable_model(), 1);
  SetCodes(q.add_codes(), 0.0f);
  w.Write(1, "one", q);
  q.Clear();
  SetModel(q.mutable_model(), 2);
  SetCodes(q.add_codes(), 0.0f);
  SetCodes(q.add_codes(), 1.5f);
  q.mutable_output()->set_position_bits(0);
  q.mutable_output()->set_full_mesh(true);
  w.Write(1, "batch-raw-full", q);
  q.Clear();
  SetModel(q.mutable_model(), 0);
  SetCodes(q.add_codes(), -2.0f);
  q.mutable_output()->set_position_bits(12);
  q.mutable_output()->set_full_mesh(true);
  q.mutable_output()->set_compact(true);
  w.Write(1, "compact-full", q);
}

void TransferSeeds(SeedWriter& w) {
  v1::TransferRequest q;
  SetModel(q.mutable_model(), 1);
  *q.add_contents() = w.Face(0);
  q.mutable_style()->set_expression("smile");
  w.Write(2, "expression", q);
  q.Clear();
  SetModel(q.mutable_model(), 2);
  *q.add_contents() = w.Face(1, kRaw);
  SetValues(q.mutable_style()->mutable_code()->mutable_values(),
            {-1.0f, 0.5f, 0.3f, -0.2f});
  q.set_alpha(0.5f);
  SetValues(q.mutable_neutral()->mutable_code()->mutable_values(),
            {0.1f, -0.2f, 0.05f, 0.3f});
  q.set_return_codes(true);
  w.Write(2, "code-alpha-neutral-code", q);
  q.Clear();
  SetModel(q.mutable_model(), 2);
  *q.add_contents() = w.Face(1);
  *q.add_contents() = w.Face(2, kFull);
  *q.mutable_style()->mutable_mesh() = w.Face(3);
  q.set_alpha(1.5f);
  *q.mutable_neutral()->mutable_face() = w.Face(0);
  q.mutable_output()->set_compact(true);
  w.Write(2, "mesh-neutral-face", q);
  q.Clear();
  SetModel(q.mutable_model(), 2);
  *q.add_contents() = w.Face(2);
  *q.mutable_style()->mutable_change()->mutable_face() = w.Face(3);
  *q.mutable_style()->mutable_change()->mutable_neutral() = w.Face(0, kRaw);
  q.mutable_style()->mutable_change()->set_support_mm(0.5f);
  q.set_alpha(0.8f);
  w.Write(2, "change", q);
}

void NeutralizeSeeds(SeedWriter& w) {
  v1::NeutralizeRequest q;
  SetModel(q.mutable_model(), 1);
  *q.add_meshes() = w.Face(1);
  w.Write(3, "class-neutral", q);
  q.Clear();
  SetModel(q.mutable_model(), 2);
  *q.add_meshes() = w.Face(2);
  *q.add_meshes() = w.Face(3, kSequential);
  *q.mutable_neutral()->mutable_face() = w.Face(0);
  q.mutable_output()->set_full_mesh(true);
  w.Write(3, "neutral-face-full", q);
  q.Clear();
  SetModel(q.mutable_model(), 2);
  *q.add_meshes() = w.Face(1, kRaw);
  SetValues(q.mutable_neutral()->mutable_code()->mutable_values(),
            {0.0f, 0.1f, -0.1f, 0.2f});
  w.Write(3, "neutral-code", q);
}

void InterpolateSeeds(SeedWriter& w) {
  v1::InterpolateRequest q;
  SetModel(q.mutable_model(), 1);
  *q.mutable_start()->mutable_mesh() = w.Face(0);
  *q.mutable_end()->mutable_mesh() = w.Face(1);
  q.set_space(v1::INTERPOLATION_SPACE_BOTH);
  SetValues(q.mutable_t(), {0.0f, 0.5f, 1.0f});
  w.Write(4, "meshes-both", q);
  q.Clear();
  SetModel(q.mutable_model(), 2);
  SetCodes(q.mutable_start()->mutable_codes(), 0.0f);
  SetCodes(q.mutable_end()->mutable_codes(), 1.0f);
  q.set_space(v1::INTERPOLATION_SPACE_CONTENT);
  SetValues(q.mutable_t(), {-0.5f, 2.0f});
  w.Write(4, "codes-content", q);
  q.Clear();
  SetModel(q.mutable_model(), 2);
  *q.mutable_start()->mutable_mesh() = w.Face(2, kRaw);
  SetCodes(q.mutable_end()->mutable_codes(), -1.0f);
  q.set_space(v1::INTERPOLATION_SPACE_STYLE);
  SetValues(q.mutable_t(), {0.25f});
  q.mutable_output()->set_position_bits(0);
  w.Write(4, "mesh-codes-style-raw", q);
}

void GenerateRigSeeds(SeedWriter& w) {
  v1::GenerateRigRequest q;
  SetModel(q.mutable_model(), 1);
  *q.mutable_face() = w.Face(0);
  w.Write(5, "every-class", q);
  q.Clear();
  SetModel(q.mutable_model(), 2);
  *q.mutable_face() = w.Face(1, kFull);
  q.add_expressions("jaw_open");
  q.add_expressions("smile");
  q.set_alpha(0.7f);
  *q.mutable_neutral()->mutable_face() = w.Face(0);
  w.Write(5, "listed-alpha-neutral-face", q);
  q.Clear();
  SetModel(q.mutable_model(), 0);
  *q.mutable_face() = w.Face(2, kRaw);
  q.add_expressions("neutral");
  q.set_alpha(2.0f);
  SetValues(q.mutable_neutral()->mutable_code()->mutable_values(),
            {0.2f, -0.1f, 0.0f, 0.3f});
  q.mutable_output()->set_full_mesh(true);
  q.mutable_output()->set_position_bits(0);
  w.Write(5, "neutral-code-raw-full", q);
}

void ModelSeeds(SeedWriter& w) {
  w.Write(6, "empty", v1::ListModelsRequest());
  v1::GetModelRequest q;
  SetModel(q.mutable_model(), 1);
  w.Write(7, "tiny-1", q);
  q.Clear();
  SetModel(q.mutable_model(), 0);
  q.set_omit_template(true);
  w.Write(7, "tiny-newest-omit-template", q);
  q.Clear();
  q.mutable_model()->set_name("broken");
  w.Write(7, "broken", q);
}

// Regressions: finite values so large that the model's result overflowed
// float32 (Decode, Interpolate and Transfer answered INTERNAL when the server
// could not encode the NaN meshes; Encode returned NaN codes). Each is
// INVALID_ARGUMENT now ("result i is not finite").
void OverflowSeeds(SeedWriter& w) {
  constexpr float kHuge = 3e38f;
  v1::EncodeRequest e;
  SetModel(e.mutable_model(), 1);
  *e.add_meshes() = w.FarFace(1, kHuge);
  w.Write(0, "regress-overflow-coordinates", e);
  v1::DecodeRequest d;
  SetModel(d.mutable_model(), 1);
  SetValues(d.add_codes()->mutable_content(), {kHuge, kHuge, kHuge, kHuge});
  SetValues(d.mutable_codes(0)->mutable_style(), {kHuge, -kHuge, kHuge, 1});
  w.Write(1, "regress-overflow-codes", d);
  v1::TransferRequest t;
  SetModel(t.mutable_model(), 2);
  *t.add_contents() = w.Face(0);
  SetValues(t.mutable_style()->mutable_code()->mutable_values(),
            {kHuge, -kHuge, kHuge, -kHuge});
  w.Write(2, "regress-overflow-style-code", t);
  v1::InterpolateRequest i;
  SetModel(i.mutable_model(), 1);
  SetCodes(i.mutable_start()->mutable_codes(), 0.0f);
  SetCodes(i.mutable_end()->mutable_codes(), 1.0f);
  i.set_space(v1::INTERPOLATION_SPACE_BOTH);
  SetValues(i.mutable_t(), {0.0f, kHuge});
  w.Write(4, "regress-overflow-t", i);
}

}  // namespace

int WriteServiceSeeds(const std::string& dir) {
  SeedWriter w(dir);
  EncodeSeeds(w);
  DecodeSeeds(w);
  TransferSeeds(w);
  NeutralizeSeeds(w);
  InterpolateSeeds(w);
  GenerateRigSeeds(w);
  ModelSeeds(w);
  OverflowSeeds(w);
  return w.result();
}

}  // namespace facetune::fuzzing
