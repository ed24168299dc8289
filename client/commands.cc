#include "client/commands.h"

#include <google/protobuf/message.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "client/rig_glb.h"
#include "client/user_head.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/obj_uvs.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "nlohmann/json.hpp"

namespace facetune::client {

v1::ModelRef Ref(const ModelSelection& model) {
  v1::ModelRef ref;
  ref.set_name(model.name);
  ref.set_version(model.version);
  return ref;
}

void SetOutput(const OutputSelection& selection, v1::OutputOptions* output) {
  output->set_position_bits(selection.position_bits);
  output->set_compact(selection.compact);
}

absl::Status MakeDirectory(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot create directory ", dir, ": ", ec.message()));
  }
  return absl::OkStatus();
}

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

absl::Status CheckCount(const char* rpc, int got, int expected) {
  if (got == expected) return absl::OkStatus();
  return absl::InternalError(absl::StrCat(rpc, ": the server returned ", got,
                                          " meshes, expected ", expected));
}

// The `index`th code of a codes file.
absl::StatusOr<v1::Codes> CodeAt(const std::string& path, int index) {
  ASSIGN_OR_RETURN(CodesFile file, ReadCodesFile(path));
  if (index < 0 || index >= static_cast<int>(file.codes.size())) {
    return absl::InvalidArgumentError(absl::StrCat(
        path, ": no code ", index, " (the file has ", file.codes.size(), ")"));
  }
  return file.codes[index];
}

absl::Status SetNeutral(FaceTuneClient& client, const v1::ModelRef& model,
                        const NeutralSelection& neutral,
                        v1::NeutralStyle* out) {
  if (!neutral.face.empty() && !neutral.code.empty()) {
    return absl::InvalidArgumentError(
        "give at most one of a neutral face and a neutral code");
  }
  if (!neutral.face.empty()) {
    ASSIGN_OR_RETURN(*out->mutable_face()->mutable_draco(),
                     client.ReadWireMesh(neutral.face, model));
  } else if (!neutral.code.empty()) {
    ASSIGN_OR_RETURN(const v1::Codes code,
                     CodeAt(neutral.code, neutral.code_index));
    *out->mutable_code()->mutable_values() = code.style();
  }
  return absl::OkStatus();
}

json RefJson(const v1::ModelRef& ref) {
  return json{{"name", ref.name()}, {"version", ref.version()}};
}

// A file name for an expression class (path separators replaced).
std::string SafeFileStem(const std::string& name) {
  std::string stem = name.empty() ? std::string("unnamed") : name;
  for (char& c : stem) {
    if (c == '/' || c == '\\') c = '_';
  }
  if (stem == "." || stem == "..") stem = "_" + stem;
  return stem;
}

absl::StatusOr<v1::Endpoint> ReadEndpoint(FaceTuneClient& client,
                                          const v1::ModelRef& model,
                                          const std::string& path,
                                          Triangles* triangles) {
  v1::Endpoint endpoint;
  if (LowerExtension(path) == "json") {
    ASSIGN_OR_RETURN(*endpoint.mutable_codes(), CodeAt(path, 0));
  } else {
    ASSIGN_OR_RETURN(*endpoint.mutable_mesh()->mutable_draco(),
                     client.ReadWireMesh(path, model, triangles));
  }
  return endpoint;
}

}  // namespace

// ---------------------------------------------------------------------------

absl::StatusOr<CodesFile> ReadCodesFile(const std::string& path) {
  ASSIGN_OR_RETURN(const std::string text,
                   ReadFileToString(path, int64_t{1} << 30));
  const json doc = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded() || !doc.is_object()) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": not a JSON object"));
  }
  CodesFile file;
  if (auto m = doc.find("model"); m != doc.end() && m->is_object()) {
    file.model.set_name(m->value("name", std::string()));
    file.model.set_version(m->value("version", int64_t{0}));
  }
  const auto codes = doc.find("codes");
  if (codes == doc.end() || !codes->is_array() || codes->empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": no \"codes\" array (or it is empty)"));
  }
  for (size_t i = 0; i < codes->size(); ++i) {
    const json& entry = (*codes)[i];
    if (!entry.is_object()) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": codes[", i, "] is not an object"));
    }
    v1::Codes code;
    for (const char* key : {"content", "style"}) {
      const auto values = entry.find(key);
      if (values == entry.end() || !values->is_array()) {
        return absl::InvalidArgumentError(
            absl::StrCat(path, ": codes[", i, "] has no \"", key, "\" array"));
      }
      auto* out = std::string(key) == "content" ? code.mutable_content()
                                                : code.mutable_style();
      for (const json& v : *values) {
        if (!v.is_number()) {
          return absl::InvalidArgumentError(absl::StrCat(
              path, ": codes[", i, "].", key, " holds a non-number"));
        }
        out->Add(v.get<float>());
      }
    }
    file.inputs.push_back(entry.value("input", std::string()));
    file.codes.push_back(std::move(code));
  }
  return file;
}

