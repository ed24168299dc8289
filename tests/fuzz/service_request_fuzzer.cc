// libFuzzer target over facetune.v1.FaceTune: mutated serialized requests of
// every RPC through the real FaceTuneService, in-process (service_fuzz.h
// describes the inputs and what counts as a finding).
//
// The same source builds the libFuzzer binary (clang, -fsanitize=fuzzer) and
// the corpus replay of the test suite (service_request_replay.cc's main(),
// any compiler).
#include <ATen/Parallel.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <stdlib.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/mesh/draco_codec.h"
#include "core/model/bundle.h"
#include "core/util/limits.h"
#include "facetune/v1/facetune.pb.h"
#include "google/protobuf/stubs/logging.h"
#include "server/facetune_service.h"
#include "server/model_repository.h"
#include "tests/fuzz/service_fuzz.h"
#include "tests/fuzz/tiny_bundle.h"

namespace facetune::fuzzing {
namespace {

namespace fs = std::filesystem;

ServiceFuzzStats stats;

[[noreturn]] void Fail(const std::string& what) {
  std::fprintf(stderr, "service_request_fuzzer: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

void Expect(bool ok, const std::string& what) {
  if (!ok) Fail(what);
}

struct Harness {
  std::unique_ptr<server::ModelRepository> repository;
  std::unique_ptr<server::FaceTuneService> service;
  std::unique_ptr<grpc::Server> server;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<grpc::GenericStub> stub;
  Mesh tiny_template;
  int only_rpc = -1;  // FACETUNE_FUZZ_RPC's index; -1: byte 0 picks
};

void WriteBundleOrDie(const fs::path& dir, int64_t version, bool residual) {
  absl::StatusOr<BundleContents> bundle = TinyBundle(version, residual);
  Expect(bundle.ok(), "TinyBundle: " + bundle.status().ToString());
  fs::create_directories(dir);
  const absl::Status s = WriteBundle((dir / "model.ftb").string(), *bundle);
  Expect(s.ok(), "WriteBundle: " + s.ToString());
}

// "tiny" 1 (decode) and 2 (residual), "broken" 1 (not a bundle), loaded once;
// the directory is gone afterwards (the repository does not poll).
std::unique_ptr<server::ModelRepository> LoadRepository() {
  const char* tmp = std::getenv("TMPDIR");
  std::string root = std::string(tmp != nullptr ? tmp : "/tmp") +
                     "/facetune-fuzz-repository-XXXXXX";
  Expect(mkdtemp(root.data()) != nullptr, "mkdtemp " + root);
  WriteBundleOrDie(fs::path(root) / kTinyModelName / "1", 1, false);
  WriteBundleOrDie(fs::path(root) / kTinyModelName / "2", 2, true);
  fs::create_directories(fs::path(root) / "broken" / "1");
  std::ofstream(fs::path(root) / "broken" / "1" / server::kBundleFileName)
      << "FTBUNDLE but not one";
  server::ModelRepositoryOptions o;
  o.root = root;
  auto repository = server::ModelRepository::Create(o);
  Expect(repository.ok(), "ModelRepository: " + repository.status().ToString());
  Expect((*repository)->size() == 2, "the repository did not load both tinys");
  std::error_code ec;
  fs::remove_all(root, ec);
  return *std::move(repository);
}

Harness* StartHarness() {
  // Most mutated inputs fail to parse, and protobuf logs each (invalid
  // UTF-8 in a string field): silence it, the stats count them.
  google::protobuf::SetLogHandler(nullptr);
  auto h = std::make_unique<Harness>();
  h->tiny_template = TinyTemplate();
  if (const char* rpc = std::getenv("FACETUNE_FUZZ_RPC"); rpc && *rpc) {
    for (int i = 0; i < kNumRpcs; ++i) {
      if (std::string(rpc) == kRpcNames[i]) h->only_rpc = i;
    }
    Expect(h->only_rpc >= 0, absl::StrCat("FACETUNE_FUZZ_RPC=", rpc,
                                          ": not an RPC of facetune.v1"));
  }
  h->repository = LoadRepository();
  server::FaceTuneServiceOptions so;
  so.workers = 1;
  so.worker_init = [](int) { at::set_num_threads(1); };
  h->service = std::make_unique<server::FaceTuneService>(h->repository.get(),
                                                         std::move(so));
  grpc::ServerBuilder builder;  // no port: in-process channels only
  builder.SetMaxReceiveMessageSize(kMaxMessageBytes);
  builder.SetMaxSendMessageSize(kMaxMessageBytes);
  builder.RegisterService(h->service.get());
  h->server = builder.BuildAndStart();
  Expect(h->server != nullptr, "grpc::ServerBuilder::BuildAndStart failed");
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(kMaxMessageBytes);
  args.SetMaxSendMessageSize(kMaxMessageBytes);
  h->channel = h->server->InProcessChannel(args);
  h->stub = std::make_unique<grpc::GenericStub>(h->channel);
  return h.release();
}

// Built on first use and never destroyed (libFuzzer exits from anywhere).
Harness& GetHarness() {
  static Harness* const harness = StartHarness();
  return *harness;
}

// One unary call of `rpc` with data[0, size) as its serialized request.
grpc::Status Call(Harness& h, int rpc, const uint8_t* data, size_t size,
                  std::string* response) {
  grpc::Slice slice(data, size);
  grpc::ByteBuffer in(&slice, 1), out;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(60));
  std::promise<grpc::Status> done;
  h.stub->UnaryCall(&context,
                    absl::StrCat("/facetune.v1.FaceTune/", kRpcNames[rpc]),
                    grpc::StubOptions(), &in, &out,
                    [&done](grpc::Status s) { done.set_value(std::move(s)); });
  const grpc::Status status = done.get_future().get();
  if (status.ok()) {
    std::vector<grpc::Slice> slices;
    Expect(out.Dump(&slices).ok(), "cannot read an OK response");
    for (const grpc::Slice& s : slices) {
      response->append(reinterpret_cast<const char*>(s.begin()), s.size());
    }
  }
  return status;
}

// --- What an OK response promises (facetune.proto) -------------------------

void ExpectRef(const v1::ModelRef& asked, const v1::ModelRef& served) {
  Expect(served.name() == asked.name(),
         "served model " + served.name() + " for " + asked.name());
  Expect(asked.version() == 0 ? served.version() > 0
                              : served.version() == asked.version(),
         absl::StrCat("served version ", served.version(), " for ",
                      asked.version()));
}

void ExpectMeshes(const Harness& h,
                  const google::protobuf::RepeatedPtrField<v1::Mesh>& meshes,
                  int expected, const char* what) {
  Expect(meshes.size() == expected,
         absl::StrCat(what, ": ", meshes.size(), " meshes for ", expected));
  DracoDecodeOptions o;
  o.require_checksum = true;  // outputs always carry the trailer
  for (int i = 0; i < meshes.size(); ++i) {
    const absl::StatusOr<Positions> p =
        DecodeDracoPositionsWithTopology(meshes[i].draco(), h.tiny_template, o);
    Expect(p.ok(), absl::StrCat(what, ": output mesh ", i,
                                " does not decode: ", p.status().ToString()));
  }
}

void ExpectCodes(const google::protobuf::RepeatedPtrField<v1::Codes>& codes,
                 int expected, const char* what) {
  Expect(codes.size() == expected,
         absl::StrCat(what, ": ", codes.size(), " codes for ", expected));
  const BundleArchitecture a;  // the tiny bundle's code sizes
  for (const v1::Codes& c : codes) {
    Expect(c.content_size() == a.content_dim && c.style_size() == a.style_dim,
           absl::StrCat(what, ": code sizes ", c.content_size(), ", ",
                        c.style_size()));
    for (const auto* values : {&c.content(), &c.style()}) {
      for (const float v : *values) {
        Expect(std::isfinite(v), absl::StrCat(what, ": a code is ", v));
      }
    }
  }
}

void CheckOk(const Harness& h, const v1::EncodeRequest& q,
             const v1::EncodeResponse& r) {
  ExpectRef(q.model(), r.model());
  ExpectCodes(r.codes(), q.meshes_size(), "Encode");
}

void CheckOk(const Harness& h, const v1::DecodeRequest& q,
             const v1::DecodeResponse& r) {
  ExpectRef(q.model(), r.model());
  ExpectMeshes(h, r.meshes(), q.codes_size(), "Decode");
}

void CheckOk(const Harness& h, const v1::TransferRequest& q,
             const v1::TransferResponse& r) {
  ExpectRef(q.model(), r.model());
  ExpectMeshes(h, r.meshes(), q.contents_size(), "Transfer");
  ExpectCodes(r.codes(), q.return_codes() ? q.contents_size() : 0, "Transfer");
}

void CheckOk(const Harness& h, const v1::NeutralizeRequest& q,
             const v1::NeutralizeResponse& r) {
  ExpectRef(q.model(), r.model());
  ExpectMeshes(h, r.meshes(), q.meshes_size(), "Neutralize");
}

void CheckOk(const Harness& h, const v1::InterpolateRequest& q,
             const v1::InterpolateResponse& r) {
  ExpectRef(q.model(), r.model());
  ExpectMeshes(h, r.meshes(), q.t_size(), "Interpolate");
}

void CheckOk(const Harness& h, const v1::GenerateRigRequest& q,
             const v1::GenerateRigResponse& r) {
  ExpectRef(q.model(), r.model());
  const int expected = q.expressions_size() == 0 ? 3 : q.expressions_size();
  google::protobuf::RepeatedPtrField<v1::Mesh> meshes;
  for (int i = 0; i < r.shapes_size(); ++i) {
    if (q.expressions_size() > 0) {
      Expect(r.shapes(i).expression() == q.expressions(i),
             absl::StrCat("GenerateRig: shape ", i, " is ",
                          r.shapes(i).expression()));
    }
    *meshes.Add() = r.shapes(i).mesh();
  }
  ExpectMeshes(h, meshes, expected, "GenerateRig");
}

void CheckOk(const Harness& h, const v1::ListModelsRequest& q,
             const v1::ListModelsResponse& r) {
  Expect(r.models_size() == 2 && r.models(0).model().version() == 2 &&
             r.models(1).model().version() == 1,
         "ListModels: not tiny 2 and 1: " + r.ShortDebugString());
  Expect(r.failures_size() == 1 && r.failures(0).model().name() == "broken",
         "ListModels: the broken bundle is not listed");
}

void CheckOk(const Harness& h, const v1::GetModelRequest& q,
             const v1::GetModelResponse& r) {
  ExpectRef(q.model(), r.info().model());
  Expect(r.info().vertex_count() == h.tiny_template.num_vertices() &&
             r.info().face_count() == h.tiny_template.num_faces(),
         "GetModel: " + r.info().ShortDebugString());
  google::protobuf::RepeatedPtrField<v1::Mesh> meshes;
  if (r.has_template_mesh()) *meshes.Add() = r.template_mesh();
  ExpectMeshes(h, meshes, q.omit_template() ? 0 : 1, "GetModel");
}

// The codes a call of this fuzzer may end with: what facetune.proto lists
// for a bad request; never INTERNAL or UNKNOWN (bugs), nor UNAVAILABLE,
// DEADLINE_EXCEEDED, CANCELLED, UNAUTHENTICATED (nothing here causes them).
bool Expected(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK:
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::NOT_FOUND:
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return true;
    default:
      return false;
  }
}

template <typename Request, typename Response>
int Run(int rpc, const uint8_t* data, size_t size) {
  Request request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) {
    ++stats.unparsed[rpc];
    return -1;  // not a request: libFuzzer keeps it out of the corpus
  }
  Harness& h = GetHarness();
  std::string bytes;
  const grpc::Status status = Call(h, rpc, data, size, &bytes);
  const int code = static_cast<int>(status.error_code());
  ++stats.calls[rpc][code >= 0 && code < kNumCodes ? code : 2];
  Expect(Expected(status.error_code()),
         absl::StrCat(kRpcNames[rpc], " ended with code ", code, ": ",
                      status.error_message()));
  if (!status.ok()) {
    Expect(!status.error_message().empty(),
           absl::StrCat(kRpcNames[rpc], ": code ", code, " without a message"));
    return 0;
  }
  Response response;
  Expect(response.ParseFromString(bytes),
         absl::StrCat(kRpcNames[rpc], ": the response does not parse"));
  CheckOk(h, request, response);
  return 0;
}

// The RPC an input goes to.
int RpcOf(const uint8_t* data) {
  const int only = GetHarness().only_rpc;
  return only >= 0 ? only : data[0] % kNumRpcs;
}

}  // namespace

