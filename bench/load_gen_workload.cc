#include "bench/load_gen_workload.h"

#include <chrono>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "bench/latency_stats.h"
#include "client/channel.h"
#include "core/mesh/mesh_io.h"
#include "core/util/status_macros.h"
#include "tests/testing/test_data.h"

namespace facetune::bench {
namespace {

absl::StatusOr<std::string> EncodeFace(const Positions& p, int bits,
                                       bool compact) {
  Mesh m;
  m.positions = p;
  DracoEncodeOptions o;
  o.method = DracoMethod::kPositionsOnly;
  o.position_bits = bits;
  o.entropy_coding = compact;
  return EncodeDraco(m, o);
}

absl::StatusOr<Positions> ReadFace(const std::string& path, int64_t vertices) {
  ASSIGN_OR_RETURN(Mesh m, ReadMesh(path));
  if (m.num_vertices() != vertices) {
    return absl::InvalidArgumentError(absl::StrCat(
        path, ": ", m.num_vertices(), " vertices, the model has ", vertices));
  }
  return std::move(m.positions);
}

// o.expression, else the model's first class that is not neutral (else its
// first class).
std::string StyleClass(const LoadGenOptions& o, const v1::ModelInfo& info) {
  if (!o.expression.empty()) return o.expression;
  for (const std::string& x : info.expressions()) {
    if (x != "neutral") return x;
  }
  return info.expressions().empty() ? "" : info.expressions(0);
}

}  // namespace

absl::StatusOr<v1::ModelInfo> WaitForModel(v1::FaceTune::Stub& stub,
                                           const std::string& name,
                                           int64_t version,
                                           testing::ServerProcess* server,
                                           double timeout_s) {
  const auto end = Clock::now() + Seconds(timeout_s);
  grpc::Status last;
  while (Clock::now() < end) {
    if (server != nullptr && !server->Alive()) return server->ExitedError();
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() +
                     std::chrono::seconds(2));
    v1::ListModelsRequest req;
    v1::ListModelsResponse resp;
    last = stub.ListModels(&ctx, req, &resp);
    if (last.ok()) {
      for (const v1::ModelInfo& m : resp.models()) {
        if ((name.empty() || m.model().name() == name) &&
            (version == 0 || m.model().version() == version)) {
          return m;
        }
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return absl::DeadlineExceededError(absl::StrCat(
      "no model ", name.empty() ? "" : absl::StrCat("'", name, "' "),
      "listed after ", timeout_s,
      " s (last ListModels: ", client::StatusCodeName(last.error_code()), " ",
      last.error_message(), ")"));
}

absl::StatusOr<Workload> MakeWorkload(const LoadGenOptions& o,
                                      v1::ModelInfo info) {
  Workload w;
  w.info = std::move(info);
  const int64_t v = w.info.vertex_count();
  const std::string content_path =
      o.content.empty() ? testing::IctDataDir() + "/neutral.obj" : o.content;
  ASSIGN_OR_RETURN(const Positions content, ReadFace(content_path, v));
  v1::TransferRequest& r = w.request;
  *r.mutable_model() = w.info.model();
  if (o.output_bits) r.mutable_output()->set_position_bits(*o.output_bits);
  r.mutable_output()->set_compact(o.compact);
  ASSIGN_OR_RETURN(*r.add_contents()->mutable_draco(),
                   EncodeFace(content, o.input_bits, o.compact));
  // What the server computes on: the positions after quantization.
  ASSIGN_OR_RETURN(Mesh decoded, DecodeDraco(r.contents(0).draco()));
  w.content = std::move(decoded.positions);
  if (!o.style_neutral.empty() && o.style_mesh.empty()) {
    return absl::InvalidArgumentError("--style-neutral needs --style-mesh");
  }
  if (!o.style_mesh.empty() && !o.style_neutral.empty()) {
    ASSIGN_OR_RETURN(const Positions face, ReadFace(o.style_mesh, v));
    ASSIGN_OR_RETURN(const Positions neutral, ReadFace(o.style_neutral, v));
    v1::StyleChange& change = *r.mutable_style()->mutable_change();
    ASSIGN_OR_RETURN(*change.mutable_face()->mutable_draco(),
                     EncodeFace(face, o.input_bits, o.compact));
    ASSIGN_OR_RETURN(*change.mutable_neutral()->mutable_draco(),
                     EncodeFace(neutral, o.input_bits, o.compact));
    ASSIGN_OR_RETURN(Mesh df, DecodeDraco(change.face().draco()));
    ASSIGN_OR_RETURN(Mesh dn, DecodeDraco(change.neutral().draco()));
    w.style_face = std::move(df.positions);
    w.style_neutral = std::move(dn.positions);
    w.style_label =
        absl::StrCat("change ", o.style_mesh, " from ", o.style_neutral);
  } else if (!o.style_mesh.empty()) {
    ASSIGN_OR_RETURN(const Positions face, ReadFace(o.style_mesh, v));
    ASSIGN_OR_RETURN(*r.mutable_style()->mutable_mesh()->mutable_draco(),
                     EncodeFace(face, o.input_bits, o.compact));
    ASSIGN_OR_RETURN(Mesh d, DecodeDraco(r.style().mesh().draco()));
    w.style_face = std::move(d.positions);
    w.style_label = absl::StrCat("mesh ", o.style_mesh);
  } else {
    const std::string e = StyleClass(o, w.info);
    r.mutable_style()->set_expression(e);
    w.style_label = absl::StrCat("class ", e);
  }
  return w;
}

void SetDeadline(grpc::ClientContext& ctx, double seconds) {
  ctx.set_deadline(
      std::chrono::system_clock::now() +
      std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000)));
}

absl::Status CheckOneCall(v1::FaceTune::Stub& stub, const Workload& w,
                          double deadline_s) {
  grpc::ClientContext ctx;
  SetDeadline(ctx, deadline_s);
  v1::TransferResponse resp;
  const grpc::Status s = stub.Transfer(&ctx, w.request, &resp);
  if (!s.ok()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "first Transfer failed: ", client::StatusCodeName(s.error_code()), " ",
        s.error_message()));
  }
  if (resp.meshes_size() != 1) {
    return absl::FailedPreconditionError("Transfer returned no mesh");
  }
  ASSIGN_OR_RETURN(Mesh out, DecodeDraco(resp.meshes(0).draco()));
  if (out.num_vertices() != w.info.vertex_count()) {
    return absl::FailedPreconditionError(
        absl::StrCat("Transfer returned ", out.num_vertices(), " vertices"));
  }
  return absl::OkStatus();
}

}  // namespace facetune::bench
