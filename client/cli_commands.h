// The `facetune` command line (client/main.cc), one function per subcommand.
// Each Add*Command adds its subcommand to `app`, declares its options (with
// their defaults and help text) and sets its callback, which CLI11 runs
// after a successful parse: it calls the subcommand's function
// (client/commands.h, client/batch.h, client/convert.h, client/render.h) and
// stores the process exit code in *exit_code. The options are bound to state
// the callback owns, so they live as long as `app`; `exit_code` must outlive
// app.parse().
//
// Exit codes: kExitOk success; kExitFailure a call, a file or a batch job
// failed; kExitUsage bad command line (also an unreadable --token-file, bad
// TLS options, a batch without a job source).
//
// Subcommands are listed in `facetune --help` in the order they are added.
#ifndef FACETUNE_CLIENT_CLI_COMMANDS_H_
#define FACETUNE_CLIENT_CLI_COMMANDS_H_

namespace CLI {
class App;
}  // namespace CLI

namespace facetune::client::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

// Local subcommands, no server (client/cli_local_commands.cc).
void AddConvertCommand(CLI::App& app, int* exit_code);
void AddRenderCommand(CLI::App& app, int* exit_code);

// One RPC each (client/cli_rpc_commands.cc).
void AddModelsCommand(CLI::App& app, int* exit_code);
void AddEncodeCommand(CLI::App& app, int* exit_code);
void AddDecodeCommand(CLI::App& app, int* exit_code);
void AddTransferCommand(CLI::App& app, int* exit_code);
void AddNeutralizeCommand(CLI::App& app, int* exit_code);
void AddInterpolateCommand(CLI::App& app, int* exit_code);
void AddRigCommand(CLI::App& app, int* exit_code);

// A Retarget stream (client/cli_retarget_command.cc).
void AddRetargetCommand(CLI::App& app, int* exit_code);
// Register a head of any topology (client/cli_register_command.cc).
void AddRegisterCommand(CLI::App& app, int* exit_code);

// Many jobs of one RPC (client/cli_batch_command.cc).
void AddBatchCommand(CLI::App& app, int* exit_code);

}  // namespace facetune::client::cli

#endif  // FACETUNE_CLIENT_CLI_COMMANDS_H_
