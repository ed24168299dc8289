#include "client/channel.h"

#include <grpcpp/security/credentials.h>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"

namespace facetune::client {

absl::StatusOr<std::string> ResolveLbPolicy(const ChannelOptions& options) {
  if (options.lb.empty()) {
    return absl::StartsWith(options.target, "dns:") ? "round_robin"
                                                    : "pick_first";
  }
  if (options.lb == "round_robin" || options.lb == "pick_first") {
    return options.lb;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown load-balancing policy '", options.lb,
                   "' (round_robin or pick_first)"));
}

absl::StatusOr<grpc::ChannelArguments> MakeChannelArguments(
    const ChannelOptions& options) {
  ASSIGN_OR_RETURN(const std::string lb, ResolveLbPolicy(options));
  grpc::ChannelArguments args;
  args.SetServiceConfigJSON(
      absl::StrCat(R"({"loadBalancingConfig": [{")", lb, R"(": {}}]})"));
  args.SetMaxReceiveMessageSize(options.max_message_bytes);
  args.SetMaxSendMessageSize(options.max_message_bytes);
  if (!options.tls_server_name.empty()) {
    args.SetSslTargetNameOverride(options.tls_server_name);
  }
  return args;
}

absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> MakeCredentials(
    const ChannelOptions& options) {
  const bool tls = options.tls || !options.ca_file.empty() ||
                   !options.cert_file.empty() || !options.key_file.empty();
  if (!tls) return grpc::InsecureChannelCredentials();
  if (options.cert_file.empty() != options.key_file.empty()) {
    return absl::InvalidArgumentError(
        "--tls-cert and --tls-key go together (mTLS)");
  }
  grpc::SslCredentialsOptions ssl;
  if (!options.ca_file.empty()) {
    ASSIGN_OR_RETURN(ssl.pem_root_certs, ReadFileToString(options.ca_file));
  }
  if (!options.cert_file.empty()) {
    ASSIGN_OR_RETURN(ssl.pem_cert_chain, ReadFileToString(options.cert_file));
    ASSIGN_OR_RETURN(ssl.pem_private_key, ReadFileToString(options.key_file));
  }
  return grpc::SslCredentials(ssl);
}

absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(
    const ChannelOptions& options) {
  ASSIGN_OR_RETURN(const grpc::ChannelArguments args,
                   MakeChannelArguments(options));
  ASSIGN_OR_RETURN(const std::shared_ptr<grpc::ChannelCredentials> creds,
                   MakeCredentials(options));
  return grpc::CreateCustomChannel(options.target, creds, args);
}

std::string StatusCodeName(grpc::StatusCode code) {
  // grpc::StatusCode and absl::StatusCode number the canonical codes alike.
  const std::string name =
      absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
  return name.empty() ? absl::StrCat("CODE_", static_cast<int>(code)) : name;
}

}  // namespace facetune::client
