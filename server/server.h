// Server: the gRPC server of facetune-server: FaceTuneService, grpc.health.v1
// (gRPC's default health service) and server reflection, on a main port and
// an optional health port, with readiness that follows the model repository.
//
// Health: "" is SERVING from Start() on; "facetune.v1.FaceTune" is SERVING
// while at least one model is loaded and the server is not draining.
//
// The health port is a second listening port of the same grpc::Server, so it
// carries every service, in plaintext, like the main port (there is no TLS
// yet); kubelet probes use it so that the main port can later require TLS.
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
#include "server/facetune_service.h"
#include "server/model_repository.h"

namespace facetune::server {

inline constexpr char kFaceTuneServiceName[] = "facetune.v1.FaceTune";

struct ServerOptions {
  // Main listening address, e.g. "0.0.0.0:8080"; port 0 picks a free one
  // (see port()).
  std::string address = "0.0.0.0:8080";
  // Health port address; empty: none.
  std::string health_address;
  // Largest message received or sent, bytes: 64 MiB of mesh plus room for
  // the rest of the request.
  int max_message_bytes = (64 << 20) + (1 << 20);
  FaceTuneServiceOptions service;
};

class Server {
 public:
  // Builds and starts the server over `repository` (which must outlive it)
  // and hooks readiness to its reloads. Unavailable when a port cannot be
  // bound.
  static absl::StatusOr<std::unique_ptr<Server>> Start(
      ModelRepository* repository, const ServerOptions& options);
  ~Server();  // Shutdown() with no grace if still running

  int port() const { return port_; }
  int health_port() const { return health_port_; }
  FaceTuneService& service() { return *service_; }
  // Whether "facetune.v1.FaceTune" is SERVING (models loaded, not draining).
  bool ready() const;

  // Drain: readiness NOT_SERVING, new FaceTune calls UNAVAILABLE, then
  // grpc::Server::Shutdown(deadline): calls in flight get until `deadline`,
  // then are cancelled. Waits for the server to stop. Idempotent.
  void Shutdown(std::chrono::system_clock::time_point deadline);

 private:
  struct Readiness;
  Server() = default;

  ModelRepository* repository_ = nullptr;
  std::unique_ptr<FaceTuneService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<Readiness> readiness_;
  int port_ = 0;
  int health_port_ = 0;
  bool shut_down_ = false;
};

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_SERVER_H_
