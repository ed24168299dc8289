// facetune: the command-line client (client/README.md).
//
//   facetune convert IN OUT            mesh file conversion (no server)
//   facetune render MESH... -o OUT.png pictures of meshes (no server)
//   facetune models|encode|decode|transfer|neutralize|interpolate|rig ...
//                                      one RPC of facetune.v1.FaceTune
//   facetune retarget --target AVATAR --frames DIR|--weights CSV --out OUT
//                                      a performance through the Retarget
//                                      stream
//   facetune register HEAD OUT [--landmarks FILE] [--report FILE.json]
//                                      a head of any topology on the template
//   facetune batch transfer|neutralize|rig|encode ...
//                                      many jobs, concurrently, with retries
//
// Exit codes: 0 success; 1 a call, a file or a batch job failed; 2 bad
// command line.
//
// The subcommands, their flags and what they run: client/cli_commands.h.
#include "CLI/CLI.hpp"
#include "client/cli_commands.h"
#include "core/mesh/mesh_io.h"
#include "core/util/mutex_mode.h"

int main(int argc, char** argv) {
  namespace cli = facetune::client::cli;
  facetune::DisableMutexDeadlockDetection();  // core/util/mutex_mode.h
  CLI::App app{
      "facetune: expression transfer between 3D face meshes (FaceTuneGAN).\n"
      "Mesh formats, by extension: .obj .ply .off .stl .drc (Draco).\n"
      "Exit codes: 0 success, 1 a call/file/job failed, 2 bad command line."};
  app.require_subcommand(1);
  int exit_code = cli::kExitOk;  // set by the parsed subcommand's callback
  cli::AddConvertCommand(app, &exit_code);
  cli::AddRenderCommand(app, &exit_code);
  cli::AddModelsCommand(app, &exit_code);
  cli::AddEncodeCommand(app, &exit_code);
  cli::AddDecodeCommand(app, &exit_code);
  cli::AddTransferCommand(app, &exit_code);
  cli::AddNeutralizeCommand(app, &exit_code);
  cli::AddInterpolateCommand(app, &exit_code);
  cli::AddRigCommand(app, &exit_code);
  cli::AddRetargetCommand(app, &exit_code);
  cli::AddRegisterCommand(app, &exit_code);
  cli::AddBatchCommand(app, &exit_code);

  // Before parsing: the subcommand runs from its callback, inside parse().
  facetune::QuietMeshIoInfoLog();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? cli::kExitOk : cli::kExitUsage;
  }
  return exit_code;
}
