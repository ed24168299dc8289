// Every check of FaceModel's requests, in one place: the service decodes
// the wire and leaves validation to these.
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/model/model_state.h"
#include "core/util/limits.h"
#include "core/util/status_macros.h"

namespace facetune {

absl::Status CheckBatchSize(absl::string_view field, int64_t n,
                            absl::string_view what) {
  if (n < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": at least one ", what, " is required"));
  }
  if (n > kMaxBatchFaces) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", n, " in one call; at most ", kMaxBatchFaces,
                     " (the model's batch; split it into several calls)"));
  }
  return absl::OkStatus();
}

absl::Status CheckRigShapes(int64_t n) {
  if (n > kMaxRigShapes) {
    return absl::InvalidArgumentError(
        absl::StrCat("expressions: ", n, " names; at most ", kMaxRigShapes,
                     " shapes per call"));
  }
  return absl::OkStatus();
}

}  // namespace facetune

namespace facetune::internal {

absl::Status CheckFace(const FaceModelState& s, const Positions& face,
                       absl::string_view field) {
  if (face.rows() != s.template_mesh.num_vertices()) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", face.rows(), " vertices; expected a mesh of ",
                     s.topology_name));
  }
  for (int64_t i = 0; i < face.size(); ++i) {
    if (!std::isfinite(face.data()[i])) {
      return absl::InvalidArgumentError(absl::StrCat(
          field, ": vertex ", i / 3, " has a non-finite coordinate (",
          s.topology_name, ", finite positions in mm)"));
    }
  }
  return absl::OkStatus();
}

