// `facetune retarget` (client/retarget.h): a performance onto an avatar
// through the Retarget stream.
#include <unistd.h>

#include <iostream>
#include <memory>

#include "CLI/CLI.hpp"
#include "client/cli_commands.h"
#include "client/cli_connection.h"
#include "client/retarget.h"

namespace facetune::client::cli {

void AddRetargetCommand(CLI::App& app, int* exit_code) {
  struct State {
    ConnectionFlags conn;
    RetargetCommand retarget;
  };
  auto s = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(
      "retarget",
      "A performance onto an avatar (Retarget stream): the performer's face "
      "per frame (--frames) or a Live Link Face CSV of ARKit weights "
      "(--weights) in, the avatar's frames out (a mesh sequence, or an "
      "animated .glb for --weights); a stream the server drains resumes on "
      "the channel with the same model version");
  AddConnectionFlags(cmd, &s->conn, /*target_alias=*/false);
  AddModelFlags(cmd, &s->conn, /*with_bits=*/true);
  RetargetCommand& r = s->retarget;
  cmd->add_option("--target", r.target, "the avatar's face")->required();
  CLI::Option* frames = cmd->add_option(
      "--frames", r.frames,
      "the performer's frames: a directory of meshes or a glob, in name "
      "order");
  CLI::Option* weights = cmd->add_option(
      "--weights", r.weights_csv,
      "a Live Link Face CSV (Timecode, BlendShapeCount, 52 ARKit weights, "
      "9 rotations per row)");
  frames->excludes(weights);
  cmd->add_option("--performer-neutral", r.performer_neutral,
                  "the performer at rest: frames become changes from it "
                  "(more accurate)");
  cmd->add_option("--out", r.out,
                  "output directory (a sequence), or a .glb with --weights "
                  "(the avatar's rig animated by the take)")
      ->required();
  cmd->add_option("--format", r.format,
                  "extension of a sequence's files: obj ply off stl drc")
      ->check(CLI::IsMember({"obj", "ply", "off", "stl", "drc"}))
      ->capture_default_str();
  cmd->add_option("--fps", r.fps, "frames per second of the input")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_flag("--smoothing", r.smoothing,
                "temporal smoothing (1-euro filter at its defaults)");
  cmd->add_flag("--latest-only", r.latest_only,
                "let the server skip frames that queue up (live use)");
  cmd->callback([s, frames, weights, exit_code] {
    if (frames->count() + weights->count() != 1) {
      std::cerr << "facetune retarget: give one of --frames or --weights\n";
      *exit_code = kExitUsage;
      return;
    }
    *exit_code =
        RunWithClient("retarget", &s->conn, [&](FaceTuneClient& client) {
          s->retarget.model = s->conn.model;
          s->retarget.output_options = s->conn.output;
          s->retarget.terminal = isatty(STDERR_FILENO) != 0;
          return ExitCode("retarget",
                          RunRetarget(client, s->retarget, std::cerr));
        });
  });
}

}  // namespace facetune::client::cli
