#include "client/register.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/mesh_io.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"

namespace facetune::client {
namespace {

absl::Status ReadLandmarks(const std::string& path, v1::RegisterRequest* r) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open"));
  std::string line;
  int rows = 0;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream s(line);
    std::string x[3];
    if (!(s >> x[0] >> x[1] >> x[2])) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":", number, ": expected x y z"));
    }
    for (const std::string& v : x) {
      char* end = nullptr;
      const float f = std::strtof(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0') {
        return absl::InvalidArgumentError(
            absl::StrCat(path, ":", number, ": '", v, "' is not a number"));
      }
      r->add_landmarks(f);
    }
    ++rows;
  }
  if (rows != 68) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": ", rows,
                     " landmarks; ICT's 68 are needed (nan nan nan for "
                     "one not known)"));
  }
  return absl::OkStatus();
}

template <typename T>
std::vector<T> Vector(const google::protobuf::RepeatedField<T>& f) {
  return std::vector<T>(f.begin(), f.end());
}

}  // namespace

absl::Status RunRegister(FaceTuneClient& client, const RegisterCommand& c,
                         std::ostream& out) {
  v1::RegisterRequest request;
  *request.mutable_model() = Ref(c.model);
  ASSIGN_OR_RETURN(const Mesh head, ReadMesh(c.head));
  DracoEncodeOptions e;
  e.method = DracoMethod::kSequential;  // keeps the file's vertex order
  e.position_bits = 0;
  ASSIGN_OR_RETURN(*request.mutable_head()->mutable_draco(),
                   EncodeDraco(head, e));
  if (!c.landmarks.empty())
    RETURN_IF_ERROR(ReadLandmarks(c.landmarks, &request));
  request.mutable_output()->set_position_bits(0);
  ASSIGN_OR_RETURN(const v1::RegisterResponse r, client.Register(request));
  const v1::RegisterResponse* response = &r;
  RETURN_IF_ERROR(
      client.WriteWireMesh(response->face(), response->model(), c.output));
  out << absl::StrFormat(
      "registered %s (%d vertices) -> %s: scale %.6g, residual %.3f mm mean, "
      "%.3f mm p95, %.0f%% of the template on the surface\n",
      c.head, head.num_vertices(), c.output, response->to_user().scale(),
      response->residual_mean_mm(), response->residual_p95_mm(),
      100 * response->inlier_fraction());
  if (c.report.empty()) return absl::OkStatus();
  nlohmann::json j{
      {"head", c.head},
      {"face", c.output},
      {"model",
       {{"name", response->model().name()},
        {"version", response->model().version()}}},
      {"to_user",
       {{"scale", response->to_user().scale()},
        {"rotation", Vector(response->to_user().rotation())},
        {"translation", Vector(response->to_user().translation())}}},
      {"residual_mean_mm", response->residual_mean_mm()},
      {"residual_p95_mm", response->residual_p95_mm()},
      {"inlier_fraction", response->inlier_fraction()},
      {"prior_residual_mm", response->prior_residual_mm()},
      {"triangle", Vector(response->triangle())},
      {"barycentric", Vector(response->barycentric())},
      {"distance_mm", Vector(response->distance_mm())}};
  return WriteFileAtomically(c.report, j.dump() + "\n");
}

}  // namespace facetune::client
