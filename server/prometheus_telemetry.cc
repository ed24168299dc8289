#include "server/prometheus_telemetry.h"

#include <prometheus/text_serializer.h>

#include <set>
#include <vector>

#include "absl/strings/str_cat.h"
#include "facetune/v1/facetune.pb.h"
#include "google/protobuf/descriptor.h"

namespace facetune::server {
namespace {

// Request latency: 1 ms .. 30 s (an untrained 6,706-vertex Transfer takes
// tens of ms on 2 cores; batches and queueing take longer).
const prometheus::Histogram::BucketBoundaries& LatencyBuckets() {
  static const auto* const kBuckets =
      new prometheus::Histogram::BucketBoundaries{
          0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1,
          0.25,  0.5,    1,     2.5,  5,     10,   30};
  return *kBuckets;
}

// One Draco mesh: 50 us .. 1 s.
const prometheus::Histogram::BucketBoundaries& CodecBuckets() {
  static const auto* const kBuckets =
      new prometheus::Histogram::BucketBoundaries{
          0.00005, 0.0001, 0.00025, 0.0005, 0.001, 0.0025,
          0.005,   0.01,   0.025,   0.05,   0.1,   1};
  return *kBuckets;
}

}  // namespace

PrometheusTelemetry::PrometheusTelemetry()
    : registry_(std::make_shared<prometheus::Registry>()),
      requests_(prometheus::BuildCounter()
                    .Name("facetune_requests_total")
                    .Help("facetune.v1.FaceTune calls finished, by method and "
                          "gRPC status code")
                    .Register(*registry_)),
      latency_(prometheus::BuildHistogram()
                   .Name("facetune_request_duration_seconds")
                   .Help("facetune.v1.FaceTune call latency in the server "
                         "(handler entry to finish), by method")
                   .Register(*registry_)),
      inflight_(prometheus::BuildGauge()
                    .Name("facetune_inflight_requests")
                    .Help("facetune.v1.FaceTune calls admitted and not "
                          "finished (at most --max-inflight)")
                    .Register(*registry_)
                    .Add({})),
      bytes_in_(prometheus::BuildCounter()
                    .Name("facetune_mesh_received_bytes_total")
                    .Help("Draco mesh bytes decoded from requests, by method")
                    .Register(*registry_)),
      bytes_out_(prometheus::BuildCounter()
                     .Name("facetune_mesh_sent_bytes_total")
                     .Help("Draco mesh bytes sent in responses, by method")
                     .Register(*registry_)),
      codec_(prometheus::BuildHistogram()
                 .Name("facetune_codec_duration_seconds")
                 .Help("time to decode or encode one Draco mesh, by op "
                       "(decode, encode)")
                 .Register(*registry_)),
      decode_(codec_.Add({{"op", "decode"}}, CodecBuckets())),
      encode_(codec_.Add({{"op", "encode"}}, CodecBuckets())),
      model_time_(prometheus::BuildHistogram()
                      .Name("facetune_model_duration_seconds")
                      .Help("time of the model computation of one call (no "
                            "decoding or encoding), by method")
                      .Register(*registry_)),
      models_loaded_(prometheus::BuildGauge()
                         .Name("facetune_models_loaded")
                         .Help("model versions loaded")
                         .Register(*registry_)
                         .Add({})),
      model_info_(prometheus::BuildGauge()
                      .Name("facetune_model_info")
                      .Help("1 for every loaded model version")
                      .Register(*registry_)),
      model_load_(prometheus::BuildGauge()
                      .Name("facetune_model_load_seconds")
                      .Help("time to load a model version (read, build, "
                            "template encoding)")
                      .Register(*registry_)),
      model_load_failures_(
          prometheus::BuildCounter()
              .Name("facetune_model_load_failures_total")
              .Help("bundles that failed to load, once per change of the file")
              .Register(*registry_)) {
  const google::protobuf::ServiceDescriptor* service =
      v1::TransferRequest::descriptor()->file()->FindServiceByName("FaceTune");
  for (int i = 0; service != nullptr && i < service->method_count(); ++i) {
    const std::string& rpc = service->method(i)->name();
    rpcs_.emplace(rpc, MakeRpcSeries(rpc));
  }
}

PrometheusTelemetry::RpcSeries PrometheusTelemetry::MakeRpcSeries(
    const std::string& rpc) {
  RpcSeries s;
  s.latency = &latency_.Add({{"rpc", rpc}}, LatencyBuckets());
  s.bytes_in = &bytes_in_.Add({{"rpc", rpc}});
  s.bytes_out = &bytes_out_.Add({{"rpc", rpc}});
  s.model_time = &model_time_.Add({{"rpc", rpc}}, LatencyBuckets());
  return s;
}

void PrometheusTelemetry::AddInflight(int delta) { inflight_.Increment(delta); }

void PrometheusTelemetry::CallFinished(absl::string_view rpc,
                                       absl::StatusCode code, double seconds,
                                       int64_t mesh_bytes_in,
                                       int64_t mesh_bytes_out) {
  const std::string method(rpc);
  // absl's canonical code names are gRPC's ("OK", "INVALID_ARGUMENT", ...).
  requests_.Add({{"rpc", method}, {"code", absl::StatusCodeToString(code)}})
      .Increment();
  const auto it = rpcs_.find(rpc);
  const RpcSeries s = it != rpcs_.end() ? it->second : MakeRpcSeries(method);
  s.latency->Observe(seconds);
  s.bytes_in->Increment(static_cast<double>(mesh_bytes_in));
  s.bytes_out->Increment(static_cast<double>(mesh_bytes_out));
}

void PrometheusTelemetry::CodecTime(CodecOp op, double seconds) {
  (op == CodecOp::kDecode ? decode_ : encode_).Observe(seconds);
}

void PrometheusTelemetry::ModelTime(absl::string_view rpc, double seconds) {
  const auto it = rpcs_.find(rpc);
  const RpcSeries s =
      it != rpcs_.end() ? it->second : MakeRpcSeries(std::string(rpc));
  s.model_time->Observe(seconds);
}

void PrometheusTelemetry::ModelLoadFailed(const std::string& name,
                                          int64_t version) {
  model_load_failures_.Add({{"name", name}, {"version", absl::StrCat(version)}})
      .Increment();
}

void PrometheusTelemetry::ModelsLoaded(
    const ModelRepository::Snapshot& snapshot) {
  std::lock_guard<std::mutex> lock(models_mu_);
  std::set<std::pair<std::string, int64_t>> now;
  int count = 0;
  for (const auto& [name, versions] : snapshot) {
    for (const auto& [version, m] : versions) {
      ++count;
      const auto key = std::make_pair(name, version);
      now.insert(key);
      const prometheus::Labels labels{{"name", name},
                                      {"version", absl::StrCat(version)}};
      ModelSeries& s = models_[key];
      if (s.info == nullptr) {
        s.info = &model_info_.Add(labels);
        s.info->Set(1);
        s.load = &model_load_.Add(labels);
      }
      // A changed bundle reloads under the same key: keep the latest time.
      s.load->Set(m->load_seconds);
    }
  }
  for (auto it = models_.begin(); it != models_.end();) {
    if (now.count(it->first) != 0) {
      ++it;
      continue;
    }
    model_info_.Remove(it->second.info);
    model_load_.Remove(it->second.load);
    it = models_.erase(it);
  }
  models_loaded_.Set(count);
}

std::string PrometheusTelemetry::Render() const {
  return prometheus::TextSerializer().Serialize(registry_->Collect());
}

}  // namespace facetune::server
