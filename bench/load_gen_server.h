// The server facetune-loadgen loads: the real facetune-server binary started
// on a loopback port (--server-binary), and the channel to it or to a
// running one (--target).
#ifndef FACETUNE_BENCH_LOAD_GEN_SERVER_H_
#define FACETUNE_BENCH_LOAD_GEN_SERVER_H_

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "bench/load_gen_options.h"
#include "tests/testing/server_process.h"

namespace facetune::bench {

// facetune-server (o.server_binary on o.model_repository) on 127.0.0.1:`port`
// with `threads` libtorch threads, o.workers workers, room for
// `max_concurrency` calls in flight and o.server_args; no health or metrics
// port, no reload. Its output goes to o.server_log (default: a temporary
// file). SIGTERM (then SIGKILL after 20 s) on Stop().
absl::StatusOr<std::unique_ptr<testing::ServerProcess>> StartServer(
    const LoadGenOptions& o, int threads, int max_concurrency, int port);

// A plaintext channel to `address` with the facetune CLI's channel arguments
// (client/channel.h), reconnecting quickly if the server restarts.
absl::StatusOr<std::shared_ptr<grpc::Channel>> ConnectToServer(
    const std::string& address);

}  // namespace facetune::bench

#endif  // FACETUNE_BENCH_LOAD_GEN_SERVER_H_
