#include "bench/load_gen_baseline.h"

#include <chrono>
#include <cstdio>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "bench/proc_stats.h"
#include "core/mesh/draco_codec.h"
#include "core/util/status_macros.h"
#include "server/wire.h"

namespace facetune::bench {
namespace {

StyleSource StyleOf(const Workload& w) {
  if (w.style_neutral.has_value()) {
    return StyleFromChange{*w.style_face, *w.style_neutral};
  }
  if (w.style_face.has_value()) return StyleFromMesh{*w.style_face};
  return StyleFromClass{w.request.style().expression()};
}

// One in-process call as the server makes it: decode the request, the
// model, encode the output; the times appended to `r` when `record`. Returns
// when the encode ended.
absl::StatusOr<Clock::time_point> TimeOneCall(const FaceModel& model,
                                              const Workload& w,
                                              const StyleSource& style,
                                              const DracoEncodeOptions& enc,
                                              bool record, BaselineResult& r) {
  DracoDecodeOptions dec;  // as server/wire.cc decodes: FaceModel checks
  dec.validate.require_finite = false;
  const auto t0 = Clock::now();
  ASSIGN_OR_RETURN(Positions in, DecodeDracoPositionsWithTopology(
                                     w.request.contents(0).draco(),
                                     model.template_mesh(), dec));
  TransferRequest request{{std::move(in)}, style};
  const auto t1 = Clock::now();
  const double cpu1 = SelfCpuSeconds();
  ASSIGN_OR_RETURN(TransferResult out, model.Transfer(request));
  const double cpu2 = SelfCpuSeconds();
  const auto t2 = Clock::now();
  Mesh m;
  m.positions = std::move(out.faces[0]);
  ASSIGN_OR_RETURN(std::string bytes, EncodeDraco(m, enc));
  const auto t3 = Clock::now();
  if (record) {
    r.decode_ms.push_back(Ms(t1 - t0));
    r.model_ms.push_back(Ms(t2 - t1));
    r.encode_ms.push_back(Ms(t3 - t2));
    r.model_cpu_ms.push_back(1000 * (cpu2 - cpu1));
  }
  return t3;
}

}  // namespace

absl::StatusOr<BaselineModel> LoadBaselineModel(const LoadGenOptions& o,
                                                const v1::ModelInfo& info) {
  BaselineModel b;
  b.bundle_path = o.bundle;
  if (b.bundle_path.empty() && !o.model_repository.empty()) {
    b.bundle_path = absl::StrCat(o.model_repository, "/", info.model().name(),
                                 "/", info.model().version(), "/model.ftb");
  }
  if (b.bundle_path.empty()) {
    return absl::InvalidArgumentError(
        "the in-process baseline needs --bundle (or --model-repository); "
        "--no-model-baseline skips it");
  }
  ASSIGN_OR_RETURN(const BundleContents contents, ReadBundle(b.bundle_path));
  b.architecture = contents.architecture;
  ASSIGN_OR_RETURN(b.model, FaceModel::Create(contents));
  if (b.model->template_mesh().num_vertices() != info.vertex_count()) {
    return absl::InvalidArgumentError(
        absl::StrCat(b.bundle_path, " is not the served model (",
                     b.model->template_mesh().num_vertices(), " vs ",
                     info.vertex_count(), " vertices)"));
  }
  return b;
}

absl::StatusOr<BaselineResult> RunBaseline(const FaceModel& model,
                                           const Workload& w,
                                           v1::FaceTune::Stub* stub,
                                           double deadline_s, double seconds,
                                           int warmup_calls, double gap_ms) {
  const StyleSource style = StyleOf(w);
  // How the server encodes the response: positions only (the request asks
  // for no full mesh), at the request's bits and compact flag.
  ASSIGN_OR_RETURN(const DracoEncodeOptions enc,
                   server::ParseOutputOptions(w.request.output()));
  BaselineResult r;
  const auto end = Clock::now() + Seconds(seconds);
  for (int i = 0;; ++i) {
    const bool record = i >= warmup_calls;
    if (record && Clock::now() >= end) break;
    if (gap_ms > 0) {
      std::this_thread::sleep_for(
          std::chrono::microseconds(static_cast<int64_t>(gap_ms * 1000)));
    }
    ASSIGN_OR_RETURN(const Clock::time_point encoded,
                     TimeOneCall(model, w, style, enc, record, r));
    if (stub == nullptr) continue;
    grpc::ClientContext ctx;
    SetDeadline(ctx, deadline_s);
    v1::TransferResponse resp;
    const grpc::Status s = stub->Transfer(&ctx, w.request, &resp);
    if (record && s.ok()) r.grpc_ms.push_back(Ms(Clock::now() - encoded));
  }
  return r;
}

Json CodecSweep(const Positions& face, int reps) {
  Json out = Json::array();
  std::printf("\nPositions-only Draco on this face (median of %d calls, us)\n",
              reps);
  std::printf("%5s %6s %8s %8s %9s %9s %9s\n", "bits", "speed", "coding",
              "bytes", "encode", "decode", "both");
  Mesh m;
  m.positions = face;
  for (int bits : {15, 14, 0}) {
    for (int speed : {0, 5, 7, 10, -1}) {
      if (speed < 0 && bits == 0) continue;  // raw float32 is never coded
      DracoEncodeOptions o;
      o.method = DracoMethod::kPositionsOnly;
      o.position_bits = bits;
      o.speed = speed < 0 ? 7 : speed;
      o.entropy_coding = speed >= 0;  // -1: fixed-width
      std::vector<double> enc, dec;
      std::string bytes;
      for (int i = 0; i < reps; ++i) {
        const auto t0 = Clock::now();
        bytes = *EncodeDraco(m, o);
        const auto t1 = Clock::now();
        const absl::StatusOr<Mesh> back = DecodeDraco(bytes);
        const auto t2 = Clock::now();
        if (!back.ok()) return out;
        enc.push_back(1000 * Ms(t1 - t0));
        dec.push_back(1000 * Ms(t2 - t1));
      }
      const double e = Median(enc), d = Median(dec);
      std::printf("%5d %6d %8s %8zu %9.0f %9.0f %9.0f\n", bits, o.speed,
                  o.entropy_coding ? "rANS" : "fixed", bytes.size(), e, d,
                  e + d);
      out.push_back(Json{{"bits", bits},
                         {"speed", o.speed},
                         {"entropy_coding", o.entropy_coding},
                         {"bytes", bytes.size()},
                         {"encode_us", e},
                         {"decode_us", d}});
    }
  }
  return out;
}

}  // namespace facetune::bench
