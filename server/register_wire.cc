#include "server/register_wire.h"

#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/data/user_mesh.h"
#include "core/util/status_macros.h"

namespace facetune::server {

absl::StatusOr<Mesh> DecodeHead(const v1::Mesh& head, absl::string_view field,
                                CallContext& call) {
  if (head.draco().empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": empty Draco bytes"));
  }
  DracoDecodeOptions o;
  o.max_input_bytes = call.max_mesh_bytes;
  o.validate.require_finite = false;  // RegisterFace names it
  call.bytes_in += static_cast<int64_t>(head.draco().size());
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<Mesh> mesh = DecodeDraco(head.draco(), o);
  call.telemetry->CodecTime(CodecOp::kDecode, SecondsSince(start));
  if (!mesh.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", mesh.status().message()));
  }
  return mesh;
}

absl::Status ParseLandmarks(const google::protobuf::RepeatedField<float>& in,
                            absl::string_view field,
                            RegistrationOptions* options) {
  const int n = in.size();
  if (n == 0) return absl::OkStatus();
  if (n != 68 * 3) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", n,
                     " floats; ICT's 68 landmarks need 204 (x y z "
                     "each, NaN for one not known)"));
  }
  options->landmarks.resize(68, 3);
  for (int i = 0; i < n; ++i) options->landmarks(i / 3, i % 3) = in[i];
  return absl::OkStatus();
}

absl::StatusOr<ParsedRegister> ParseRegister(const v1::RegisterRequest& request,
                                             CallContext& call) {
  ParsedRegister p;
  ASSIGN_OR_RETURN(p.head, DecodeHead(request.head(), "head", call));
  RETURN_IF_ERROR(ParseLandmarks(request.landmarks(), "landmarks", &p.options));
  return p;
}

absl::Status CheckRegistrationPrior(const LoadedModel& m,
                                    const IctModel* prior) {
  if (prior == nullptr) {
    return absl::FailedPreconditionError(
        "this server has no registration prior (start it with "
        "--registration-prior ICT_FACEKIT_DIR)");
  }
  if (m.model->template_mesh().triangles != prior->neutral.triangles) {
    return absl::FailedPreconditionError(
        absl::StrCat("registration fits ICT-FaceKit's template; ",
                     m.model->topology_name(), " is another"));
  }
  return absl::OkStatus();
}

absl::StatusOr<Registration> ParseRegistration(const LoadedModel& m,
                                               const v1::RegisterResponse& in,
                                               int64_t user_vertices,
                                               absl::string_view field,
                                               CallContext& call) {
  Registration r;
  ASSIGN_OR_RETURN(
      r.face, DecodeMesh(m, in.face(), absl::StrCat(field, ".face"), call));
  const v1::SimilarityTransform& s = in.to_user();
  if (s.rotation_size() != 9 || s.translation_size() != 3) {
    return absl::InvalidArgumentError(
        absl::StrCat(field,
                     ".to_user: 9 rotation and 3 translation values "
                     "are needed"));
  }
  r.to_user.scale = s.scale();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      r.to_user.rotation(i, j) = s.rotation(3 * i + j);
    r.to_user.translation[i] = s.translation(i);
  }
  if (in.triangle_size() != user_vertices ||
      in.barycentric_size() != 3 * user_vertices ||
      in.distance_mm_size() != user_vertices) {
    return absl::InvalidArgumentError(absl::StrCat(
        field, ": ", in.triangle_size(), " triangles, ", in.barycentric_size(),
        " barycentric weights and ", in.distance_mm_size(),
        " distances for a head of ", user_vertices,
        " vertices (one, three and one per vertex: the Register answer for "
        "this head)"));
  }
  r.user_to_template.resize(user_vertices);
  for (int64_t j = 0; j < user_vertices; ++j) {
    SurfacePoint& p = r.user_to_template[j];
    p.face = in.triangle(j);
    for (int k = 0; k < 3; ++k) p.barycentric[k] = in.barycentric(3 * j + k);
    p.squared_distance = static_cast<double>(in.distance_mm(j)) *
                         static_cast<double>(in.distance_mm(j));
    if (!(in.distance_mm(j) >= 0)) p.squared_distance = -1;  // refused below
  }
  r.residual_mean_mm = in.residual_mean_mm();
  r.residual_p95_mm = in.residual_p95_mm();
  r.inlier_fraction = in.inlier_fraction();
  r.prior_residual_mm = in.prior_residual_mm();
  const absl::Status ok =
      CheckCorrespondence(r, m.model->template_mesh().triangles.rows());
  if (!ok.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": ", ok.message()));
  }
  return r;
}

void FillRegisterResponse(const Registration& r, v1::RegisterResponse* out) {
  v1::SimilarityTransform* s = out->mutable_to_user();
  s->set_scale(r.to_user.scale);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) s->add_rotation(r.to_user.rotation(i, j));
    s->add_translation(r.to_user.translation[i]);
  }
  out->set_residual_mean_mm(r.residual_mean_mm);
  out->set_residual_p95_mm(r.residual_p95_mm);
  out->set_inlier_fraction(r.inlier_fraction);
  out->set_prior_residual_mm(r.prior_residual_mm);
  for (const SurfacePoint& p : r.user_to_template) {
    out->add_triangle(static_cast<int32_t>(p.face));
    for (int k = 0; k < 3; ++k) out->add_barycentric(p.barycentric[k]);
    out->add_distance_mm(std::sqrt(p.squared_distance));
  }
}

int64_t RegisterWorkingBytes(int64_t user_vertices) {
  constexpr int64_t kTemplateBytes = int64_t{32} << 20;
  return kTemplateBytes + user_vertices * 512;
}

}  // namespace facetune::server
