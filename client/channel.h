// The facetune CLI's gRPC channel: target, TLS credentials, load balancing
// and message size. main() builds one channel and hands its stub to
// FaceTuneClient; nothing else creates channels.
//
// Load balancing: with lb "round_robin" the channel gets the service config
// {"loadBalancingConfig": [{"round_robin": {}}]}, so a target resolving to
// several addresses (dns:///name:port of a Kubernetes headless Service, or
// ipv4:a:p,b:p) spreads calls over all of them; "pick_first" sends every call
// to one. lb "" (auto) picks round_robin for dns:/// targets and pick_first
// for the rest.
#ifndef FACETUNE_CLIENT_CHANNEL_H_
#define FACETUNE_CLIENT_CHANNEL_H_

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "core/util/limits.h"

namespace facetune::client {

// facetune-server's default port (server/README.md).
inline constexpr int kDefaultServerPort = 8080;

struct ChannelOptions {
  // gRPC target: host:port, dns:///host:port, ipv4:a:p,b:p, unix:path.
  std::string target = "localhost:8080";
  // "" (auto), "round_robin" or "pick_first".
  std::string lb;
  // TLS: on when `tls` is set or any file below is given. `ca_file`: PEM
  // roots to verify the server (empty: the system roots); `cert_file` and
  // `key_file`: the client certificate chain and key, for mTLS (both or
  // neither).
  bool tls = false;
  std::string ca_file;
  std::string cert_file;
  std::string key_file;
  // Overrides the name the server certificate is checked against (tests,
  // IP targets); empty: the target's host.
  std::string tls_server_name;
  // Largest message sent or received, bytes (the server's limit: the
  // largest mesh plus room for the rest of the message).
  int max_message_bytes = kMaxMessageBytes;
};

// The LB policy `options` resolve to ("round_robin" or "pick_first");
// InvalidArgument for an unknown policy.
absl::StatusOr<std::string> ResolveLbPolicy(const ChannelOptions& options);

// The channel arguments for `options` (service config with the LB policy,
// message sizes, TLS name override).
absl::StatusOr<grpc::ChannelArguments> MakeChannelArguments(
    const ChannelOptions& options);

// Insecure or TLS credentials; the PEM files are read here (errors name
// them).
absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> MakeCredentials(
    const ChannelOptions& options);

// A channel to options.target (lazy: connecting happens on the first call).
absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(
    const ChannelOptions& options);

// The canonical name of a gRPC status code ("OK", "DEADLINE_EXCEEDED", the
// names absl::StatusCodeToString gives the same codes); "CODE_<n>" for a
// number outside them.
std::string StatusCodeName(grpc::StatusCode code);

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_CHANNEL_H_
