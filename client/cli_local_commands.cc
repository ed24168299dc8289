// `facetune convert` and `facetune render`: local file work, no server.
#include <iostream>
#include <map>
#include <memory>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "client/cli_commands.h"
#include "client/cli_connection.h"
#include "client/convert.h"
#include "client/render.h"

namespace facetune::client::cli {

void AddConvertCommand(CLI::App& app, int* exit_code) {
  struct State {
    ConvertOptions convert;
    std::string method = "edgebreaker";
    bool ascii = false;
  };
  auto s = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(
      "convert", "Convert a mesh file to another format (chosen by extension)");
  cmd->add_option("input", s->convert.input, "Input mesh file")->required();
  cmd->add_option("output", s->convert.output, "Output mesh file")->required();
  cmd->add_option("--bits", s->convert.write.draco.position_bits,
                  "Draco position quantization bits per coordinate (1-30)")
      ->check(CLI::Range(1, 30))
      ->capture_default_str();
  cmd->add_option("--speed", s->convert.write.draco.speed,
                  "Draco speed: 0 smallest .. 10 fastest")
      ->check(CLI::Range(0, 10))
      ->capture_default_str();
  cmd->add_option("--method", s->method,
                  "Draco method: edgebreaker (smallest, vertex order kept), "
                  "sequential (faces kept in order), positions (no faces)")
      ->check(CLI::IsMember({"edgebreaker", "sequential", "positions"}))
      ->capture_default_str();
  cmd->add_flag("--ascii", s->ascii, "Write PLY and STL as ASCII");
  cmd->add_flag("!--quiet", s->convert.verbose, "No summary line");
  cmd->callback([s, exit_code] {
    const std::map<std::string, DracoMethod> methods = {
        {"edgebreaker", DracoMethod::kEdgebreaker},
        {"sequential", DracoMethod::kSequential},
        {"positions", DracoMethod::kPositionsOnly}};
    s->convert.write.draco.method = methods.at(s->method);
    s->convert.write.binary = !s->ascii;
    const absl::Status status = RunConvert(s->convert);
    if (!status.ok()) {
      std::cerr << "facetune convert: " << status.message() << "\n";
      *exit_code = kExitFailure;
      return;
    }
    *exit_code = kExitOk;
  });
}

void AddRenderCommand(CLI::App& app, int* exit_code) {
  auto render = std::make_shared<RenderCommand>();
  CLI::App* cmd = app.add_subcommand(
      "render",
      "Render mesh files into one PNG contact sheet, a labelled tile each "
      "(no server); --reference colours each vertex by its distance to a "
      "mesh of the same topology");
  cmd->add_option("inputs", render->inputs, "mesh files")->required();
  cmd->add_option("-o,--out", render->output, "PNG file to write")->required();
  cmd->add_option("--labels", render->labels,
                  "one label per input, comma-separated (default: the file "
                  "names without extension)")
      ->delimiter(',');
  cmd->add_option("--columns", render->columns, "tiles per row (0: one row)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  cmd->add_option("--size", render->tile, "tile size, pixels")
      ->check(CLI::Range(16, 4096))
      ->capture_default_str();
  cmd->add_option("--yaw", render->yaw_deg,
                  "degrees about +y (positive shows the face's -x side)")
      ->capture_default_str();
  cmd->add_option("--pitch", render->pitch_deg,
                  "degrees about +x after the yaw (positive shows the top)")
      ->capture_default_str();
  cmd->add_flag("!--own-framing", render->shared_framing,
                "fit each tile to its own mesh (default: one framing box for "
                "all, so tiles share a scale)");
  cmd->add_option("--reference", render->reference,
                  "colour by per-vertex distance to this mesh (e.g. the "
                  "neutral face), Turbo map with a colour bar");
  cmd->add_option("--max-mm", render->max_mm,
                  "top of the colour scale with --reference, mesh units")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_flag("!--quiet", render->verbose, "No summary line");
  cmd->callback([render, exit_code] {
    *exit_code = ExitCode("render", RunRender(*render, std::cout));
  });
}

}  // namespace facetune::client::cli