const ServiceFuzzStats& GetServiceFuzzStats() { return stats; }

bool PrintServiceFuzzStats(std::FILE* out) {
  static constexpr const char* kCodeNames[kNumCodes] = {"OK",
                                                        "CANCELLED",
                                                        "UNKNOWN",
                                                        "INVALID_ARG",
                                                        "DEADLINE_EXCEEDED",
                                                        "NOT_FOUND",
                                                        "EXISTS",
                                                        "PERMISSION_DENIED",
                                                        "RESOURCE_EXHAUSTED",
                                                        "PRECONDITION",
                                                        "ABORTED",
                                                        "OUT_OF_RANGE",
                                                        "UNIMPLEMENTED",
                                                        "INTERNAL",
                                                        "UNAVAILABLE",
                                                        "DATA_LOSS",
                                                        "UNAUTHENTICATED"};
  bool every_rpc_ok = true;
  for (int rpc = 0; rpc < kNumRpcs; ++rpc) {
    std::fprintf(out, "%-12s unparsed %lld", kRpcNames[rpc],
                 static_cast<long long>(stats.unparsed[rpc]));
    for (int code = 0; code < kNumCodes; ++code) {
      if (stats.calls[rpc][code] > 0) {
        std::fprintf(out, "  %s %lld", kCodeNames[code],
                     static_cast<long long>(stats.calls[rpc][code]));
      }
    }
    std::fprintf(out, "\n");
    every_rpc_ok = every_rpc_ok && stats.calls[rpc][0] > 0;
  }
  return every_rpc_ok;
}

}  // namespace facetune::fuzzing

