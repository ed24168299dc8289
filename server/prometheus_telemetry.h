// PrometheusTelemetry: server/telemetry.h's Telemetry over a prometheus-cpp
// registry that this object owns (no global registry), rendered in the
// Prometheus text format (0.0.4) by Render(). Served on its own port by
// MetricsEndpoint (server/metrics_endpoint.h), not by prometheus-cpp's
// civetweb Exposer: see server/README.md, "Metrics", for why.
//
// Series (all prefixed facetune_, base units; server/README.md has the list):
//   facetune_requests_total{rpc,code}               counter
//   facetune_request_duration_seconds{rpc}          histogram
//   facetune_inflight_requests                      gauge
//   facetune_mesh_received_bytes_total{rpc}         counter
//   facetune_mesh_sent_bytes_total{rpc}             counter
//   facetune_codec_duration_seconds{op}             histogram (decode|encode)
//   facetune_model_duration_seconds{rpc}            histogram (the model alone)
//   facetune_models_loaded                          gauge
//   facetune_model_info{name,version}               gauge, always 1
//   facetune_model_load_seconds{name,version}       gauge
//
// The per-method series of every facetune.v1.FaceTune method exist (at 0)
// from construction on.
//
// Thread-safety: every method may be called from any thread.
#ifndef FACETUNE_SERVER_PROMETHEUS_TELEMETRY_H_
#define FACETUNE_SERVER_PROMETHEUS_TELEMETRY_H_

#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include "server/telemetry.h"

namespace facetune::server {

class PrometheusTelemetry final : public Telemetry {
 public:
  PrometheusTelemetry();
  PrometheusTelemetry(const PrometheusTelemetry&) = delete;
  PrometheusTelemetry& operator=(const PrometheusTelemetry&) = delete;

  void AddInflight(int delta) override;
  void CallFinished(absl::string_view rpc, absl::StatusCode code,
                    double seconds, int64_t mesh_bytes_in,
                    int64_t mesh_bytes_out) override;
  void CodecTime(CodecOp op, double seconds) override;
  void ModelTime(absl::string_view rpc, double seconds) override;
  void ModelsLoaded(const ModelRepository::Snapshot& snapshot) override;
  void ModelLoadFailed(const std::string& name, int64_t version) override;

  // Every series, in the Prometheus text exposition format.
  std::string Render() const;

 private:
  std::shared_ptr<prometheus::Registry> registry_;
  prometheus::Family<prometheus::Counter>& requests_;
  prometheus::Family<prometheus::Histogram>& latency_;
  prometheus::Gauge& inflight_;
  prometheus::Family<prometheus::Counter>& bytes_in_;
  prometheus::Family<prometheus::Counter>& bytes_out_;
  prometheus::Family<prometheus::Histogram>& codec_;
  prometheus::Histogram& decode_;
  prometheus::Histogram& encode_;
  prometheus::Family<prometheus::Histogram>& model_time_;
  prometheus::Gauge& models_loaded_;
  prometheus::Family<prometheus::Gauge>& model_info_;
  prometheus::Family<prometheus::Gauge>& model_load_;
  prometheus::Family<prometheus::Counter>& model_load_failures_;

  // The series of one FaceTune method, made once (Family::Add builds a
  // metric on every call, even for labels that exist).
  struct RpcSeries {
    prometheus::Histogram* latency = nullptr;
    prometheus::Counter* bytes_in = nullptr;
    prometheus::Counter* bytes_out = nullptr;
    prometheus::Histogram* model_time = nullptr;
  };
  RpcSeries MakeRpcSeries(const std::string& rpc);
  // Every method of facetune.v1.FaceTune; immutable after construction.
  std::map<std::string, RpcSeries, std::less<>> rpcs_;

  struct ModelSeries {
    prometheus::Gauge* info = nullptr;
    prometheus::Gauge* load = nullptr;
  };
  std::mutex models_mu_;  // guards models_ (swaps may come from any thread)
  std::map<std::pair<std::string, int64_t>, ModelSeries> models_;
};

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_PROMETHEUS_TELEMETRY_H_
