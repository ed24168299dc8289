// facetune: the command-line client (client/README.md).
//
//   facetune convert IN OUT            mesh file conversion (no server)
//   facetune render MESH... -o OUT.png pictures of meshes (no server)
//   facetune models|encode|decode|transfer|neutralize|interpolate|rig ...
//                                      one RPC of facetune.v1.FaceTune
//   facetune batch transfer|neutralize|rig|encode ...
//                                      many jobs, concurrently, with retries
//
// Exit codes: 0 success; 1 a call, a file or a batch job failed; 2 bad
// command line.
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "client/batch.h"
#include "client/channel.h"
#include "client/commands.h"
#include "client/convert.h"
#include "client/render.h"
#include "client/rpc_client.h"
#include "core/mesh/mesh_io.h"
#include "core/util/file.h"
#include "core/util/mutex_mode.h"
#include "facetune/v1/facetune.grpc.pb.h"

namespace {

namespace fc = facetune::client;

constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

// Flags every RPC subcommand shares.
struct ConnectionFlags {
  fc::ChannelOptions channel;
  fc::ClientOptions client;
  std::string token_file;
  fc::ModelSelection model;
  fc::OutputSelection output;
};

void AddConnectionFlags(CLI::App* cmd, ConnectionFlags* f) {
  cmd->add_option("--server,--target", f->channel.target,
                  "gRPC target: host:port, dns:///host:port (every address "
                  "of the name, round-robin), ipv4:a:p,b:p, unix:path")
      ->envname("FACETUNE_SERVER")
      ->capture_default_str()
      ->group("Connection");
  cmd->add_option("--lb", f->channel.lb,
                  "load balancing: round_robin | pick_first (default: "
                  "round_robin for dns:/// targets, else pick_first)")
      ->check(CLI::IsMember({"", "round_robin", "pick_first"}))
      ->group("Connection");
  cmd->add_option("--deadline", f->client.deadline_seconds,
                  "deadline of each call attempt, seconds (0 = none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str()
      ->group("Connection");
  cmd->add_option("--retries", f->client.retry.retries,
                  "retries of a call failing with UNAVAILABLE or "
                  "RESOURCE_EXHAUSTED (exponential backoff with jitter)")
      ->check(CLI::Range(0, 100))
      ->capture_default_str()
      ->group("Connection");
  cmd->add_option("--retry-backoff", f->client.retry.initial_backoff_seconds,
                  "first retry backoff, seconds (doubles each retry, at most "
                  "10 s)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str()
      ->group("Connection");
  cmd->add_option("--token", f->client.token,
                  "bearer token, sent as 'authorization: Bearer TOKEN'")
      ->envname("FACETUNE_TOKEN")
      ->group("Connection");
  cmd->add_option("--token-file", f->token_file,
                  "read the bearer token from this file (trailing "
                  "whitespace removed)")
      ->group("Connection");
  cmd->add_flag("--tls", f->channel.tls,
                "TLS with the system roots (implied by --tls-ca/--tls-cert)")
      ->group("Connection");
  cmd->add_option("--tls-ca", f->channel.ca_file,
                  "PEM CA certificates that verify the server")
      ->group("Connection");
  cmd->add_option("--tls-cert", f->channel.cert_file,
                  "PEM client certificate chain (mTLS; with --tls-key)")
      ->group("Connection");
  cmd->add_option("--tls-key", f->channel.key_file,
                  "PEM client private key (mTLS; with --tls-cert)")
      ->group("Connection");
  cmd->add_option("--tls-server-name", f->channel.tls_server_name,
                  "name to verify the server certificate against (default: "
                  "the target's host)")
      ->group("Connection");
}

void AddModelFlags(CLI::App* cmd, ConnectionFlags* f, bool with_bits) {
  cmd->add_option("--model", f->model.name, "model name")
      ->envname("FACETUNE_MODEL")
      ->capture_default_str();
  cmd->add_option("--version", f->model.version,
                  "model version (0 = the newest loaded)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--input-bits", f->client.input_position_bits,
                  "quantization of the meshes sent, bits (0 = raw float32)")
      ->check(CLI::Range(0, 30))
      ->capture_default_str();
  cmd->add_flag_callback(
      "--compact",
      [f] {
        f->client.compact_inputs = true;
        f->output.compact = true;
      },
      "entropy-code the quantized meshes sent and returned (Draco rANS, ~28% "
      "smaller, ~1.5 ms more CPU per mesh); default: fixed-width, faster");
  if (with_bits) {
    cmd->add_option("--bits", f->output.position_bits,
                    "quantization of the meshes returned, bits (0 = raw "
                    "float32)")
        ->check(CLI::Range(0, 30))
        ->capture_default_str();
  }
}

void AddNeutralFlags(CLI::App* cmd, fc::NeutralSelection* n) {
  cmd->add_option("--neutral-face", n->face,
                  "reference neutral: this face's style code (e.g. the same "
                  "person at rest); default: the model's neutral class");
  cmd->add_option("--neutral-code", n->code,
                  "reference neutral: a codes file's style (see encode)");
  cmd->add_option("--neutral-code-index", n->code_index,
                  "which entry of --neutral-code")
      ->capture_default_str();
}

// --token-file into client.token.
absl::Status ResolveToken(ConnectionFlags* f) {
  if (f->token_file.empty()) return absl::OkStatus();
  if (!f->client.token.empty()) {
    return absl::InvalidArgumentError("give --token or --token-file, not both");
  }
  auto text = facetune::ReadFileToString(f->token_file, 1 << 20);
  if (!text.ok()) return text.status();
  f->client.token = std::string(absl::StripAsciiWhitespace(*text));
  if (f->client.token.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(f->token_file, ": empty token file"));
  }
  return absl::OkStatus();
}

int Fail(const std::string& command, const absl::Status& status) {
  std::cerr << "facetune " << command << ": "
            << absl::StatusCodeToString(status.code()) << ": "
            << status.message() << "\n";
  return kExitFailure;
}

}  // namespace

int main(int argc, char** argv) {
  facetune::DisableMutexDeadlockDetection();  // core/util/mutex_mode.h
  CLI::App app{
      "facetune: expression transfer between 3D face meshes (FaceTuneGAN).\n"
      "Mesh formats, by extension: .obj .ply .off .stl .drc (Draco).\n"
      "Exit codes: 0 success, 1 a call/file/job failed, 2 bad command line."};
  app.require_subcommand(1);

  // convert -----------------------------------------------------------------
  facetune::ConvertOptions convert;
  std::string method = "edgebreaker";
  CLI::App* convert_cmd = app.add_subcommand(
      "convert", "Convert a mesh file to another format (chosen by extension)");
  convert_cmd->add_option("input", convert.input, "Input mesh file")
      ->required();
  convert_cmd->add_option("output", convert.output, "Output mesh file")
      ->required();
  convert_cmd
      ->add_option("--bits", convert.write.draco.position_bits,
                   "Draco position quantization bits per coordinate (1-30)")
      ->check(CLI::Range(1, 30))
      ->capture_default_str();
  convert_cmd
      ->add_option("--speed", convert.write.draco.speed,
                   "Draco speed: 0 smallest .. 10 fastest")
      ->check(CLI::Range(0, 10))
      ->capture_default_str();
  const std::map<std::string, facetune::DracoMethod> methods = {
      {"edgebreaker", facetune::DracoMethod::kEdgebreaker},
      {"sequential", facetune::DracoMethod::kSequential},
      {"positions", facetune::DracoMethod::kPositionsOnly}};
  convert_cmd
      ->add_option("--method", method,
                   "Draco method: edgebreaker (smallest, vertex order kept), "
                   "sequential (faces kept in order), positions (no faces)")
      ->check(CLI::IsMember({"edgebreaker", "sequential", "positions"}))
      ->capture_default_str();
  bool ascii = false;
  convert_cmd->add_flag("--ascii", ascii, "Write PLY and STL as ASCII");
  convert_cmd->add_flag("!--quiet", convert.verbose, "No summary line");

  // render ------------------------------------------------------------------
  facetune::RenderCommand render;
  CLI::App* render_cmd = app.add_subcommand(
      "render",
      "Render mesh files into one PNG contact sheet, a labelled tile each "
      "(no server); --reference colours each vertex by its distance to a "
      "mesh of the same topology");
  render_cmd->add_option("inputs", render.inputs, "mesh files")->required();
  render_cmd->add_option("-o,--out", render.output, "PNG file to write")
      ->required();
  render_cmd
      ->add_option("--labels", render.labels,
                   "one label per input, comma-separated (default: the file "
                   "names without extension)")
      ->delimiter(',');
  render_cmd
      ->add_option("--columns", render.columns, "tiles per row (0: one row)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  render_cmd->add_option("--size", render.tile, "tile size, pixels")
      ->check(CLI::Range(16, 4096))
      ->capture_default_str();
  render_cmd
      ->add_option("--yaw", render.yaw_deg,
                   "degrees about +y (positive shows the face's -x side)")
      ->capture_default_str();
  render_cmd
      ->add_option("--pitch", render.pitch_deg,
                   "degrees about +x after the yaw (positive shows the top)")
      ->capture_default_str();
  render_cmd->add_flag("!--own-framing", render.shared_framing,
                       "fit each tile to its own mesh (default: one framing "
                       "box for all, so tiles share a scale)");
  render_cmd->add_option(
      "--reference", render.reference,
      "colour by per-vertex distance to this mesh (e.g. the neutral face), "
      "Turbo map with a colour bar");
  render_cmd
      ->add_option("--max-mm", render.max_mm,
                   "top of the colour scale with --reference, mesh units")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  render_cmd->add_flag("!--quiet", render.verbose, "No summary line");

  ConnectionFlags conn;
  conn.channel.target = absl::StrCat("localhost:", fc::kDefaultServerPort);
  conn.client.retry.retries = 3;

  // models ------------------------------------------------------------------
  fc::ModelsCommand models;
  CLI::App* models_cmd = app.add_subcommand(
      "models",
      "List the loaded models (ListModels), or describe one (GetModel) with "
      "--model");
  AddConnectionFlags(models_cmd, &conn);
  models_cmd->add_option("--model", models.name,
                         "describe this model (GetModel)");
  models_cmd
      ->add_option("--version", models.version,
                   "with --model: the version (0 = newest)")
      ->check(CLI::NonNegativeNumber);
  models_cmd->add_option("--template", models.template_output,
                         "with --model: write the template mesh here");
  models_cmd->add_flag("--json", models.json, "print JSON");

  // encode ------------------------------------------------------------------
  fc::EncodeCommand encode;
  CLI::App* encode_cmd = app.add_subcommand(
      "encode", "Content and style codes of faces (Encode) into a JSON file");
  AddConnectionFlags(encode_cmd, &conn);
  AddModelFlags(encode_cmd, &conn, /*with_bits=*/false);
  encode_cmd->add_option("inputs", encode.inputs, "face mesh files")
      ->required();
  encode_cmd
      ->add_option("-o,--out", encode.output,
                   "codes file to write ('-' = stdout)")
      ->capture_default_str();

  // decode ------------------------------------------------------------------
  fc::DecodeCommand decode;
  CLI::App* decode_cmd = app.add_subcommand(
      "decode",
      "Faces from a codes file (Decode), one output per code; the model is "
      "the codes file's unless --model or --version is given");
  AddConnectionFlags(decode_cmd, &conn);
  AddModelFlags(decode_cmd, &conn, /*with_bits=*/true);
  decode_cmd->add_option("codes", decode.codes, "codes file (from encode)")
      ->required()
      ->check(CLI::ExistingFile);
  decode_cmd
      ->add_option("outputs", decode.outputs,
                   "mesh files to write, one per code in order")
      ->required();

  // transfer ----------------------------------------------------------------
  fc::TransferCommand transfer;
  float transfer_alpha = 1.0f;
  CLI::App* transfer_cmd = app.add_subcommand(
      "transfer",
      "Put an expression on a face (Transfer): an expression class, another "
      "face's expression or a style code");
  AddConnectionFlags(transfer_cmd, &conn);
  AddModelFlags(transfer_cmd, &conn, /*with_bits=*/true);
  transfer_cmd->add_option("input", transfer.input, "content face")->required();
  transfer_cmd->add_option("output", transfer.output, "mesh file to write")
      ->required();
  transfer_cmd->add_option("-e,--expression", transfer.expression,
                           "expression class (see models --model NAME)");
  transfer_cmd->add_option("--style-mesh", transfer.style_mesh,
                           "copy the expression of this face");
  transfer_cmd->add_option(
      "--style-neutral", transfer.style_neutral,
      "with --style-mesh: the same person's neutral face; transfers the "
      "change from it (most accurate; keeps the source's support)");
  float transfer_support = 0.2f;
  CLI::Option* transfer_support_opt =
      transfer_cmd
          ->add_option("--support-mm", transfer_support,
                       "with --style-neutral: vertices the source moved less "
                       "than this (mm) move proportionally less; 0: off "
                       "(default: the server's, 0.2)")
          ->check(CLI::NonNegativeNumber);
  transfer_cmd->add_option("--style-code", transfer.style_code,
                           "use the style of a codes file (see encode)");
  transfer_cmd
      ->add_option("--style-code-index", transfer.style_code_index,
                   "which entry of --style-code")
      ->capture_default_str();
  CLI::Option* transfer_alpha_opt = transfer_cmd->add_option(
      "--alpha", transfer_alpha,
      "intensity: 0 neutral, 1 the target (default), >1 exaggerated");
  AddNeutralFlags(transfer_cmd, &transfer.neutral);
  transfer_cmd->add_option("--codes-out", transfer.codes_output,
                           "also write the codes used to this codes file");

  // neutralize --------------------------------------------------------------
  fc::NeutralizeCommand neutralize;
  CLI::App* neutralize_cmd = app.add_subcommand(
      "neutralize", "The same person with a neutral expression (Neutralize)");
  AddConnectionFlags(neutralize_cmd, &conn);
  AddModelFlags(neutralize_cmd, &conn, /*with_bits=*/true);
  neutralize_cmd->add_option("input", neutralize.input, "face")->required();
  neutralize_cmd->add_option("output", neutralize.output, "mesh file to write")
      ->required();
  AddNeutralFlags(neutralize_cmd, &neutralize.neutral);

  // interpolate -------------------------------------------------------------
  fc::InterpolateCommand interpolate;
  CLI::App* interpolate_cmd = app.add_subcommand(
      "interpolate",
      "Blend two faces in content, style or both (Interpolate); writes "
      "OUT_DIR/000.EXT, 001.EXT, ... in --t order");
  AddConnectionFlags(interpolate_cmd, &conn);
  AddModelFlags(interpolate_cmd, &conn, /*with_bits=*/true);
  interpolate_cmd
      ->add_option("start", interpolate.start,
                   "start face (mesh file) or codes file (.json, entry 0)")
      ->required();
  interpolate_cmd->add_option("end", interpolate.end, "end face or codes file")
      ->required();
  interpolate_cmd
      ->add_option("output_dir", interpolate.output_dir, "directory to write")
      ->required();
  interpolate_cmd
      ->add_option("--t", interpolate.t,
                   "blend parameters (0 = start, 1 = end; others extrapolate)")
      ->required()
      ->delimiter(',');
  interpolate_cmd
      ->add_option("--space", interpolate.space, "content | style | both")
      ->check(CLI::IsMember({"content", "style", "both"}))
      ->capture_default_str();
  interpolate_cmd
      ->add_option("--format", interpolate.format,
                   "output extension: obj ply off stl drc")
      ->check(CLI::IsMember({"obj", "ply", "off", "stl", "drc"}))
      ->capture_default_str();

  // rig ---------------------------------------------------------------------
  fc::RigCommand rig;
  float rig_alpha = 1.0f;
  CLI::App* rig_cmd = app.add_subcommand(
      "rig",
      "A blendshape rig for a face (GenerateRig): OUT_DIR/<expression>.EXT "
      "per class, then OUT_DIR/rig.json");
  AddConnectionFlags(rig_cmd, &conn);
  AddModelFlags(rig_cmd, &conn, /*with_bits=*/true);
  rig_cmd->add_option("input", rig.input, "the avatar's face")->required();
  rig_cmd->add_option("output_dir", rig.output_dir, "directory to write")
      ->required();
  rig_cmd
      ->add_option("-e,--expressions", rig.expressions,
                   "classes to generate (default: every class)")
      ->delimiter(',');
  CLI::Option* rig_alpha_opt =
      rig_cmd->add_option("--alpha", rig_alpha, "intensity (default 1)");
  AddNeutralFlags(rig_cmd, &rig.neutral);
  rig_cmd
      ->add_option("--format", rig.format,
                   "output extension: obj ply off stl drc")
      ->check(CLI::IsMember({"obj", "ply", "off", "stl", "drc"}))
      ->capture_default_str();

  // batch -------------------------------------------------------------------
  fc::BatchOptions batch;
  float batch_alpha = 1.0f;
  std::string batch_rpc;
  CLI::App* batch_cmd = app.add_subcommand(
      "batch",
      "Many jobs (transfer, neutralize, rig or encode) from a jobs file or "
      "an input directory/glob, concurrently, with retries; exits 1 when any "
      "job failed");
  AddConnectionFlags(batch_cmd, &conn);
  AddModelFlags(batch_cmd, &conn, /*with_bits=*/true);
  batch_cmd
      ->add_option("rpc", batch_rpc, "transfer | neutralize | rig | encode")
      ->required()
      ->check(CLI::IsMember({"transfer", "neutralize", "rig", "encode"}));
  CLI::Option* jobs_opt = batch_cmd->add_option(
      "--jobs", batch.jobs_file,
      "jobs file: .csv (header row) or .jsonl, see client/README.md");
  CLI::Option* inputs_opt = batch_cmd->add_option(
      "--inputs", batch.inputs,
      "every mesh file in this directory, or matching this glob (quote it)");
  batch_cmd->add_option("--out", batch.output_dir,
                        "output directory for --inputs");
  jobs_opt->excludes(inputs_opt);
  batch_cmd
      ->add_option("--format", batch.format,
                   "output extension for --inputs (default: the input's)")
      ->check(CLI::IsMember({"", "obj", "ply", "off", "stl", "drc"}));
  batch_cmd
      ->add_option("-c,--concurrency", batch.concurrency, "requests in flight")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  batch_cmd->add_flag("--skip-existing", batch.skip_existing,
                      "skip jobs whose output exists (resume)");
  batch_cmd->add_option("-e,--expression", batch.defaults.expression,
                        "default expression (transfer)");
  batch_cmd->add_option("--style-mesh", batch.defaults.style_mesh,
                        "default style face (transfer)");
  CLI::Option* batch_alpha_opt = batch_cmd->add_option(
      "--alpha", batch_alpha, "default intensity (transfer, rig)");
  batch_cmd->add_option("--neutral-face", batch.defaults.neutral_face,
                        "default neutral face (transfer, neutralize, rig)");
  batch_cmd
      ->add_option("--expressions", batch.defaults.expressions,
                   "default classes (rig)")
      ->delimiter(',');
  std::string progress = "auto";
  batch_cmd
      ->add_option("--progress", progress,
                   "auto (a bar on a terminal, else lines) | bar | lines | "
                   "none")
      ->check(CLI::IsMember({"auto", "bar", "lines", "none"}))
      ->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kExitUsage;
  }
  facetune::QuietMeshIoInfoLog();

  if (*convert_cmd) {
    convert.write.draco.method = methods.at(method);
    convert.write.binary = !ascii;
    const absl::Status status = facetune::RunConvert(convert);
    if (!status.ok()) {
      std::cerr << "facetune convert: " << status.message() << "\n";
      return kExitFailure;
    }
    return 0;
  }

  if (*render_cmd) {
    const absl::Status status = facetune::RunRender(render, std::cout);
    if (!status.ok()) return Fail("render", status);
    return 0;
  }

  CLI::App* cmd = app.get_subcommands().front();
  const std::string name = cmd->get_name();
  if (const absl::Status s = ResolveToken(&conn); !s.ok()) {
    std::cerr << "facetune " << name << ": " << s.message() << "\n";
    return kExitUsage;
  }
  auto channel = fc::MakeChannel(conn.channel);
  if (!channel.ok()) {
    std::cerr << "facetune " << name << ": " << channel.status().message()
              << "\n";
    return kExitUsage;
  }
  auto stub = facetune::v1::FaceTune::NewStub(*channel);
  fc::FaceTuneClient client(stub.get(), conn.client);

  absl::Status status;
  if (cmd == models_cmd) {
    status = fc::RunModels(client, models, std::cout);
  } else if (cmd == encode_cmd) {
    encode.model = conn.model;
    status = fc::RunEncode(client, encode, std::cout);
  } else if (cmd == decode_cmd) {
    decode.model = conn.model;
    if (decode_cmd->get_option("--model")->count() == 0 &&
        decode_cmd->get_option("--version")->count() == 0) {
      decode.model.name.clear();  // the codes file's model
    }
    decode.output = conn.output;
    status = fc::RunDecode(client, decode);
  } else if (cmd == transfer_cmd) {
    transfer.model = conn.model;
    transfer.output_options = conn.output;
    if (transfer_alpha_opt->count() > 0) transfer.alpha = transfer_alpha;
    if (transfer_support_opt->count() > 0)
      transfer.support_mm = transfer_support;
    status = fc::RunTransfer(client, transfer);
  } else if (cmd == neutralize_cmd) {
    neutralize.model = conn.model;
    neutralize.output_options = conn.output;
    status = fc::RunNeutralize(client, neutralize);
  } else if (cmd == interpolate_cmd) {
    interpolate.model = conn.model;
    interpolate.output_options = conn.output;
    status = fc::RunInterpolate(client, interpolate);
  } else if (cmd == rig_cmd) {
    rig.model = conn.model;
    rig.output_options = conn.output;
    if (rig_alpha_opt->count() > 0) rig.alpha = rig_alpha;
    status = fc::RunRig(client, rig);
  } else if (cmd == batch_cmd) {
    if (jobs_opt->count() == 0 && inputs_opt->count() == 0) {
      std::cerr << "facetune batch: give --jobs FILE or --inputs DIR|GLOB\n";
      return kExitUsage;
    }
    if (inputs_opt->count() > 0 && batch.output_dir.empty()) {
      std::cerr << "facetune batch: --inputs needs --out DIR\n";
      return kExitUsage;
    }
    auto rpc = fc::ParseBatchRpc(batch_rpc);
    if (!rpc.ok()) return Fail(name, rpc.status());
    batch.rpc = *rpc;
    batch.model = conn.model;
    batch.output_options = conn.output;
    if (batch_alpha_opt->count() > 0) batch.defaults.alpha = batch_alpha;
    if (progress == "auto") {
      batch.progress = isatty(STDERR_FILENO) ? fc::ProgressStyle::kBar
                                             : fc::ProgressStyle::kLines;
    } else if (progress == "bar") {
      batch.progress = fc::ProgressStyle::kBar;
    } else if (progress == "lines") {
      batch.progress = fc::ProgressStyle::kLines;
    } else {
      batch.progress = fc::ProgressStyle::kNone;
    }
    auto summary = fc::RunBatch(client, batch, std::cerr);
    if (!summary.ok()) return Fail(name, summary.status());
    fc::PrintBatchSummary(*summary, std::cout);
    return summary->failed > 0 ? kExitFailure : 0;
  }
  if (!status.ok()) return Fail(name, status);
  return 0;
}
