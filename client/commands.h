// The facetune CLI's single-call subcommands, one per RPC of
// facetune.v1.FaceTune, over a FaceTuneClient (client/rpc_client.h). Each
// Run* function reads its input files, makes one call (with the client's
// deadline, token and retries), decodes the response against the model's
// template and writes its outputs by extension (.obj .ply .off .stl .drc).
// Errors are absl::Status with the RPC or file named; nothing is written on
// error, except outputs completed before a later one failed.
//
// Codes files (encode's output; decode's input; --style-code and
// --neutral-code of transfer, neutralize and rig; an interpolation endpoint
// ending in .json) are JSON:
//   {"model": {"name": "ict", "version": 3},
//    "codes": [{"input": "a.obj", "content": [...], "style": [...]}, ...]}
// ("input" is informational.)
#ifndef FACETUNE_CLIENT_COMMANDS_H_
#define FACETUNE_CLIENT_COMMANDS_H_

#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/rpc_client.h"
#include "facetune/v1/facetune.pb.h"

namespace facetune::client {

// Which model serves a call; version 0 = newest.
struct ModelSelection {
  std::string name = "ict";
  int64_t version = 0;
};

// How the server encodes the meshes it returns.
struct OutputSelection {
  // Position quantization, bits in [0, 30]; 0 = raw float32.
  int position_bits = kDefaultPositionBits;
  // Entropy-coded (OutputOptions.compact): smaller, slower to code.
  bool compact = false;
};

// Shared by the subcommands.
v1::ModelRef Ref(const ModelSelection& model);
void SetOutput(const OutputSelection& selection, v1::OutputOptions* output);
// Creates `dir` and its parents; PermissionDenied naming it when it cannot.
absl::Status MakeDirectory(const std::string& dir);

// ---------------------------------------------------------------------------
// Codes files.

struct CodesFile {
  v1::ModelRef model;
  std::vector<std::string> inputs;  // one per code ("" when unknown)
  std::vector<v1::Codes> codes;
};

absl::StatusOr<CodesFile> ReadCodesFile(const std::string& path);
// Writes atomically; "-" writes to `stdout_stream`.
absl::Status WriteCodesFile(const CodesFile& codes, const std::string& path,
                            std::ostream& stdout_stream);

// ---------------------------------------------------------------------------
// models: ListModels, or GetModel when `name` is set.

struct ModelsCommand {
  std::string name;  // empty: list every loaded model version
  int64_t version = 0;
  // With `name`: also write the template mesh here (by extension).
  std::string template_output;
  bool json = false;  // print JSON instead of a table
};

absl::Status RunModels(FaceTuneClient& client, const ModelsCommand& command,
                       std::ostream& out);

// ---------------------------------------------------------------------------
// encode: faces -> codes file.

struct EncodeCommand {
  ModelSelection model;
  std::vector<std::string> inputs;  // mesh files, at least one
  std::string output = "-";         // codes file; "-" = stdout
};

absl::Status RunEncode(FaceTuneClient& client, const EncodeCommand& command,
                       std::ostream& out);

// ---------------------------------------------------------------------------
// decode: codes file -> faces.

struct DecodeCommand {
  ModelSelection model;  // empty name: the codes file's model and version
  std::string codes;     // codes file
  // One mesh file per code, in order.
  std::vector<std::string> outputs;
  OutputSelection output;
};

absl::Status RunDecode(FaceTuneClient& client, const DecodeCommand& command);

// ---------------------------------------------------------------------------
// Style and neutral references shared by transfer, neutralize and rig.

struct NeutralSelection {
  std::string face;  // mesh file: its style code is the neutral
  std::string code;  // codes file: its code_index's style
  int code_index = 0;
};

// ---------------------------------------------------------------------------
// transfer: one content face -> the face with the target expression.

struct TransferCommand {
  ModelSelection model;
  std::string input;   // content face
  std::string output;  // result mesh file
  // Exactly one style source:
  std::string expression;  // a class of the model
  std::string style_mesh;  // a face making the expression
  // With style_mesh: that person's neutral face; transfers the change from
  // it to style_mesh (Style.change) with this support threshold (mm; unset:
  // the server's default).
  std::string style_neutral;
  std::optional<float> support_mm;
  std::string style_code;  // a codes file (style of entry style_code_index)
  int style_code_index = 0;
  std::optional<float> alpha;  // unset: 1
  NeutralSelection neutral;
  OutputSelection output_options;
  // Non-empty: also write the codes used (return_codes) to this codes file.
  std::string codes_output;
};

absl::Status RunTransfer(FaceTuneClient& client,
                         const TransferCommand& command);

// ---------------------------------------------------------------------------
// neutralize: one face -> the same person, neutral.

struct NeutralizeCommand {
  ModelSelection model;
  std::string input;
  std::string output;
  NeutralSelection neutral;
  OutputSelection output_options;
};

absl::Status RunNeutralize(FaceTuneClient& client,
                           const NeutralizeCommand& command);

// ---------------------------------------------------------------------------
// interpolate: two endpoints (mesh files or codes files) -> one face per t,
// written as <output_dir>/<index, 3 digits>.<format> in t order.

struct InterpolateCommand {
  ModelSelection model;
  std::string start;  // mesh file, or codes file (.json, entry 0)
  std::string end;
  std::string space = "both";  // content | style | both
  std::vector<float> t;        // at least one
  std::string output_dir;
  std::string format = "obj";  // output extension
  OutputSelection output_options;
};

absl::Status RunInterpolate(FaceTuneClient& client,
                            const InterpolateCommand& command,
                            std::vector<std::string>* written = nullptr);

// ---------------------------------------------------------------------------
// rig (GenerateRig): one face -> <output_dir>/<expression>.<format> per
// class, then <output_dir>/rig.json (written last, atomically: its presence
// means the rig is complete):
//   {"model": {...}, "base": "neutral.obj",
//    "shapes": [{"expression": "neutral", "file": "neutral.obj"}, ...]}
// An output ending in .glb is one binary glTF file instead (written
// atomically; client/rig_glb.h): the neutral shape as base, one morph target
// per other shape.

struct RigCommand {
  ModelSelection model;
  std::string input;
  std::string output_dir;
  std::vector<std::string> expressions;  // empty: every class
  std::optional<float> alpha;
  NeutralSelection neutral;
  std::string format = "obj";
  OutputSelection output_options;
  // .glb only: the targets' names, "model" (the model's classes) or "arkit"
  // (a model of ICT's 53 shapes as ARKit's 51, core/data/arkit_names.h); and
  // KHR_mesh_quantization (positions within 0.005 mm, ~30% smaller).
  std::string names = "model";
  bool quantize = true;
  bool meshopt = false;  // .glb: EXT_meshopt_compression
};

inline constexpr char kRigManifest[] = "rig.json";

absl::Status RunRig(FaceTuneClient& client, const RigCommand& command);

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_COMMANDS_H_
