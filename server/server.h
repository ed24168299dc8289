// Server: the gRPC server of facetune-server: FaceTuneService, grpc.health.v1
// (gRPC's default health service) and server reflection, on a main port and
// an optional health port, with readiness that follows the model repository.
//
// Health: "" is SERVING from Start() on; "facetune.v1.FaceTune" is SERVING
// while at least one model is loaded and the server is not draining.
//
// The main port is plaintext, TLS or mutual TLS (ServerOptions::tls). The
// health port is a second, plaintext grpc::Server that carries
// grpc.health.v1 only (and reflection, a process-wide plugin), mirroring the
// main server's statuses: kubelet gRPC probes cannot speak TLS, and
// FaceTune calls must not bypass TLS or auth through it.
//
// Process-wide effects: Start() calls grpc::EnableDefaultHealthCheckService
// and grpc::reflection::InitProtoReflectionServerBuilderPlugin, both global
// switches of gRPC that apply to every server built afterwards.
#ifndef FACETUNE_SERVER_SERVER_H_
#define FACETUNE_SERVER_SERVER_H_

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "core/util/limits.h"
#include "server/facetune_service.h"
#include "server/model_repository.h"
#include "server/telemetry.h"

namespace facetune::server {

inline constexpr char kFaceTuneServiceName[] = "facetune.v1.FaceTune";

// TLS for the main port: PEM text, not file names (main() reads the files).
struct TlsOptions {
  // Server certificate chain and private key; both empty: plaintext.
  std::string cert_chain_pem;
  std::string private_key_pem;
  // CAs that client certificates must chain to; empty: no client
  // certificates are requested. With it, a client certificate that is sent
  // is verified.
  std::string client_ca_pem;
  // Mutual TLS: a handshake without a valid client certificate fails.
  // Requires client_ca_pem.
  bool require_client_cert = false;

  bool enabled() const { return !cert_chain_pem.empty(); }
};

struct ServerOptions {
  // Main listening address, e.g. "0.0.0.0:8080"; port 0 picks a free one
  // (see port()).
  std::string address = "0.0.0.0:8080";
  // Health port address (plaintext, health only); empty: none.
  std::string health_address;
  TlsOptions tls;
  // Largest message received or sent, bytes: the largest mesh plus room for
  // the rest of the request.
  int max_message_bytes = kMaxMessageBytes;
  // gRPC's own memory for the main port's connections (grpc::ResourceQuota):
  // the transport's buffers, among them messages still arriving, which no
  // handler has seen yet. Near it, gRPC shrinks the flow-control windows it
  // grants, so senders slow down instead of the process growing.
  int64_t transport_memory_bytes = int64_t{128} << 20;
  FaceTuneServiceOptions service;
};

class Server {
 public:
  // Builds and starts the server over `repository` (which must outlive
  // it), reporting to `telemetry` (null: none; used until Shutdown()), and
  // hooks readiness and the model series to the repository's reloads.
  // InvalidArgument for inconsistent TLS options (a certificate without a
  // key or the reverse, a required client certificate without a CA; PEM
  // contents are checked by gRPC when it binds) and for a memory budget
  // smaller than one message of max_message_bytes; Unavailable when a port
  // cannot be bound or the TLS material is rejected.
  //
  // Each connection carries at most service.max_inflight calls plus
  // service.max_streams Retarget streams at once (HTTP/2
  // MAX_CONCURRENT_STREAMS; an open stream holds no in-flight slot between
  // frames): a client's calls beyond it wait on the client's side instead
  // of arriving as messages nothing can run yet.
  static absl::StatusOr<std::unique_ptr<Server>> Start(
      ModelRepository* repository, const ServerOptions& options,
      Telemetry* telemetry = nullptr);
  ~Server();  // Shutdown() with no grace if still running

  int port() const { return port_; }
  int health_port() const { return health_port_; }
  FaceTuneService& service() { return *service_; }
  // Whether "facetune.v1.FaceTune" is SERVING (models loaded, not draining).
  bool ready() const;

  // Drain: readiness NOT_SERVING and new FaceTune calls UNAVAILABLE; waits
  // until no admitted call runs and no call has arrived for
  // kQuietBeforeStop (bounded by `deadline`), then
  // grpc::Server::Shutdown(deadline): calls still in flight get until
  // `deadline`, then are cancelled. Waits for the server to stop.
  // Idempotent.
  //
  // Why not grpc::Server::Shutdown at once: from the moment it starts until
  // a client has read its GOAWAY, gRPC (1.51, the callback API's request
  // matcher) cancels every call that arrives on an open connection before
  // any handler sees it, and the client gets CANCELLED, a code it does not
  // retry elsewhere. Under load a client sends its next call as soon as the
  // last one is answered, so such a call is likely; while gRPC still runs,
  // the service answers it UNAVAILABLE instead.
  void Shutdown(std::chrono::system_clock::time_point deadline);

  // How long the service must have been idle (no admitted call running, no
  // call arriving) before gRPC shuts down: a client's next call, sent when
  // its last one was answered, is on the wire for about a round trip.
  static constexpr std::chrono::milliseconds kQuietBeforeStop{100};

 private:
  struct Readiness;
  Server() = default;
  // Waits until the service has been idle for kQuietBeforeStop, or until
  // `deadline`.
  void WaitUntilQuiet(std::chrono::system_clock::time_point deadline);

  ModelRepository* repository_ = nullptr;
  std::unique_ptr<FaceTuneService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<grpc::Server> health_server_;  // null without a health port
  std::shared_ptr<Readiness> readiness_;
  int port_ = 0;
  int health_port_ = 0;
  bool shut_down_ = false;
};

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_SERVER_H_
