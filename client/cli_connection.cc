#include "client/cli_connection.h"

#include <iostream>
#include <memory>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "client/cli_commands.h"
#include "core/util/file.h"
#include "facetune/v1/facetune.grpc.pb.h"

namespace facetune::client::cli {
namespace {

// --token-file into client.token.
absl::Status ResolveToken(ConnectionFlags* f) {
  if (f->token_file.empty()) return absl::OkStatus();
  if (!f->client.token.empty()) {
    return absl::InvalidArgumentError("give --token or --token-file, not both");
  }
  auto text = ReadFileToString(f->token_file, 1 << 20);
  if (!text.ok()) return text.status();
  f->client.token = std::string(absl::StripAsciiWhitespace(*text));
  if (f->client.token.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(f->token_file, ": empty token file"));
  }
  return absl::OkStatus();
}

}  // namespace

ConnectionFlags::ConnectionFlags() {
  channel.target = absl::StrCat("localhost:", kDefaultServerPort);
  client.retry.retries = 3;
}

void AddConnectionFlags(CLI::App* cmd, ConnectionFlags* f, bool target_alias) {
  cmd->add_option(target_alias ? "--server,--target" : "--server",
                  f->channel.target,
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

void AddNeutralFlags(CLI::App* cmd, NeutralSelection* n) {
  cmd->add_option("--neutral-face", n->face,
                  "reference neutral: this face's style code (e.g. the same "
                  "person at rest); default: the model's neutral class");
  cmd->add_option("--neutral-code", n->code,
                  "reference neutral: a codes file's style (see encode)");
  cmd->add_option("--neutral-code-index", n->code_index,
                  "which entry of --neutral-code")
      ->capture_default_str();
}

int Fail(const std::string& command, const absl::Status& status) {
  std::cerr << "facetune " << command << ": "
            << absl::StatusCodeToString(status.code()) << ": "
            << status.message() << "\n";
  return kExitFailure;
}

int ExitCode(const std::string& command, const absl::Status& status) {
  return status.ok() ? kExitOk : Fail(command, status);
}

int RunWithClient(const std::string& command, ConnectionFlags* flags,
                  const std::function<int(FaceTuneClient&)>& run) {
  if (const absl::Status s = ResolveToken(flags); !s.ok()) {
    std::cerr << "facetune " << command << ": " << s.message() << "\n";
    return kExitUsage;
  }
  auto channel = MakeChannel(flags->channel);
  if (!channel.ok()) {
    std::cerr << "facetune " << command << ": " << channel.status().message()
              << "\n";
    return kExitUsage;
  }
  auto stub = v1::FaceTune::NewStub(*channel);
  FaceTuneClient client(stub.get(), flags->client);
  return run(client);
}

}  // namespace facetune::client::cli
