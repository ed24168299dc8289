#include "bench/load_gen_server.h"

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/channel.h"
#include "core/util/status_macros.h"

namespace facetune::bench {

absl::StatusOr<std::unique_ptr<testing::ServerProcess>> StartServer(
    const LoadGenOptions& o, int threads, int max_concurrency, int port) {
  testing::ServerProcessOptions so;
  so.binary = o.server_binary;
  so.args = {"--model-repository",
             o.model_repository,
             "--host",
             "127.0.0.1",
             "--port",
             std::to_string(port),
             "--health-port",
             "0",
             "--metrics-port",
             "0",
             "--reload-seconds",
             "0",
             "--threads",
             std::to_string(threads),
             "--max-inflight",
             std::to_string(std::max(16, 2 * max_concurrency))};
  if (o.workers > 0) {
    so.args.push_back("--workers");
    so.args.push_back(std::to_string(o.workers));
  }
  so.args.insert(so.args.end(), o.server_args.begin(), o.server_args.end());
  so.log_path =
      o.server_log.empty()
          ? (std::filesystem::temp_directory_path() /
             absl::StrCat("facetune-loadgen-server-", getpid(), ".log"))
                .string()
          : o.server_log;
  return testing::ServerProcess::Start(so);
}

absl::StatusOr<std::shared_ptr<grpc::Channel>> ConnectToServer(
    const std::string& address) {
  client::ChannelOptions co;
  co.target = address;
  ASSIGN_OR_RETURN(grpc::ChannelArguments args,
                   client::MakeChannelArguments(co));
  // Reconnect quickly if the server restarts (gRPC's default backoff starts
  // at 1 s and grows 1.6x).
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(),
                                   args);
}

}  // namespace facetune::bench
