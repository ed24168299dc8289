// The flags every RPC subcommand of the `facetune` command line shares
// (connection, model, output quantization, reference neutral), and running
// a subcommand over a FaceTuneClient built from them. Used by
// client/cli_rpc_commands.cc and client/cli_batch_command.cc.
#ifndef FACETUNE_CLIENT_CLI_CONNECTION_H_
#define FACETUNE_CLIENT_CLI_CONNECTION_H_

#include <functional>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "client/channel.h"
#include "client/commands.h"
#include "client/rpc_client.h"

namespace facetune::client::cli {

// What AddConnectionFlags and AddModelFlags bind to.
struct ConnectionFlags {
  // The command line's defaults: localhost:kDefaultServerPort, 3 retries.
  ConnectionFlags();

  ChannelOptions channel;
  ClientOptions client;
  std::string token_file;
  ModelSelection model;
  OutputSelection output;
};

// The "Connection" group: --server (alias --target unless
// `target_alias` is false: `facetune retarget --target` names the avatar),
// --lb, --deadline, --retries, --retry-backoff, --token, --token-file and
// the --tls* options.
void AddConnectionFlags(CLI::App* cmd, ConnectionFlags* f,
                        bool target_alias = true);

// --model, --version, --input-bits, --compact and, with `with_bits`, --bits
// (the quantization of the meshes returned).
void AddModelFlags(CLI::App* cmd, ConnectionFlags* f, bool with_bits);

// --neutral-face, --neutral-code, --neutral-code-index.
void AddNeutralFlags(CLI::App* cmd, NeutralSelection* n);

// Prints "facetune COMMAND: CODE: message" on stderr; returns kExitFailure.
int Fail(const std::string& command, const absl::Status& status);

// kExitOk when `status` is OK, else Fail(command, status).
int ExitCode(const std::string& command, const absl::Status& status);

// Reads --token-file into the token, makes the channel and a client over it
// and returns run(client). A token or channel error is printed as
// "facetune COMMAND: message" and returns kExitUsage without calling `run`.
int RunWithClient(const std::string& command, ConnectionFlags* flags,
                  const std::function<int(FaceTuneClient&)>& run);

}  // namespace facetune::client::cli

#endif  // FACETUNE_CLIENT_CLI_CONNECTION_H_
