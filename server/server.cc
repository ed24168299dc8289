#include "server/server.h"

#include <glog/logging.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include <mutex>
#include <utility>

#include "absl/strings/str_cat.h"

namespace facetune::server {

// Shared with the repository's swap callback, which may run on the poll
// thread at any time: the server pointer is cleared under the mutex before
// the server goes away.
struct Server::Readiness {
  std::mutex mu;
  grpc::HealthCheckServiceInterface* health = nullptr;  // null: stopped
  bool draining = false;
  bool have_models = false;
  bool ready = false;  // what "facetune.v1.FaceTune" was last set to

  void Update() {  // mu held
    if (health == nullptr) return;
    ready = have_models && !draining;
    health->SetServingStatus(kFaceTuneServiceName, ready);
  }
};

absl::StatusOr<std::unique_ptr<Server>> Server::Start(
    ModelRepository* repository, const ServerOptions& options) {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();

  std::unique_ptr<Server> s(new Server());
  s->repository_ = repository;
  s->readiness_ = std::make_shared<Readiness>();
  s->service_ = std::make_unique<FaceTuneService>(repository, options.service);
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options.address, grpc::InsecureServerCredentials(),
                           &s->port_);
  if (!options.health_address.empty()) {
    builder.AddListeningPort(options.health_address,
                             grpc::InsecureServerCredentials(),
                             &s->health_port_);
  }
  // gRPC sets SO_REUSEPORT by default: a second server on a busy port would
  // share it silently. Refuse instead.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.SetMaxReceiveMessageSize(options.max_message_bytes);
  builder.SetMaxSendMessageSize(options.max_message_bytes);
  builder.RegisterService(s->service_.get());
  s->server_ = builder.BuildAndStart();
  if (s->server_ == nullptr || s->port_ == 0 ||
      (!options.health_address.empty() && s->health_port_ == 0)) {
    return absl::UnavailableError(
        absl::StrCat("cannot listen on ", options.address,
                     options.health_address.empty() ? "" : " and ",
                     options.health_address, " (in use or not an address?)"));
  }
  {
    std::lock_guard<std::mutex> lock(s->readiness_->mu);
    s->readiness_->health = s->server_->GetHealthCheckService();
    s->readiness_->health->SetServingStatus("", true);
    s->readiness_->have_models = repository->size() > 0;
    s->readiness_->Update();
  }
  repository->SetOnSwap(
      [r = s->readiness_](const ModelRepository::Snapshot& snap) {
        std::lock_guard<std::mutex> lock(r->mu);
        r->have_models = !snap.empty();
        r->Update();
      });
  return s;
}

bool Server::ready() const {
  std::lock_guard<std::mutex> lock(readiness_->mu);
  return readiness_->ready;
}

Server::~Server() { Shutdown(std::chrono::system_clock::now()); }

void Server::Shutdown(std::chrono::system_clock::time_point deadline) {
  if (shut_down_ || server_ == nullptr) return;
  shut_down_ = true;
  {
    std::lock_guard<std::mutex> lock(readiness_->mu);
    readiness_->draining = true;
    readiness_->Update();
  }
  service_->StartDraining();
  server_->Shutdown(deadline);
  server_->Wait();
  std::lock_guard<std::mutex> lock(readiness_->mu);
  readiness_->health = nullptr;
}

}  // namespace facetune::server
