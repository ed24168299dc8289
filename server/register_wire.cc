#include "server/register_wire.h"

#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace facetune::server {

absl::StatusOr<ParsedRegister> ParseRegister(const v1::RegisterRequest& request,
                                             CallContext& call) {
  ParsedRegister p;
  if (request.head().draco().empty()) {
    return absl::InvalidArgumentError("head: empty Draco bytes");
  }
  DracoDecodeOptions o;
  o.max_input_bytes = call.max_mesh_bytes;
  o.validate.require_finite = false;  // RegisterFace names it
  call.bytes_in += static_cast<int64_t>(request.head().draco().size());
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<Mesh> head = DecodeDraco(request.head().draco(), o);
  call.telemetry->CodecTime(CodecOp::kDecode, SecondsSince(start));
  if (!head.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("head: ", head.status().message()));
  }
  p.head = *std::move(head);
  const int n = request.landmarks_size();
  if (n != 0) {
    if (n != 68 * 3) {
      return absl::InvalidArgumentError(
          absl::StrCat("landmarks: ", n,
                       " floats; ICT's 68 landmarks need 204 (x y z "
                       "each, NaN for one not known)"));
    }
    p.options.landmarks.resize(68, 3);
    for (int i = 0; i < n; ++i) {
      p.options.landmarks(i / 3, i % 3) = request.landmarks(i);
    }
  }
  return p;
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
  // The 4n x 4n normal equations and their LDLT factor for n = 6,706
  // (~40 MB together), 100 identity modes as doubles (16 MB), copies.
  constexpr int64_t kTemplateBytes = int64_t{96} << 20;
  return kTemplateBytes + user_vertices * 512;
}

}  // namespace facetune::server