namespace {

absl::Status CheckFaces(const FaceModelState& s,
                        const std::vector<Positions>& faces,
                        absl::string_view field) {
  RETURN_IF_ERROR(CheckBatchSize(field, faces.size(), "mesh"));
  for (size_t i = 0; i < faces.size(); ++i) {
    RETURN_IF_ERROR(CheckFace(s, faces[i], absl::StrCat(field, "[", i, "]")));
  }
  return absl::OkStatus();
}

absl::Status CheckCode(const FaceModelState& s, const std::vector<float>& code,
                       int64_t dim, absl::string_view field) {
  if (static_cast<int64_t>(code.size()) != dim) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": expected ", dim, " floats (model '", s.name,
                     "' version ", s.version, "), got ", code.size()));
  }
  for (size_t i = 0; i < code.size(); ++i) {
    if (!std::isfinite(code[i])) {
      return absl::InvalidArgumentError(
          absl::StrCat(field, "[", i, "] is not finite"));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckFaceCodes(const FaceModelState& s, const FaceCodes& c,
                            absl::string_view field) {
  RETURN_IF_ERROR(
      CheckCode(s, c.content, s.content_dim, absl::StrCat(field, ".content")));
  return CheckCode(s, c.style, s.style_dim, absl::StrCat(field, ".style"));
}

absl::Status CheckAlpha(float alpha) {
  if (!std::isfinite(alpha)) {
    return absl::InvalidArgumentError("alpha must be finite");
  }
  return absl::OkStatus();
}

// The values of a target style; a class name is looked up by the caller.
absl::Status CheckStyleValues(const FaceModelState& s,
                              const StyleSource& style) {
  if (const auto* m = std::get_if<StyleFromMesh>(&style)) {
    return CheckFace(s, m->face, "style.mesh");
  }
  if (const auto* c = std::get_if<StyleFromCode>(&style)) {
    return CheckCode(s, c->code, s.style_dim, "style.code.values");
  }
  if (const auto* c = std::get_if<StyleFromChange>(&style)) {
    RETURN_IF_ERROR(CheckFace(s, c->face, "style.change.face"));
    RETURN_IF_ERROR(CheckFace(s, c->neutral, "style.change.neutral"));
    if (!std::isfinite(c->support_mm) || c->support_mm < 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "style.change.support_mm must be finite and >= 0 (0 = off), got ",
          c->support_mm));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckNeutral(const FaceModelState& s,
                          const NeutralSource& neutral) {
  if (const auto* m = std::get_if<StyleFromMesh>(&neutral)) {
    return CheckFace(s, m->face, "neutral.face");
  }
  if (const auto* c = std::get_if<StyleFromCode>(&neutral)) {
    return CheckCode(s, c->code, s.style_dim, "neutral.code.values");
  }
  return absl::OkStatus();
}

absl::Status CheckEndpoint(const FaceModelState& s, const FaceSource& f,
                           absl::string_view field) {
  if (const auto* p = std::get_if<Positions>(&f)) {
    return CheckFace(s, *p, absl::StrCat(field, ".mesh"));
  }
  return CheckFaceCodes(s, std::get<FaceCodes>(f),
                        absl::StrCat(field, ".codes"));
}

}  // namespace

absl::StatusOr<int> ExpressionIndex(const FaceModelState& s,
                                    const std::string& name) {
  for (size_t i = 0; i < s.expressions.size(); ++i) {
    if (s.expressions[i] == name) return static_cast<int>(i);
  }
  return absl::NotFoundError(
      absl::StrCat("unknown expression \"", name, "\"; model ", s.name, " v",
                   s.version, " has: ", absl::StrJoin(s.expressions, ", ")));
}

absl::Status CheckRequest(const FaceModelState& s, const EncodeRequest& r) {
  return CheckFaces(s, r.meshes, "meshes");
}

absl::Status CheckRequest(const FaceModelState& s, const DecodeRequest& r) {
  RETURN_IF_ERROR(CheckBatchSize("codes", r.codes.size(), "code"));
  for (size_t i = 0; i < r.codes.size(); ++i) {
    RETURN_IF_ERROR(
        CheckFaceCodes(s, r.codes[i], absl::StrCat("codes[", i, "]")));
  }
  return absl::OkStatus();
}

absl::StatusOr<int> CheckRequest(const FaceModelState& s,
                                 const TransferRequest& r) {
  RETURN_IF_ERROR(CheckFaces(s, r.contents, "contents"));
  RETURN_IF_ERROR(CheckAlpha(r.alpha));
  RETURN_IF_ERROR(CheckStyleValues(s, r.style));
  if (UsesNeutral(r)) RETURN_IF_ERROR(CheckNeutral(s, r.neutral));
  // Names last: every malformed value is InvalidArgument before an unknown
  // name is NotFound.
  if (const auto* c = std::get_if<StyleFromClass>(&r.style)) {
    return ExpressionIndex(s, c->expression);
  }
  return -1;
}

absl::Status CheckRequest(const FaceModelState& s, const NeutralizeRequest& r) {
  RETURN_IF_ERROR(CheckFaces(s, r.meshes, "meshes"));
  return CheckNeutral(s, r.neutral);
}

absl::Status CheckRequest(const FaceModelState& s,
                          const InterpolateRequest& r) {
  RETURN_IF_ERROR(CheckEndpoint(s, r.start, "start"));
  RETURN_IF_ERROR(CheckEndpoint(s, r.end, "end"));
  RETURN_IF_ERROR(CheckBatchSize("t", r.t.size(), "value"));
  for (size_t i = 0; i < r.t.size(); ++i) {
    if (!std::isfinite(r.t[i])) {
      return absl::InvalidArgumentError(
          absl::StrCat("t[", i, "] is not finite"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<int64_t>> CheckRequest(const FaceModelState& s,
                                                  const GenerateRigRequest& r) {
  RETURN_IF_ERROR(CheckFace(s, r.face, "face"));
  RETURN_IF_ERROR(CheckAlpha(r.alpha));
  if (r.alpha != 1.0f) RETURN_IF_ERROR(CheckNeutral(s, r.neutral));
  RETURN_IF_ERROR(CheckRigShapes(r.expressions.size()));
  std::vector<int64_t> classes;
  if (r.expressions.empty()) {
    for (size_t i = 0; i < s.expressions.size(); ++i) classes.push_back(i);
  }
  for (const std::string& e : r.expressions) {
    ASSIGN_OR_RETURN(const int index, ExpressionIndex(s, e));
    classes.push_back(index);
  }
  return classes;
}

}  // namespace facetune::internal
