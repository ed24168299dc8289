// `facetune register` (client/register.h): a head of any topology fitted to
// the model's template.
#include <iostream>
#include <memory>

#include "CLI/CLI.hpp"
#include "client/cli_commands.h"
#include "client/cli_connection.h"
#include "client/register.h"

namespace facetune::client::cli {

void AddRegisterCommand(CLI::App& app, int* exit_code) {
  struct State {
    ConnectionFlags conn;
    RegisterCommand reg;
  };
  auto s = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(
      "register",
      "Fit the model's template to a head or face mesh of any topology, "
      "unit and pose (Register): write the registered face (template "
      "topology, the input of every other subcommand) and, with --report, "
      "the similarity to the head's frame, the residuals and each head "
      "vertex's place on the template");
  AddConnectionFlags(cmd, &s->conn);
  AddModelFlags(cmd, &s->conn, /*with_bits=*/false);
  cmd->add_option("head", s->reg.head, "the user's mesh (any topology)")
      ->required();
  cmd->add_option("output", s->reg.output, "the registered face")->required();
  cmd->add_option("--landmarks", s->reg.landmarks,
                  "68 lines 'x y z': ICT's 68 landmarks on the head, in its "
                  "frame (nan nan nan for one not known); default: found "
                  "automatically");
  cmd->add_option("--report", s->reg.report,
                  "JSON: similarity, residuals, correspondence");
  cmd->callback([s, exit_code] {
    *exit_code =
        RunWithClient("register", &s->conn, [&](FaceTuneClient& client) {
          s->reg.model = s->conn.model;
          return ExitCode("register", RunRegister(client, s->reg, std::cout));
        });
  });
}

}  // namespace facetune::client::cli
