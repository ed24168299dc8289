#include "server/server.h"

#include <glog/logging.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include <algorithm>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"

namespace facetune::server {

// Shared with the repository's swap callback, which may run on the poll
// thread at any time: the server pointer is cleared under the mutex before
// the server goes away.
struct Server::Readiness {
  std::mutex mu;
  // The main server's and the health server's; empty: stopped.
  std::vector<grpc::HealthCheckServiceInterface*> health;
  Telemetry* telemetry = nullptr;  // told about every swap until Shutdown()
  bool draining = false;
  bool have_models = false;
  bool ready = false;  // what "facetune.v1.FaceTune" was last set to

  void Update() {  // mu held
    ready = have_models && !draining;
    for (auto* h : health) h->SetServingStatus(kFaceTuneServiceName, ready);
  }
};

namespace {

// How often the drain checks whether the service is idle.
constexpr std::chrono::milliseconds kDrainPoll(5);

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> MainCredentials(
    const TlsOptions& tls) {
  if (tls.cert_chain_pem.empty() != tls.private_key_pem.empty()) {
    return absl::InvalidArgumentError(
        "TLS needs both a certificate chain and its private key");
  }
  if (!tls.enabled()) {
    if (!tls.client_ca_pem.empty() || tls.require_client_cert) {
      return absl::InvalidArgumentError(
          "client certificate options need TLS (a certificate and key)");
    }
    return grpc::InsecureServerCredentials();
  }
  if (tls.require_client_cert && tls.client_ca_pem.empty()) {
    return absl::InvalidArgumentError(
        "requiring client certificates needs the client CA");
  }
  grpc::SslServerCredentialsOptions o(
      tls.client_ca_pem.empty()
          ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
          : (tls.require_client_cert
                 ? GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY
                 : GRPC_SSL_REQUEST_CLIENT_CERTIFICATE_AND_VERIFY));
  o.pem_root_certs = tls.client_ca_pem;
  o.pem_key_cert_pairs.push_back({tls.private_key_pem, tls.cert_chain_pem});
  return grpc::SslServerCredentials(o);
}

absl::Status CheckMemoryOptions(const ServerOptions& options) {
  if (options.service.memory_budget_bytes < options.max_message_bytes) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the memory budget for calls (", options.service.memory_budget_bytes,
        " bytes) must hold one message of the largest size (",
        options.max_message_bytes, " bytes)"));
  }
  if (options.transport_memory_bytes <= 0) {
    return absl::InvalidArgumentError("gRPC's memory quota must be positive");
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::unique_ptr<Server>> Server::Start(
    ModelRepository* repository, const ServerOptions& options,
    Telemetry* telemetry) {
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> creds =
      MainCredentials(options.tls);
  if (!creds.ok()) return creds.status();
  RETURN_IF_ERROR(CheckMemoryOptions(options));
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();

  std::unique_ptr<Server> s(new Server());
  s->repository_ = repository;
  s->readiness_ = std::make_shared<Readiness>();
  s->service_ =
      std::make_unique<FaceTuneService>(repository, options.service, telemetry);
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options.address, *creds, &s->port_);
  // gRPC sets SO_REUSEPORT by default: a second server on a busy port would
  // share it silently. Refuse instead.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.SetMaxReceiveMessageSize(options.max_message_bytes);
  builder.SetMaxSendMessageSize(options.max_message_bytes);
  grpc::ResourceQuota quota("facetune-server");
  quota.Resize(static_cast<size_t>(options.transport_memory_bytes));
  builder.SetResourceQuota(quota);
  builder.AddChannelArgument(
      GRPC_ARG_MAX_CONCURRENT_STREAMS,
      std::max(1, options.service.max_inflight + options.service.max_streams));
  builder.RegisterService(s->service_.get());
  s->server_ = builder.BuildAndStart();
  if (s->server_ == nullptr || s->port_ == 0) {
    return absl::UnavailableError(absl::StrCat(
        "cannot listen on ", options.address,
        options.tls.enabled() ? " (in use, not an address, or TLS material "
                                "gRPC rejects?)"
                              : " (in use or not an address?)"));
  }
  if (!options.health_address.empty()) {
    // Health only: the default health service, no FaceTune.
    grpc::ServerBuilder hb;
    hb.AddListeningPort(options.health_address,
                        grpc::InsecureServerCredentials(), &s->health_port_);
    hb.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
    s->health_server_ = hb.BuildAndStart();
    if (s->health_server_ == nullptr || s->health_port_ == 0) {
      return absl::UnavailableError(
          absl::StrCat("cannot listen on ", options.health_address,
                       " (health port; in use or not an address?)"));
    }
  }
  {
    std::lock_guard<std::mutex> lock(s->readiness_->mu);
    s->readiness_->health.push_back(s->server_->GetHealthCheckService());
    if (s->health_server_ != nullptr) {
      s->readiness_->health.push_back(
          s->health_server_->GetHealthCheckService());
    }
    for (auto* h : s->readiness_->health) h->SetServingStatus("", true);
    s->readiness_->have_models = repository->size() > 0;
    s->readiness_->Update();
    s->readiness_->telemetry = telemetry;
    if (telemetry != nullptr) {
      telemetry->ModelsLoaded(*repository->snapshot());
      for (const ModelLoadFailure& f : *repository->failures()) {
        telemetry->ModelLoadFailed(f.name, f.version);
      }
    }
  }
  repository->SetOnLoadFailure([r = s->readiness_](const ModelLoadFailure& f) {
    std::lock_guard<std::mutex> lock(r->mu);
    if (r->telemetry != nullptr)
      r->telemetry->ModelLoadFailed(f.name, f.version);
  });
  repository->SetOnSwap(
      [r = s->readiness_](const ModelRepository::Snapshot& snap) {
        std::lock_guard<std::mutex> lock(r->mu);
        if (r->telemetry != nullptr) r->telemetry->ModelsLoaded(snap);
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

void Server::WaitUntilQuiet(std::chrono::system_clock::time_point deadline) {
  using Clock = std::chrono::system_clock;
  int64_t received = service_->calls_received();
  Clock::time_point quiet_since = Clock::now();
  for (Clock::time_point now = quiet_since; now < deadline;
       now = Clock::now()) {
    const int64_t r = service_->calls_received();
    if (r != received || service_->inflight() > 0 ||
        service_->open_streams() > 0) {
      received = r;
      quiet_since = now;
    } else if (now - quiet_since >= kQuietBeforeStop) {
      return;
    }
    std::this_thread::sleep_for(kDrainPoll);
  }
}

void Server::Shutdown(std::chrono::system_clock::time_point deadline) {
  if (shut_down_ || server_ == nullptr) return;
  shut_down_ = true;
  {
    std::lock_guard<std::mutex> lock(readiness_->mu);
    readiness_->draining = true;
    readiness_->Update();
  }
  service_->StartDraining();
  WaitUntilQuiet(deadline);
  server_->Shutdown(deadline);
  server_->Wait();
  // Probes see the main server's drain until it has stopped.
  if (health_server_ != nullptr) {
    health_server_->Shutdown(std::chrono::system_clock::now());
    health_server_->Wait();
  }
  std::lock_guard<std::mutex> lock(readiness_->mu);
  readiness_->health.clear();
  readiness_->telemetry = nullptr;
}

}  // namespace facetune::server