absl::Status WriteCodesFile(const CodesFile& codes, const std::string& path,
                            std::ostream& stdout_stream) {
  json doc;
  doc["model"] = RefJson(codes.model);
  json list = json::array();
  for (size_t i = 0; i < codes.codes.size(); ++i) {
    const v1::Codes& c = codes.codes[i];
    json entry;
    if (i < codes.inputs.size()) entry["input"] = codes.inputs[i];
    entry["content"] =
        std::vector<float>(c.content().begin(), c.content().end());
    entry["style"] = std::vector<float>(c.style().begin(), c.style().end());
    list.push_back(std::move(entry));
  }
  doc["codes"] = std::move(list);
  const std::string text = doc.dump(1) + "\n";
  if (path == "-") {
    stdout_stream << text;
    return absl::OkStatus();
  }
  return WriteFileAtomically(path, text);
}

// ---------------------------------------------------------------------------

namespace {

// `message` as indented JSON with the proto's field names, ending in a
// newline.
absl::Status PrintJson(const google::protobuf::Message& message,
                       const char* rpc, std::ostream& out) {
  google::protobuf::util::JsonPrintOptions json_options;
  json_options.add_whitespace = true;
  json_options.preserve_proto_field_names = true;
  std::string text;
  if (!google::protobuf::util::MessageToJsonString(message, &text, json_options)
           .ok()) {
    return absl::InternalError(absl::StrCat(rpc, ": cannot print JSON"));
  }
  out << text;
  if (text.empty() || text.back() != '\n') out << "\n";
  return absl::OkStatus();
}

// models without a name: ListModels, a table or JSON.
absl::Status RunListModels(FaceTuneClient& client, const ModelsCommand& command,
                           std::ostream& out) {
  if (!command.template_output.empty()) {
    return absl::InvalidArgumentError("--template needs --model");
  }
  ASSIGN_OR_RETURN(const v1::ListModelsResponse list, client.ListModels());
  if (command.json) return PrintJson(list, "ListModels", out);
  for (const v1::ModelLoadFailure& f : list.failures()) {
    out << "not served as on disk: " << f.model().name() << " version "
        << f.model().version()
        << (f.serving_previous() ? " (an earlier load is served)" : "") << ": "
        << f.error() << "\n";
  }
  if (list.models().empty()) {
    out << "no models loaded\n";
    return absl::OkStatus();
  }
  out << std::left << std::setw(20) << "NAME" << std::setw(9) << "VERSION"
      << std::setw(10) << "VERTICES" << std::setw(11) << "TRIANGLES"
      << std::setw(9) << "CONTENT" << std::setw(7) << "STYLE" << std::setw(7)
      << "UNITS"
      << "EXPRESSIONS\n";
  for (const v1::ModelInfo& m : list.models()) {
    out << std::left << std::setw(20) << m.model().name() << std::setw(9)
        << m.model().version() << std::setw(10) << m.vertex_count()
        << std::setw(11) << m.face_count() << std::setw(9) << m.content_size()
        << std::setw(7) << m.style_size() << std::setw(7) << m.units()
        << absl::StrJoin(m.expressions(), ",") << "\n";
  }
  return absl::OkStatus();
}

// models with a name: GetModel, described or JSON; the template written to
// template_output when set.
absl::Status RunGetModel(FaceTuneClient& client, const ModelsCommand& command,
                         std::ostream& out) {
  v1::GetModelRequest request;
  request.mutable_model()->set_name(command.name);
  request.mutable_model()->set_version(command.version);
  const bool glb = IsGlbPath(command.template_output);
  request.set_omit_template(command.template_output.empty() || glb);
  request.set_template_glb(glb);
  ASSIGN_OR_RETURN(const v1::GetModelResponse response,
                   client.GetModel(request));
  if (glb) {
    if (response.template_glb().empty()) {
      return absl::InternalError("GetModel answered no template_glb");
    }
    RETURN_IF_ERROR(
        WriteFileAtomically(command.template_output, response.template_glb()));
  } else if (!command.template_output.empty()) {
    ASSIGN_OR_RETURN(const Mesh mesh, DecodeTemplate(response));
    RETURN_IF_ERROR(WriteMesh(command.template_output, mesh));
  }
  const v1::ModelInfo& m = response.info();
  if (command.json) return PrintJson(m, "GetModel", out);
  out << "model:       " << m.model().name() << " version "
      << m.model().version() << "\n"
      << "template:    " << m.vertex_count() << " vertices, " << m.face_count()
      << " triangles, units " << m.units() << "\n"
      << "codes:       content " << m.content_size() << ", style "
      << m.style_size() << "\n"
      << "expressions: " << absl::StrJoin(m.expressions(), ", ") << "\n";
  for (const auto& [key, value] : m.metadata()) {
    out << "metadata:    " << key << " = " << value << "\n";
  }
  if (!command.template_output.empty()) {
    out << "template written to " << command.template_output << "\n";
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status RunModels(FaceTuneClient& client, const ModelsCommand& command,
                       std::ostream& out) {
  if (command.name.empty()) return RunListModels(client, command, out);
  return RunGetModel(client, command, out);
}

absl::Status RunEncode(FaceTuneClient& client, const EncodeCommand& command,
                       std::ostream& out) {
  if (command.inputs.empty()) {
    return absl::InvalidArgumentError("encode: no input mesh");
  }
  v1::EncodeRequest request;
  *request.mutable_model() = Ref(command.model);
  for (const std::string& input : command.inputs) {
    ASSIGN_OR_RETURN(*request.add_meshes()->mutable_draco(),
                     client.ReadWireMesh(input, request.model()));
  }
  ASSIGN_OR_RETURN(const v1::EncodeResponse response, client.Encode(request));
  if (response.codes_size() != request.meshes_size()) {
    return absl::InternalError(
        absl::StrCat("Encode: the server returned ", response.codes_size(),
                     " codes, expected ", request.meshes_size()));
  }
  CodesFile file;
  file.model = response.model();
  file.inputs = command.inputs;
  file.codes.assign(response.codes().begin(), response.codes().end());
  return WriteCodesFile(file, command.output, out);
}

absl::Status RunDecode(FaceTuneClient& client, const DecodeCommand& command) {
  ASSIGN_OR_RETURN(const CodesFile file, ReadCodesFile(command.codes));
  if (command.outputs.size() != file.codes.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat(command.codes, " holds ", file.codes.size(), " codes but ",
                     command.outputs.size(), " output files were given"));
  }
  v1::DecodeRequest request;
  *request.mutable_model() =
      command.model.name.empty() ? file.model : Ref(command.model);
  for (const v1::Codes& c : file.codes) *request.add_codes() = c;
  SetOutput(command.output, request.mutable_output());
  ASSIGN_OR_RETURN(const v1::DecodeResponse response, client.Decode(request));
  RETURN_IF_ERROR(CheckCount("Decode", response.meshes_size(),
                             static_cast<int>(command.outputs.size())));
  for (size_t i = 0; i < command.outputs.size(); ++i) {
    RETURN_IF_ERROR(client.WriteWireMesh(response.meshes(i), response.model(),
                                         command.outputs[i]));
  }
  return absl::OkStatus();
}

absl::Status RunTransfer(FaceTuneClient& client,
                         const TransferCommand& command) {
  const int sources = !command.expression.empty() +
                      !command.style_mesh.empty() + !command.style_code.empty();
  if (sources != 1) {
    return absl::InvalidArgumentError(
        "transfer: give exactly one of --expression, --style-mesh and "
        "--style-code");
  }
  if ((!command.style_neutral.empty() || command.support_mm.has_value()) &&
      command.style_mesh.empty()) {
    return absl::InvalidArgumentError(
        "transfer: --style-neutral and --support-mm need --style-mesh (the "
        "source's expression; --style-neutral is the same person at rest)");
  }
  v1::TransferRequest request;
  *request.mutable_model() = Ref(command.model);
  ASSIGN_OR_RETURN(const InputFace input,
                   ReadInputFace(client, command.input, request.model()));
  if (input.head.has_value()) {
    ASSIGN_OR_RETURN(*request.add_user_contents(), UserMeshOf(*input.head));
  } else {
    request.add_contents()->set_draco(input.template_draco);
  }
  v1::Style* style = request.mutable_style();
  if (!command.expression.empty()) {
    style->set_expression(command.expression);
  } else if (!command.style_mesh.empty() && !command.style_neutral.empty()) {
    v1::StyleChange* change = style->mutable_change();
    ASSIGN_OR_RETURN(*change->mutable_face()->mutable_draco(),
                     client.ReadWireMesh(command.style_mesh, request.model()));
    ASSIGN_OR_RETURN(
        *change->mutable_neutral()->mutable_draco(),
        client.ReadWireMesh(command.style_neutral, request.model()));
    if (command.support_mm.has_value()) {
      change->set_support_mm(*command.support_mm);
    }
  } else if (!command.style_mesh.empty()) {
    ASSIGN_OR_RETURN(*style->mutable_mesh()->mutable_draco(),
                     client.ReadWireMesh(command.style_mesh, request.model()));
  } else {
    ASSIGN_OR_RETURN(const v1::Codes code,
                     CodeAt(command.style_code, command.style_code_index));
    *style->mutable_code()->mutable_values() = code.style();
  }
  if (command.alpha.has_value()) request.set_alpha(*command.alpha);
  if (!command.neutral.face.empty() || !command.neutral.code.empty()) {
    RETURN_IF_ERROR(SetNeutral(client, request.model(), command.neutral,
                               request.mutable_neutral()));
  }
  SetOutput(command.output_options, request.mutable_output());
  request.set_return_codes(!command.codes_output.empty());
  ASSIGN_OR_RETURN(const v1::TransferResponse response,
                   client.Transfer(request));
  if (input.head.has_value()) {
    RETURN_IF_ERROR(CheckCount("Transfer", response.user_meshes_size(), 1));
    RETURN_IF_ERROR(
        WriteUserMesh(response.user_meshes(0), input, command.output));
  } else {
    RETURN_IF_ERROR(CheckCount("Transfer", response.meshes_size(), 1));
    RETURN_IF_ERROR(client.WriteWireMesh(response.meshes(0), response.model(),
                                         command.output, input.triangles));
  }
  if (!command.codes_output.empty()) {
    CodesFile codes;
    codes.model = response.model();
    codes.inputs = {command.output};
    codes.codes.assign(response.codes().begin(), response.codes().end());
    std::ostringstream unused;
    RETURN_IF_ERROR(WriteCodesFile(codes, command.codes_output, unused));
  }
  return absl::OkStatus();
}

absl::Status RunNeutralize(FaceTuneClient& client,
                           const NeutralizeCommand& command) {
  v1::NeutralizeRequest request;
  *request.mutable_model() = Ref(command.model);
  ASSIGN_OR_RETURN(const InputFace input,
                   ReadInputFace(client, command.input, request.model()));
  if (input.head.has_value()) {
    ASSIGN_OR_RETURN(*request.add_user_meshes(), UserMeshOf(*input.head));
  } else {
    request.add_meshes()->set_draco(input.template_draco);
  }
  if (!command.neutral.face.empty() || !command.neutral.code.empty()) {
    RETURN_IF_ERROR(SetNeutral(client, request.model(), command.neutral,
                               request.mutable_neutral()));
  }
  SetOutput(command.output_options, request.mutable_output());
  ASSIGN_OR_RETURN(const v1::NeutralizeResponse response,
                   client.Neutralize(request));
  if (input.head.has_value()) {
    RETURN_IF_ERROR(CheckCount("Neutralize", response.user_meshes_size(), 1));
    return WriteUserMesh(response.user_meshes(0), input, command.output);
  }
  RETURN_IF_ERROR(CheckCount("Neutralize", response.meshes_size(), 1));
  return client.WriteWireMesh(response.meshes(0), response.model(),
                              command.output, input.triangles);
}

absl::Status RunInterpolate(FaceTuneClient& client,
                            const InterpolateCommand& command,
                            std::vector<std::string>* written) {
  v1::InterpolateRequest request;
  *request.mutable_model() = Ref(command.model);
  Triangles triangles, end_triangles;
  ASSIGN_OR_RETURN(
      *request.mutable_start(),
      ReadEndpoint(client, request.model(), command.start, &triangles));
  ASSIGN_OR_RETURN(
      *request.mutable_end(),
      ReadEndpoint(client, request.model(), command.end, &end_triangles));
  if (triangles.rows() == 0) triangles = std::move(end_triangles);
  if (command.space == "content") {
    request.set_space(v1::INTERPOLATION_SPACE_CONTENT);
  } else if (command.space == "style") {
    request.set_space(v1::INTERPOLATION_SPACE_STYLE);
  } else if (command.space == "both") {
    request.set_space(v1::INTERPOLATION_SPACE_BOTH);
  } else {
    return absl::InvalidArgumentError(absl::StrCat(
        "interpolate: --space must be content, style or both, not '",
        command.space, "'"));
  }
  if (command.t.empty()) {
    return absl::InvalidArgumentError("interpolate: no --t value");
  }
  for (float t : command.t) request.add_t(t);
  SetOutput(command.output_options, request.mutable_output());
  RETURN_IF_ERROR(MakeDirectory(command.output_dir));
  ASSIGN_OR_RETURN(const v1::InterpolateResponse response,
                   client.Interpolate(request));
  RETURN_IF_ERROR(CheckCount("Interpolate", response.meshes_size(),
                             static_cast<int>(command.t.size())));
  for (int i = 0; i < response.meshes_size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%03d.", i);
    const std::string path =
        (fs::path(command.output_dir) / (name + command.format)).string();
    RETURN_IF_ERROR(client.WriteWireMesh(response.meshes(i), response.model(),
                                         path, triangles));
    if (written != nullptr) written->push_back(path);
  }
  return absl::OkStatus();
}

absl::Status RunRig(FaceTuneClient& client, const RigCommand& command) {
  v1::GenerateRigRequest request;
  *request.mutable_model() = Ref(command.model);
  ASSIGN_OR_RETURN(const InputFace input,
                   ReadInputFace(client, command.input, request.model()));
  const bool glb = IsGlbPath(command.output_dir);
  if (input.head.has_value()) {
    // An OBJ head's UVs go into the .glb; other outputs keep the OBJ's own.
    CornerUvs uvs;
    if (glb && !input.head_obj.empty()) {
      ASSIGN_OR_RETURN(uvs, ReadObjCornerUvs(input.head_obj, command.input));
    }
    ASSIGN_OR_RETURN(*request.mutable_user_face(),
                     UserMeshOf(*input.head, uvs));
  } else {
    request.mutable_face()->set_draco(input.template_draco);
  }
  for (const std::string& e : command.expressions) request.add_expressions(e);
  if (glb) RETURN_IF_ERROR(SetGlbOptions(command, request.mutable_glb()));
  if (command.alpha.has_value()) request.set_alpha(*command.alpha);
  if (!command.neutral.face.empty() || !command.neutral.code.empty()) {
    RETURN_IF_ERROR(SetNeutral(client, request.model(), command.neutral,
                               request.mutable_neutral()));
  }
  SetOutput(command.output_options, request.mutable_output());
  if (!glb) RETURN_IF_ERROR(MakeDirectory(command.output_dir));
  ASSIGN_OR_RETURN(const v1::GenerateRigResponse response,
                   client.GenerateRig(request));
  if (glb) {
    if (response.glb().empty()) {
      return absl::InternalError("GenerateRig answered no .glb");
    }
    return WriteFileAtomically(command.output_dir, response.glb());
  }
  if (!command.expressions.empty()) {
    RETURN_IF_ERROR(CheckCount("GenerateRig", response.shapes_size(),
                               request.expressions_size()));
  }
  json shapes = json::array();
  std::string base;
  for (const v1::RigShape& shape : response.shapes()) {
    const std::string file =
        SafeFileStem(shape.expression()) + "." + command.format;
    const std::string path = (fs::path(command.output_dir) / file).string();
    RETURN_IF_ERROR(input.head.has_value()
                        ? WriteUserMesh(shape.mesh(), input, path)
                        : client.WriteWireMesh(shape.mesh(), response.model(),
                                               path, input.triangles));
    shapes.push_back(json{{"expression", shape.expression()}, {"file", file}});
    if (shape.expression() == "neutral") base = file;
  }
  json manifest{{"model", RefJson(response.model())},
                {"input", command.input},
                {"topology", input.head.has_value() ? "input" : "template"},
                {"shapes", std::move(shapes)}};
  if (!base.empty()) manifest["base"] = base;
  return WriteFileAtomically(
      (fs::path(command.output_dir) / kRigManifest).string(),
      manifest.dump(1) + "\n");
}

}  // namespace facetune::client