// libFuzzer only (the replay prints its own): the harness, and the status
// codes of the run when it ends.
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  facetune::fuzzing::GetHarness();
  std::atexit([] { facetune::fuzzing::PrintServiceFuzzStats(stderr); });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace f = facetune::fuzzing;
  namespace v1 = facetune::v1;
  if (size == 0) return -1;
  const int rpc = f::RpcOf(data);
  ++data;
  --size;
  switch (rpc) {
    case 0:
      return f::Run<v1::EncodeRequest, v1::EncodeResponse>(rpc, data, size);
    case 1:
      return f::Run<v1::DecodeRequest, v1::DecodeResponse>(rpc, data, size);
    case 2:
      return f::Run<v1::TransferRequest, v1::TransferResponse>(rpc, data, size);
    case 3:
      return f::Run<v1::NeutralizeRequest, v1::NeutralizeResponse>(rpc, data,
                                                                   size);
    case 4:
      return f::Run<v1::InterpolateRequest, v1::InterpolateResponse>(rpc, data,
                                                                     size);
    case 5:
      return f::Run<v1::GenerateRigRequest, v1::GenerateRigResponse>(rpc, data,
                                                                     size);
    case 6:
      return f::Run<v1::ListModelsRequest, v1::ListModelsResponse>(rpc, data,
                                                                   size);
    default:
      return f::Run<v1::GetModelRequest, v1::GetModelResponse>(rpc, data, size);
  }
}
