// The single-call subcommands of `facetune`: models, encode, decode,
// transfer, neutralize, interpolate and rig (client/commands.h), one RPC
// each over a client made from the connection flags.
#include <iostream>
#include <memory>
#include <string>

#include "CLI/CLI.hpp"
#include "client/cli_commands.h"
#include "client/cli_connection.h"
#include "client/commands.h"

namespace facetune::client::cli {

void AddModelsCommand(CLI::App& app, int* exit_code) {
  struct State {
    ConnectionFlags conn;
    ModelsCommand models;
  };
  auto s = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(
      "models",
      "List the loaded models (ListModels), or describe one (GetModel) with "
      "--model");
  AddConnectionFlags(cmd, &s->conn);
  cmd->add_option("--model", s->models.name, "describe this model (GetModel)");
  cmd->add_option("--version", s->models.version,
                  "with --model: the version (0 = newest)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--template", s->models.template_output,
                  "with --model: write the template mesh here (any mesh "
                  "format; .glb for stock glTF loaders, in template order)");
  cmd->add_flag("--json", s->models.json, "print JSON");
  cmd->callback([s, exit_code] {
    *exit_code = RunWithClient("models", &s->conn, [&](FaceTuneClient& client) {
      return ExitCode("models", RunModels(client, s->models, std::cout));
    });
  });
}

void AddEncodeCommand(CLI::App& app, int* exit_code) {
  struct State {
    ConnectionFlags conn;
    EncodeCommand encode;
  };
  auto s = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(
      "encode", "Content and style codes of faces (Encode) into a JSON file");
  AddConnectionFlags(cmd, &s->conn);
  AddModelFlags(cmd, &s->conn, /*with_bits=*/false);
  cmd->add_option("inputs", s->encode.inputs, "face mesh files")->required();
  cmd->add_option("-o,--out", s->encode.output,
                  "codes file to write ('-' = stdout)")
      ->capture_default_str();
  cmd->callback([s, exit_code] {
    *exit_code = RunWithClient("encode", &s->conn, [&](FaceTuneClient& client) {
      s->encode.model = s->conn.model;
      return ExitCode("encode", RunEncode(client, s->encode, std::cout));
    });
  });
}

void AddDecodeCommand(CLI::App& app, int* exit_code) {
  struct State {
    ConnectionFlags conn;
    DecodeCommand decode;
  };
  auto s = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(
      "decode",
      "Faces from a codes file (Decode), one output per code; the model is "
      "the codes file's unless --model or --version is given");
  AddConnectionFlags(cmd, &s->conn);
  AddModelFlags(cmd, &s->conn, /*with_bits=*/true);
  cmd->add_option("codes", s->decode.codes, "codes file (from encode)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("outputs", s->decode.outputs,
                  "mesh files to write, one per code in order")
      ->required();
  cmd->callback([s, cmd, exit_code] {
    *exit_code = RunWithClient("decode", &s->conn, [&](FaceTuneClient& client) {
      s->decode.model = s->conn.model;
      if (cmd->get_option("--model")->count() == 0 &&
          cmd->get_option("--version")->count() == 0) {
        s->decode.model.name.clear();  // the codes file's model
      }
      s->decode.output = s->conn.output;
      return ExitCode("decode", RunDecode(client, s->decode));
    });
  });
}

void AddTransferCommand(CLI::App& app, int* exit_code) {
  struct State {
    ConnectionFlags conn;
    TransferCommand transfer;
    float alpha = 1.0f;
    float support = 0.2f;
  };
  auto s = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(
      "transfer",
      "Put an expression on a face (Transfer): an expression class, another "
      "face's expression or a style code");
  AddConnectionFlags(cmd, &s->conn);
  AddModelFlags(cmd, &s->conn, /*with_bits=*/true);
  TransferCommand& t = s->transfer;
  cmd->add_option("input", t.input, "content face")->required();
  cmd->add_option("output", t.output, "mesh file to write")->required();
  cmd->add_option("-e,--expression", t.expression,
                  "expression class (see models --model NAME)");
  cmd->add_option("--style-mesh", t.style_mesh,
                  "copy the expression of this face");
  cmd->add_option("--style-neutral", t.style_neutral,
                  "with --style-mesh: the same person's neutral face; "
                  "transfers the change from it (most accurate; keeps the "
                  "source's support)");
  CLI::Option* support_opt =
      cmd->add_option("--support-mm", s->support,
                      "with --style-neutral: vertices the source moved less "
                      "than this (mm) move proportionally less; 0: off "
                      "(default: the server's, 0.2)")
          ->check(CLI::NonNegativeNumber);
  cmd->add_option("--style-code", t.style_code,
                  "use the style of a codes file (see encode)");
  cmd->add_option("--style-code-index", t.style_code_index,
                  "which entry of --style-code")
      ->capture_default_str();
  CLI::Option* alpha_opt = cmd->add_option(
      "--alpha", s->alpha,
      "intensity: 0 neutral, 1 the target (default), >1 exaggerated");
  AddNeutralFlags(cmd, &t.neutral);
  cmd->add_option("--codes-out", t.codes_output,
                  "also write the codes used to this codes file");
  cmd->callback([s, alpha_opt, support_opt, exit_code] {
    *exit_code =
        RunWithClient("transfer", &s->conn, [&](FaceTuneClient& client) {
          s->transfer.model = s->conn.model;
          s->transfer.output_options = s->conn.output;
          if (alpha_opt->count() > 0) s->transfer.alpha = s->alpha;
          if (support_opt->count() > 0) s->transfer.support_mm = s->support;
          return ExitCode("transfer", RunTransfer(client, s->transfer));
        });
  });
}

void AddNeutralizeCommand(CLI::App& app, int* exit_code) {
  struct State {
    ConnectionFlags conn;
    NeutralizeCommand neutralize;
  };
  auto s = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(
      "neutralize", "The same person with a neutral expression (Neutralize)");
  AddConnectionFlags(cmd, &s->conn);
  AddModelFlags(cmd, &s->conn, /*with_bits=*/true);
  cmd->add_option("input", s->neutralize.input, "face")->required();
  cmd->add_option("output", s->neutralize.output, "mesh file to write")
      ->required();
  AddNeutralFlags(cmd, &s->neutralize.neutral);
  cmd->callback([s, exit_code] {
    *exit_code =
        RunWithClient("neutralize", &s->conn, [&](FaceTuneClient& client) {
          s->neutralize.model = s->conn.model;
          s->neutralize.output_options = s->conn.output;
          return ExitCode("neutralize", RunNeutralize(client, s->neutralize));
        });
  });
}

void AddInterpolateCommand(CLI::App& app, int* exit_code) {
  struct State {
    ConnectionFlags conn;
    InterpolateCommand interpolate;
  };
  auto s = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(
      "interpolate",
      "Blend two faces in content, style or both (Interpolate); writes "
      "OUT_DIR/000.EXT, 001.EXT, ... in --t order");
  AddConnectionFlags(cmd, &s->conn);
  AddModelFlags(cmd, &s->conn, /*with_bits=*/true);
  InterpolateCommand& c = s->interpolate;
  cmd->add_option("start", c.start,
                  "start face (mesh file) or codes file (.json, entry 0)")
      ->required();
  cmd->add_option("end", c.end, "end face or codes file")->required();
  cmd->add_option("output_dir", c.output_dir, "directory to write")->required();
  cmd->add_option("--t", c.t,
                  "blend parameters (0 = start, 1 = end; others extrapolate)")
      ->required()
      ->delimiter(',');
  cmd->add_option("--space", c.space, "content | style | both")
      ->check(CLI::IsMember({"content", "style", "both"}))
      ->capture_default_str();
  cmd->add_option("--format", c.format, "output extension: obj ply off stl drc")
      ->check(CLI::IsMember({"obj", "ply", "off", "stl", "drc"}))
      ->capture_default_str();
  cmd->callback([s, exit_code] {
    *exit_code =
        RunWithClient("interpolate", &s->conn, [&](FaceTuneClient& client) {
          s->interpolate.model = s->conn.model;
          s->interpolate.output_options = s->conn.output;
          return ExitCode("interpolate",
                          RunInterpolate(client, s->interpolate));
        });
  });
}

void AddRigCommand(CLI::App& app, int* exit_code) {
  struct State {
    ConnectionFlags conn;
    RigCommand rig;
    float alpha = 1.0f;
  };
  auto s = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(
      "rig",
      "A blendshape rig for a face (GenerateRig): OUT_DIR/<expression>.EXT "
      "per class, then OUT_DIR/rig.json; or, for an output ending in .glb, "
      "one binary glTF with a morph target per shape (docs/gltf-rigs.md)");
  AddConnectionFlags(cmd, &s->conn);
  AddModelFlags(cmd, &s->conn, /*with_bits=*/true);
  cmd->add_option("input", s->rig.input, "the avatar's face")->required();
  cmd->add_option("output", s->rig.output_dir,
                  "directory to write, or a .glb file")
      ->required();
  cmd->add_option("-e,--expressions", s->rig.expressions,
                  "classes to generate (default: every class)")
      ->delimiter(',');
  CLI::Option* alpha_opt =
      cmd->add_option("--alpha", s->alpha, "intensity (default 1)");
  AddNeutralFlags(cmd, &s->rig.neutral);
  cmd->add_option("--format", s->rig.format,
                  "output extension: obj ply off stl drc")
      ->check(CLI::IsMember({"obj", "ply", "off", "stl", "drc"}))
      ->capture_default_str();
  cmd->add_option("--names", s->rig.names,
                  ".glb: target names, model (the model's classes) or arkit "
                  "(ICT-FaceKit's 53 shapes as ARKit's 51)")
      ->check(CLI::IsMember({"model", "arkit"}))
      ->capture_default_str();
  cmd->add_flag("!--no-quantize", s->rig.quantize,
                ".glb: float positions instead of KHR_mesh_quantization "
                "(int16, within 0.005 mm)");
  cmd->add_flag("--meshopt", s->rig.meshopt,
                ".glb: EXT_meshopt_compression (lossless, ~30% smaller; the "
                "loader needs meshoptimizer's decoder)");
  cmd->callback([s, alpha_opt, exit_code] {
    *exit_code = RunWithClient("rig", &s->conn, [&](FaceTuneClient& client) {
      s->rig.model = s->conn.model;
      s->rig.output_options = s->conn.output;
      if (alpha_opt->count() > 0) s->rig.alpha = s->alpha;
      return ExitCode("rig", RunRig(client, s->rig));
    });
  });
}

}  // namespace facetune::client::cli
