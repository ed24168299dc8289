// The request fuzzer of facetune.v1.FaceTune (service_request_fuzzer.cc):
// what its inputs are, and what the replay tool (service_request_replay.cc)
// and the seed writer (service_seeds.cc) share with it.
//
// An input is one selector byte and one serialized request:
//   byte 0 % 8 picks the RPC (kRpcNames order), the rest is parsed as that
//   RPC's request message (Debian has no libprotobuf-mutator: libFuzzer
//   mutates the bytes, and inputs that do not parse are rejected).
// With FACETUNE_FUZZ_RPC=<name> in the environment every input goes to that
// RPC, whatever its byte 0, so that one run fuzzes one RPC.
//
// Each input is sent as raw bytes (grpc::GenericStub) through an in-process
// channel to a grpc::Server running the real FaceTuneService over a
// ModelRepository with the tiny bundle (tiny_bundle.h) as "tiny" versions 1
// (decode translation) and 2 (residual), and a corrupt bundle "broken" 1.
// Findings (abort): a crash or sanitizer report; a status code other than
// OK, INVALID_ARGUMENT, NOT_FOUND, RESOURCE_EXHAUSTED (INTERNAL, UNKNOWN, a
// deadline of 60 s passed, ...); an OK response that breaks the API's
// contract (batch length, code sizes, a returned mesh that does not decode to
// the template, the served ModelRef).
#ifndef FACETUNE_TESTS_FUZZ_SERVICE_FUZZ_H_
#define FACETUNE_TESTS_FUZZ_SERVICE_FUZZ_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

namespace facetune::fuzzing {

inline constexpr int kNumRpcs = 8;
inline constexpr std::array<const char*, kNumRpcs> kRpcNames = {
    "Encode",      "Decode",      "Transfer",   "Neutralize",
    "Interpolate", "GenerateRig", "ListModels", "GetModel"};
inline constexpr int kNumCodes = 17;  // grpc::StatusCode 0 .. 16

// What the inputs run so far did: calls per RPC and status code, and inputs
// whose bytes did not parse as their request message.
struct ServiceFuzzStats {
  int64_t calls[kNumRpcs][kNumCodes] = {};
  int64_t unparsed[kNumRpcs] = {};
};
const ServiceFuzzStats& GetServiceFuzzStats();
// Prints them, one line per RPC; true when every RPC had an OK call. The
// fuzzer prints them to stderr when it exits.
bool PrintServiceFuzzStats(std::FILE* out);

// Writes the seed corpus: valid requests of every RPC, each file byte 0 (the
// RPC's index) + the serialized request, as <dir>/<RPC name>/<seed name>
// (tests/fuzz/corpus/service is this, checked in). Returns the number of
// files written, or -1 (with a message on stderr) when one cannot be.
int WriteServiceSeeds(const std::string& dir);

}  // namespace facetune::fuzzing

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv);
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

#endif  // FACETUNE_TESTS_FUZZ_SERVICE_FUZZ_H_
