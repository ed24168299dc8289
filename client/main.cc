// facetune: the command-line client.
//
//   facetune convert IN OUT [--bits N] [--method M] [--speed S] [--ascii]
//
// Further subcommands (one per RPC, batch jobs) arrive with the service
// (issue #5).
#include <iostream>
#include <map>
#include <string>

#include "CLI/CLI.hpp"
#include "client/convert.h"

int main(int argc, char** argv) {
  CLI::App app{
      "facetune: expression transfer between 3D face meshes (FaceTuneGAN).\n"
      "Mesh formats, by extension: .obj .ply .off .stl .drc (Draco)."};
  app.require_subcommand(1);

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

  CLI11_PARSE(app, argc, argv);
  facetune::QuietMeshIoInfoLog();

  if (*convert_cmd) {
    convert.write.draco.method = methods.at(method);
    convert.write.binary = !ascii;
    const absl::Status status = facetune::RunConvert(convert);
    if (!status.ok()) {
      std::cerr << "facetune convert: " << status.message() << "\n";
      return 1;
    }
  }
  return 0;
}
