// facetune-loadgen's workload: the served model, the one Transfer request
// every call sends, and the inputs as the server decodes them (for the
// in-process baseline).
#ifndef FACETUNE_BENCH_LOAD_GEN_WORKLOAD_H_
#define FACETUNE_BENCH_LOAD_GEN_WORKLOAD_H_

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "bench/load_gen_options.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/mesh.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "tests/testing/server_process.h"

namespace facetune::bench {

// Position bits of the server's output when a request leaves
// OutputOptions.position_bits unset (server/wire.cc).
inline constexpr int kServerOutputBits = kDefaultPositionBits;

struct Workload {
  v1::ModelInfo info;
  v1::TransferRequest request;
  Positions content;                    // as the server decodes it
  std::optional<Positions> style_face;  // ditto, with --style-mesh
  // Ditto, with --style-neutral (the request sends Style.change).
  std::optional<Positions> style_neutral;
  // "class smile" / "mesh FILE" / "change FILE from NEUTRAL"
  std::string style_label;
};

// The model to load: waits until the server lists one (or `name`, and
// `version` unless 0). With `server`, fails as soon as that process exits.
absl::StatusOr<v1::ModelInfo> WaitForModel(v1::FaceTune::Stub& stub,
                                           const std::string& name,
                                           int64_t version,
                                           testing::ServerProcess* server,
                                           double timeout_s);

// The request for `info` from o.content, o.expression or o.style_mesh (and
// o.style_neutral),
// o.input_bits, o.output_bits and o.compact.
absl::StatusOr<Workload> MakeWorkload(const LoadGenOptions& o,
                                      v1::ModelInfo info);

// Sets a deadline `seconds` from now (millisecond resolution).
void SetDeadline(grpc::ClientContext& ctx, double seconds);

// One call, checked: OK, one mesh of the model's vertex count.
absl::Status CheckOneCall(v1::FaceTune::Stub& stub, const Workload& w,
                          double deadline_s);

}  // namespace facetune::bench

#endif  // FACETUNE_BENCH_LOAD_GEN_WORKLOAD_H_
